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
    def _numeric(self) -> CompiledFunction:
        s = self.symbolic
        outputs = [s.D, s.H]
        for leg in self.leg_names:
            foot = s.feet[leg]
            outputs += [foot.position, foot.velocity, foot.jacobian, foot.jacobian_dot_qd]
        outputs += [s.com, s.kinetic_energy, s.potential_energy]
        function = ca.Function(f"{self.mjmodel_name}_dynamics", [s.q, s.qd], outputs)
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
            values = [value.copy() for value in numeric.evaluate_at(q, qd)]
        else:  # (the checked call: other shapes that fit, or an error that names the misfit)
            values = list(numeric(q, qd))
        for value in values:
            value.flags.writeable = False
        feet = {
            leg: FootTerms(*values[2 + 4 * i : 6 + 4 * i]) for i, leg in enumerate(self.leg_names)
        }
        com, kinetic, potential = values[-3:]
        terms = DynamicsTerms(
            mass_matrix=values[0],
            bias=values[1],
            feet=feet,
            com=com,
            kinetic_energy=float(kinetic[0]),
            potential_energy=float(potential[0]),
        )
        self._last = (key, terms)
        return terms
