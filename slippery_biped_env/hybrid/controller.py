"""The controller interface of the hybrid simulator.

A controller is feedback evaluated *inside* the integration, at every Runge-Kutta stage, as the
paper's simulations do: it is written as a CasADi expression of the state and fused into the
compiled integrator, so it costs no Python call. Numbers that change without changing the
controller's structure (gait parameters alpha, the phase range, gains) are its ``parameters``, an
input of the compiled function: changing them needs no recompilation.

Controllers see the paper's stance-ordered coordinates ``(p_x, p_z, phi, q_sk, q_sh, q_nsh, q_nsk)``
and return torques in stance order ``(u_sk, u_sh, u_nsh, u_nsk)``. The simulator adds an optional
input held constant over a control period (an RL residual), saturates the sum at the actuator
limits, and maps it to the motors.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import casadi as ca
import numpy as np

from slippery_biped_env.dynamics import FootKinematics, StanceLabelling, SymbolicDynamics
from slippery_biped_env.hybrid.domains import Domain

__all__ = ["ControlContext", "Controller", "JointPD", "PassiveController"]


@dataclass(frozen=True)
class ControlContext:
    """What a controller may use, as CasADi expressions.

    ``q`` and ``qd`` are stance-ordered expressions of the primitive symbols ``q_mujoco`` and
    ``qd_mujoco`` (differentiate with respect to those). In the current contact domain the
    closed-loop acceleration is affine in the torque: ``qdd = drift + input_matrix @ u``, stance
    order on both sides; an IO-linearising controller inverts exactly this. ``domain`` tells the
    kind only (``STICK``, ``FLIGHT``, or ``SLIP_FORWARD`` standing for *both* slip directions, since
    one compiled function serves both): read sigma from the symbol ``slip_direction``, never from
    ``domain.slip_direction``.
    """

    dynamics: SymbolicDynamics
    labelling: StanceLabelling
    domain: Domain
    q_mujoco: ca.SX
    qd_mujoco: ca.SX
    q: ca.SX
    qd: ca.SX
    drift: ca.SX
    input_matrix: ca.SX
    mu: ca.SX
    slip_direction: ca.SX

    @property
    def swing_foot(self) -> FootKinematics:
        return self.dynamics.feet[self.labelling.swing_leg]

    def acceleration(self, torque: ca.SX) -> ca.SX:
        """Stance-ordered qdd for stance-ordered torques, in this domain."""
        return self.drift + self.input_matrix @ torque


@runtime_checkable
class Controller(Protocol):
    """Feedback ``u = k(x; parameters)`` in stance order, built as a CasADi expression."""

    @property
    def parameter_count(self) -> int: ...

    def default_parameters(self) -> np.ndarray: ...

    def torque(self, context: ControlContext, parameters: ca.SX) -> ca.SX: ...


class PassiveController:
    """No feedback: zero torque (the motors still obey a held input)."""

    parameter_count = 0

    def default_parameters(self) -> np.ndarray:
        return np.zeros(0)

    def torque(self, context: ControlContext, parameters: ca.SX) -> ca.SX:
        return ca.SX.zeros(context.input_matrix.shape[1])


class JointPD:
    """PD on the actuated joints towards fixed targets: ``u = -Kp (q_a - q*) - Kd qd_a``.

    Parameters, stance order: the 4 targets (rad), then ``kp`` (N m/rad) and ``kd`` (N m s/rad)
    for each joint. A posture holder for tests and standing, not a walking controller.
    """

    def __init__(self, targets: np.ndarray, kp: float = 200.0, kd: float = 20.0):
        self.targets = np.asarray(targets, dtype=float)
        self.kp, self.kd = float(kp), float(kd)

    @property
    def parameter_count(self) -> int:
        return 3 * self.targets.size

    def default_parameters(self) -> np.ndarray:
        m = self.targets.size
        return np.concatenate([self.targets, np.full(m, self.kp), np.full(m, self.kd)])

    def torque(self, context: ControlContext, parameters: ca.SX) -> ca.SX:
        m = self.targets.size
        base = context.q.shape[0] - m
        target, kp, kd = parameters[:m], parameters[m : 2 * m], parameters[2 * m :]
        return -kp * (context.q[base:] - target) - kd * context.qd[base:]
