"""The HZD reference controllers: PD on the outputs (the robot's) and IO linearisation.

Both track the virtual constraints ``y = y_a(q) - b(alpha, tau(q))`` of a gait and plug into the
hybrid simulator (they implement :class:`~slippery_biped_env.hybrid.Controller`). Their
parameters, an input of the compiled integrator, are the gait ``(alpha, p0, p1)`` followed by the
gains, so a new gait or new gains need no recompilation:

    [alpha (outputs x (M+1), row by row), p0, p1, gains...]

* :class:`OutputPD`: ``u = -Kp y - Kd y_dot``, domain-agnostic, as on the hardware (paper
  Section IV.A).
* :class:`InputOutputLinearizing`: ``u`` such that ``y_ddot = -2 eps y_dot - eps^2 y`` in the
  current contact domain. Stick and slip have different affine dynamics ``qdd = f + G u``, so the
  controller inverts the one the simulator hands it (``ControlContext``).

Torques saturate at the actuator limits in the simulator, after any held (residual) input.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from slippery_biped_env.control.bezier import alpha_matrix
from slippery_biped_env.control.virtual_constraints import PHASES, OutputTerms, VirtualConstraints
from slippery_biped_env.hybrid.controller import ControlContext

__all__ = [
    "DEFAULT_PD_GAINS",
    "REFERENCE_CONTROLLERS",
    "InputOutputLinearizing",
    "OutputPD",
    "gait_parameter_vector",
]

#: (Kp in N m/rad, Kd in N m s/rad) of the PD reference on the outputs: the robot's own gains.
DEFAULT_PD_GAINS = (600.0, 40.0)
#: The reference controllers, by name: "pd" (the robot's) and "io" (IO-linearising).
REFERENCE_CONTROLLERS = ("pd", "io")

N_OUTPUTS = 4
BEZIER_DEGREE = 4
_GAIT_PARAMETERS = N_OUTPUTS * (BEZIER_DEGREE + 1) + 2


def gait_parameter_vector(alpha: np.ndarray, p0: float, p1: float) -> np.ndarray:
    """The gait part of a controller's parameters: alpha row by row, then p0 and p1 (m)."""
    alpha = np.asarray(alpha, dtype=float)
    if alpha.shape != (N_OUTPUTS, BEZIER_DEGREE + 1):
        raise ValueError(f"alpha must have shape (4, 5), not {alpha.shape}")
    if not np.isfinite(alpha).all() or not (np.isfinite(p0) and np.isfinite(p1)) or p0 == p1:
        raise ValueError("alpha, p0 and p1 must be finite, with p0 != p1")
    return np.concatenate([alpha.ravel(), [p0, p1]])


class _HZDController:
    """Shared part: the gait parameters and the outputs in the simulator's context."""

    def torque(self, context: ControlContext, parameters: ca.SX) -> ca.SX:
        raise NotImplementedError

    gain_names: tuple[str, ...] = ()

    def __init__(
        self, alpha: np.ndarray, p0: float, p1: float, gains: tuple[float, ...], phase: str
    ):
        if phase not in PHASES:
            raise ValueError(f"unknown phase variable {phase!r}: choose one of {PHASES}")
        self.phase = phase
        self._gait = gait_parameter_vector(alpha, p0, p1)
        self._gains = np.asarray(gains, dtype=float)
        if not np.all(np.isfinite(self._gains)) or np.any(self._gains < 0):
            raise ValueError(f"gains {dict(zip(self.gain_names, gains, strict=True))} must be >= 0")

    @property
    def parameter_count(self) -> int:
        return _GAIT_PARAMETERS + len(self.gain_names)

    def default_parameters(self) -> np.ndarray:
        return np.concatenate([self._gait, self._gains])

    def parameters_for(self, alpha: np.ndarray, p0: float, p1: float) -> np.ndarray:
        """The parameter vector for another gait with this controller's gains."""
        return np.concatenate([gait_parameter_vector(alpha, p0, p1), self._gains])

    def _outputs(self, context: ControlContext, parameters: ca.SX) -> tuple[OutputTerms, ca.SX]:
        alpha = alpha_matrix(parameters[: N_OUTPUTS * (BEZIER_DEGREE + 1)], N_OUTPUTS)
        p0, p1 = parameters[_GAIT_PARAMETERS - 2], parameters[_GAIT_PARAMETERS - 1]
        constraints = VirtualConstraints(context.dynamics, context.labelling, self.phase)
        return constraints.outputs(alpha, p0, p1), parameters[_GAIT_PARAMETERS:]


class OutputPD(_HZDController):
    """``u = -Kp y - Kd y_dot`` on the virtual-constraint outputs (N m per rad, N m s per rad)."""

    gain_names = ("kp", "kd")

    def __init__(
        self,
        alpha: np.ndarray,
        p0: float,
        p1: float,
        kp: float = DEFAULT_PD_GAINS[0],
        kd: float = DEFAULT_PD_GAINS[1],
        phase: str = "linear",
    ):
        super().__init__(alpha, p0, p1, (kp, kd), phase)

    def torque(self, context: ControlContext, parameters: ca.SX) -> ca.SX:
        terms, gains = self._outputs(context, parameters)
        y_dot = terms.jacobian @ context.qd_mujoco
        return -gains[0] * terms.y - gains[1] * y_dot


class InputOutputLinearizing(_HZDController):
    """Exact tracking of ``y_ddot + 2 eps y_dot + eps^2 y = 0`` in the current domain (1/s)."""

    gain_names = ("epsilon",)

    def __init__(
        self, alpha: np.ndarray, p0: float, p1: float, epsilon: float = 20.0, phase: str = "linear"
    ):
        super().__init__(alpha, p0, p1, (epsilon,), phase)

    def torque(self, context: ControlContext, parameters: ca.SX) -> ca.SX:
        terms, gains = self._outputs(context, parameters)
        epsilon = gains[0]
        order = context.labelling.dof_order
        jacobian = terms.jacobian[:, order]  # stance order, to match drift and input_matrix
        y_dot = terms.jacobian @ context.qd_mujoco
        decoupling = jacobian @ context.input_matrix  # L_g L_f y
        drift = jacobian @ context.drift + terms.jacobian_dot_qd  # L_f^2 y
        target = -2 * epsilon * y_dot - epsilon**2 * terms.y
        return ca.solve(decoupling, target - drift)
