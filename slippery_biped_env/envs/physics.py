"""The walking physics behind the environment: a physics backend with named accessors.

Following dm_control's split, the task (observation, reward, termination) never indexes raw
arrays: it asks this object for the hip position, the torso pitch, the phase, the knee heights.
One compiled function per stance leg evaluates all those kinematic features at once, into one flat
vector, so an env step costs one call for them beyond the simulator's own; they are handed on as
plain floats, because the task reads a handful of numbers from them, which Python does faster than
numpy does on arrays this small.

The task's own per-step values (its observation and fall tests) are expressions of the same
features, and the same call evaluates them (:meth:`WalkerPhysics.evaluate`): the task gives them
as ``task_outputs``, a function of the features as CasADi expressions, and reads the numbers back
from one preallocated array.
"""

from __future__ import annotations

from collections.abc import Callable
from operator import itemgetter
from typing import Any, NamedTuple

import casadi as ca
import mujoco
import numpy as np

from slippery_biped_env.control import phase_position
from slippery_biped_env.dynamics import BipedDynamics, CompiledFunction
from slippery_biped_env.envs.backend import PhysicsBackend

__all__ = ["Features", "WalkerPhysics"]


class Features(NamedTuple):
    """Kinematic features of the current state (m, m/s, rad). A named tuple: built once per env
    step, in a third of a frozen dataclass's time."""

    hip: tuple[float, float]  # (x, z)
    hip_velocity: tuple[float, float]  # (xd, zd)
    phase_position: float  # p(q), the phase variable's position
    knee_heights: tuple[float, float]  # (stance, swing)
    torso_top_height: float
    energy: float  # J, kinetic + potential
    q_stance: tuple[float, ...]  # generalised coordinates in stance order
    qd_stance: tuple[float, ...]


#: Where each feature lies in the compiled function's flat output: (field, size), in order.
_LAYOUT = (
    ("hip", 2),
    ("hip_velocity", 2),
    ("phase_position", 1),
    ("knee_heights", 2),
    ("torso_top_height", 1),
    ("energy", 1),
    ("q_stance", None),  # (the biped's n)
    ("qd_stance", None),
)


#: What a task evaluates with the features (:class:`WalkerPhysics`'s ``task_outputs``): from the
#: physics, the stance leg, the features as CasADi expressions and the gait's (p0, p1) as symbols,
#: a list of scalar expressions.
TaskOutputs = Callable[["WalkerPhysics", str, Features, tuple[ca.SX, ca.SX]], list[ca.SX]]


class WalkerPhysics:
    """A physics backend plus the kinematic features the walking task reads.

    ``task_outputs`` (optional) adds the task's expressions of the features to the compiled call
    (:meth:`evaluate`).
    """

    def __init__(
        self,
        backend: PhysicsBackend,
        phase_range: tuple[float, float],
        phase: str = "linear",
        task_outputs: TaskOutputs | None = None,
    ):
        self.backend = backend
        biped: BipedDynamics = backend.biped
        self.biped = biped
        #: (p0, p1) of the gait: the phase variable is (p - p0) / (p1 - p0).
        self.gait_phase_range = phase_range
        joints = {j.dof: j for body in biped.tree.bodies for j in body.joints}
        #: Per stance leg, (low, high) ranges of the actuated joints in stance order (rad): the
        #: testbed's limits; +-inf where the model sets none.
        self.joint_ranges: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {}
        for stance in biped.leg_names:
            dofs = biped.labellings[stance].actuated_dofs
            ranges = np.array(
                [joints[d].range if joints[d].limited else (-np.inf, np.inf) for d in dofs]
            )
            self.joint_ranges[stance] = (tuple(ranges[:, 0].tolist()), tuple(ranges[:, 1].tolist()))
        self.n_base = biped.labellings[biped.leg_names[0]].n_base
        model = biped.mjmodel
        top = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "torso_top")
        if top < 0:
            raise ValueError("the walking task needs a 'torso_top' site on the torso")
        top_body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.site_bodyid[top])
        top_offset = (float(model.site_pos[top][0]), float(model.site_pos[top][2]))
        # Per feature field, in order: its index in the flat output (a float field), or the
        # slice of its entries (a tuple field); all of them are picked at once from a tuple.
        places: list[int | slice] = []
        start = 0
        for _, size in _LAYOUT:
            stop = start + (biped.n if size is None else size)
            places.append(start if size == 1 else slice(start, stop))
            start = stop
        self._pick_fields = itemgetter(*places)
        s = biped.symbolic
        phase_symbols = (ca.SX.sym("p0"), ca.SX.sym("p1"))
        functions = []
        for stance in biped.leg_names:
            labelling = biped.labellings[stance]
            swing = labelling.swing_leg
            knees = [self._knee(stance), self._knee(swing)]
            hip = s.feet[stance].hip_position
            parts = [
                hip,
                ca.jacobian(hip, s.q) @ s.qd,
                phase_position(s, labelling, phase),
                ca.vertcat(*[s.body_positions[k][1] for k in knees]),
                s.point(top_body, top_offset)[1],
                s.energy,
                s.q[labelling.dof_order],
                s.qd[labelling.dof_order],
            ]
            flat = ca.vertcat(*parts)
            extra = (
                []
                if task_outputs is None
                else task_outputs(
                    self, stance, self._features_of(ca.vertsplit(flat)), phase_symbols
                )
            )
            functions.append(
                ca.Function(
                    f"{biped.mjmodel_name}_{stance}_features",
                    [s.q, s.qd, ca.vertcat(*phase_symbols)],
                    [flat, ca.vertcat(*extra)],
                )
            )
        compiled = CompiledFunction.bundle(functions, f"{biped.mjmodel_name}_features")
        self._features = dict(zip(biped.leg_names, compiled, strict=True))
        #: How many task outputs each evaluation gives.
        self.task_output_count = functions[0].size1_out(1)

    @property
    def stance_leg(self) -> str:
        return self.backend.stance_leg

    def _knee(self, leg: str) -> str:
        """The body whose origin is the knee: the one carrying the leg's last joint."""
        dof = self.biped.tree.leg(leg).dofs[-1]
        for body in self.biped.tree.bodies:
            if any(joint.dof == dof for joint in body.joints):
                return body.name
        raise ValueError(f"leg {leg!r} has no knee body")

    def evaluate(self) -> tuple[Features, np.ndarray]:
        """The features now, and the task's outputs at them (the evaluation's own array, valid
        until the next evaluation)."""
        backend = self.backend
        return self.evaluate_at(backend.stance_leg, backend.q, backend.qd)

    def evaluate_at(
        self, stance_leg: str, q: np.ndarray, qd: np.ndarray
    ) -> tuple[Features, np.ndarray]:
        """:meth:`evaluate` at a state the caller holds already, the backend's (stance leg, q,
        qd) as its :class:`~.backend.Snapshot` gives them: an env step reads the state once."""
        function = self._features[stance_leg]
        flat, task_values = function.evaluate_at(q, qd, self.gait_phase_range)
        return self._features_of(flat.tolist()), task_values

    def _features_of(self, values: Any) -> Features:
        """The :class:`Features` in a flat sequence (numbers or CasADi entries) in layout order
        (slices of a tuple are tuples: one C call picks every field, in half the time of a
        loop over them, once per env step)."""
        return Features._make(self._pick_fields(tuple(values)))
