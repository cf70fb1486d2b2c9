"""The walking physics behind the environment: a physics backend with named accessors.

Following dm_control's split, the task (observation, reward, termination) never indexes raw
arrays: it asks this object for the hip position, the torso pitch, the phase, the knee heights.
One compiled function per stance leg evaluates all those kinematic features at once, so an env step
costs one call for them beyond the simulator's own.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import mujoco
import numpy as np

from slippery_biped_env.control import phase_position
from slippery_biped_env.dynamics import BipedDynamics, CompiledFunction
from slippery_biped_env.envs.backend import PhysicsBackend

__all__ = ["Features", "WalkerPhysics"]


@dataclass(frozen=True)
class Features:
    """Kinematic features of the current state (m, m/s, rad)."""

    hip: np.ndarray  # (x, z)
    hip_velocity: np.ndarray  # (xd, zd)
    phase_position: float  # p(q), the phase variable's position
    knee_heights: np.ndarray  # (stance, swing)
    torso_top_height: float
    energy: float  # J, kinetic + potential
    q_stance: np.ndarray  # generalised coordinates in stance order
    qd_stance: np.ndarray


class WalkerPhysics:
    """A physics backend plus the kinematic features the walking task reads."""

    def __init__(
        self, backend: PhysicsBackend, phase_range: tuple[float, float], phase: str = "linear"
    ):
        self.backend = backend
        biped: BipedDynamics = backend.biped
        self.biped = biped
        #: (p0, p1) of the gait: the phase variable is (p - p0) / (p1 - p0).
        self.gait_phase_range = phase_range
        joints = {j.dof: j for body in biped.tree.bodies for j in body.joints}
        #: Per stance leg, (low, high) ranges of the actuated joints in stance order (rad): the
        #: testbed's limits; +-inf where the model sets none.
        self.joint_ranges: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for stance in biped.leg_names:
            dofs = biped.labellings[stance].actuated_dofs
            ranges = np.array(
                [joints[d].range if joints[d].limited else (-np.inf, np.inf) for d in dofs]
            )
            self.joint_ranges[stance] = (ranges[:, 0], ranges[:, 1])
        self.n_base = biped.labellings[biped.leg_names[0]].n_base
        model = biped.mjmodel
        top = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "torso_top")
        if top < 0:
            raise ValueError("the walking task needs a 'torso_top' site on the torso")
        top_body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.site_bodyid[top])
        top_offset = (float(model.site_pos[top][0]), float(model.site_pos[top][2]))
        s = biped.symbolic
        functions = []
        for stance in biped.leg_names:
            labelling = biped.labellings[stance]
            swing = labelling.swing_leg
            knees = [self._knee(stance), self._knee(swing)]
            hip = s.feet[stance].hip_position
            functions.append(
                ca.Function(
                    f"{biped.mjmodel_name}_{stance}_features",
                    [s.q, s.qd],
                    [
                        hip,
                        ca.jacobian(hip, s.q) @ s.qd,
                        phase_position(s, labelling, phase),
                        ca.vertcat(*[s.body_positions[k][1] for k in knees]),
                        s.point(top_body, top_offset)[1],
                        s.energy,
                        s.q[labelling.dof_order],
                        s.qd[labelling.dof_order],
                    ],
                )
            )
        compiled = CompiledFunction.bundle(functions, f"{biped.mjmodel_name}_features")
        self._features = dict(zip(biped.leg_names, compiled, strict=True))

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

    def features(self) -> Features:
        backend = self.backend
        function = self._features[backend.stance_leg]
        hip, hip_velocity, phase, knees, top, energy, q_s, qd_s = function.evaluate_at(
            backend.q, backend.qd
        )
        return Features(
            hip.copy(),
            hip_velocity.copy(),
            float(phase[0]),
            knees.copy(),
            float(top[0]),
            float(energy[0]),
            q_s.copy(),
            qd_s.copy(),
        )
