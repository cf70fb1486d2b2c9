"""One object for a robot's dynamics: symbolic model, compiled evaluation, leg labellings."""

from __future__ import annotations

from functools import cached_property
from pathlib import Path
from typing import NamedTuple

import casadi as ca
import mujoco
import numpy as np

from slippery_biped_env.dynamics.compiled import CompiledFunction
from slippery_biped_env.dynamics.labelling import StanceLabelling, stance_labellings
from slippery_biped_env.dynamics.planar_tree import PlanarTree
from slippery_biped_env.dynamics.symbolic import SymbolicDynamics
from slippery_biped_env.model import load_model

__all__ = ["BipedDynamics", "DynamicsTerms", "FootTerms"]


class FootTerms(NamedTuple):
    position: np.ndarray  # (x, z), m
    velocity: np.ndarray  # (xd, zd), m/s
    jacobian: np.ndarray  # 2 x n, rows J_x and J_z
    jacobian_dot_qd: np.ndarray  # (2,), m/s^2


class DynamicsTerms(NamedTuple):
    """Numeric values of the model at one state (MuJoCo dof order)."""

    mass_matrix: np.ndarray  # D, n x n
    bias: np.ndarray  # H, (n,)
    feet: dict[str, FootTerms]
    com: np.ndarray  # (x, z), m
    kinetic_energy: float  # J
    potential_energy: float  # J


class BipedDynamics:
    """Dynamics of a planar biped read from an ``MjModel``.

    ``symbolic`` holds the CasADi expressions (for differentiation and code generation),
    :meth:`evaluate` the compiled numeric values, ``labellings`` the stance/non-stance orderings.
    """

    def __init__(
        self,
        mjmodel: mujoco.MjModel,
        foot_sites: tuple[str, str] = ("left_foot", "right_foot"),
        leg_names: tuple[str, str] = ("left", "right"),
        compile: bool = True,
    ):
        self.mjmodel = mjmodel
        self.tree = PlanarTree.from_mjmodel(mjmodel, foot_sites, leg_names)
        self.symbolic = SymbolicDynamics(self.tree)
        self.labellings: dict[str, StanceLabelling] = stance_labellings(self.tree)
        self.leg_names: tuple[str, str] = leg_names
        self._compile = compile
        #: The last state evaluated (its bytes) and its terms: the event path evaluates the
        #: same state several times in a row (a mode decision, its projection, its record).
        self._last: tuple[bytes, DynamicsTerms] | None = None

    @classmethod
    def from_robot(cls, robot: str | Path = "amber3m", **kwargs: object) -> BipedDynamics:
        """Load a shipped robot by name (or any MJCF path) and build its dynamics."""
        return cls(load_model(robot), **kwargs)  # type: ignore[arg-type]

    @property
    def n(self) -> int:
        """Number of generalised coordinates."""
        return self.tree.nv

    @property
    def torque_limits(self) -> np.ndarray:
        """Lower and upper torque of each actuator (MuJoCo actuator order), N m."""
        return self.tree.torque_limits

    @cached_property
    def _terms(self) -> list[ca.SX]:
        """The symbolic terms of :meth:`evaluate`, in the order of its flat output."""
        s = self.symbolic
        terms = [s.D, s.H]
        for leg in self.leg_names:
            foot = s.feet[leg]
            terms += [foot.position, foot.velocity, foot.jacobian, foot.jacobian_dot_qd]
        return [*terms, s.com, s.kinetic_energy, s.potential_energy]

    @cached_property
    def _term_shapes(self) -> list[tuple[slice, tuple[int, int] | None]]:
        """Each term's place in the flat output, and a matrix's shape (None for a vector)."""
        places, start = [], 0
        for term in self._terms:
            rows, columns = term.shape
            shape = None if columns == 1 else (rows, columns)
            places.append((slice(start, start + rows * columns), shape))
            start += rows * columns
        return places

    @cached_property
    def _numeric(self) -> CompiledFunction:
        """Every term of :meth:`evaluate` in one flat output, each matrix row by row: one copy
        of it holds a state's terms, and the terms are read-only views into that copy."""
        flat = ca.vertcat(*[ca.vec(term.T) for term in self._terms])  # (vec: column by column)
        function = ca.Function(
            f"{self.mjmodel_name}_dynamics", [self.symbolic.q, self.symbolic.qd], [flat]
        )
        return CompiledFunction(function, compile=self._compile)

    @property
    def mjmodel_name(self) -> str:
        name = mujoco.mj_id2name(self.mjmodel, mujoco.mjtObj.mjOBJ_MODEL, 0) or "biped"
        return "".join(c if c.isalnum() else "_" for c in name)

    def evaluate(self, q: np.ndarray, qd: np.ndarray) -> DynamicsTerms:
        """D, H, foot kinematics, centre of mass and energies at (q, qd).

        The arrays are read-only: the terms of the last state are kept and handed out again
        for the same state, bit for bit, without another evaluation."""
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        key = q.tobytes() + qd.tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        numeric = self._numeric
        if q.shape == qd.shape == numeric.inputs[0].shape:  # (the unchecked call: a third faster)
            flat = numeric.evaluate_at(q, qd)[0].copy()
        else:  # (the checked call: other shapes that fit, or an error that names the misfit)
            flat = numeric(q, qd)[0]
        # One copy, made read-only, and views into it: thirteen copies, each flagged, cost four
        # times the evaluation, which the event path makes at every new state.
        flat.flags.writeable = False
        values = [
            flat[place] if shape is None else flat[place].reshape(shape)
            for place, shape in self._term_shapes
        ]
        left, right = self.leg_names
        terms = DynamicsTerms(
            mass_matrix=values[0],
            bias=values[1],
            feet={left: FootTerms(*values[2:6]), right: FootTerms(*values[6:10])},
            com=values[10],
            kinetic_energy=float(flat[-2]),
            potential_energy=float(flat[-1]),
        )
        self._last = (key, terms)
        return terms
