"""Walking metrics of the paper, in one place: positive power and MCOT+.

``P+ = sum_k max(u_k qd_k, 0)`` over the actuated joints (the motors cannot regenerate, so only
positive power costs), and ``MCOT+ = mean(P+) / (m g v)``, equivalently the positive motor work
divided by weight times distance walked (paper eq. for MCOT+).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

__all__ = ["mcot_plus", "positive_power"]


def positive_power(torque: Any, joint_velocity: Any) -> Any:
    """P+ in W: ``sum_k max(u_k qd_k, 0)``, over the last axis of numpy arrays (one value per
    sample) or over a CasADi column vector (the simulator integrates it symbolically)."""
    if isinstance(torque, (ca.SX, ca.MX)) or isinstance(joint_velocity, (ca.SX, ca.MX)):
        return ca.sum1(ca.fmax(torque * joint_velocity, 0))
    return np.maximum(np.asarray(torque) * np.asarray(joint_velocity), 0.0).sum(axis=-1)


def mcot_plus(
    positive_work_j: float, mass_kg: float, gravity_mps2: float, distance_m: float
) -> float:
    """Positive mechanical cost of transport; 0.0 until some distance (1 mm) has been walked."""
    if distance_m <= 1e-3:
        return 0.0
    return positive_work_j / (mass_kg * gravity_mps2 * distance_m)
