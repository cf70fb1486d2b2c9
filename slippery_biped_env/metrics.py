"""Walking metrics of the paper, in one place: positive power, MCOT+, and what counts as walking.

``P+ = sum_k max(u_k qd_k, 0)`` over the actuated joints (the motors cannot regenerate, so only
positive power costs), and ``MCOT+ = mean(P+) / (m g v)``, equivalently the positive motor work
divided by weight times distance walked (paper eq. for MCOT+). MCOT+ is undefined without forward
progress: a robot that marches in place or backwards gets NaN, never a perfect 0.

A run *walks* when it survives (no fall, no physics fault) with a mean forward speed of at least
:data:`WALKING_SPEED_FRACTION` of its gait's nominal speed: a robot that stays up but shuffles or
drifts backwards does not walk.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

__all__ = [
    "CONVERGED_STEPS",
    "STEADY_AFTER_S",
    "WALKABLE_RATE",
    "WALKING_SPEED_FRACTION",
    "mcot_plus",
    "positive_power",
    "walks",
]

#: s: the steady window of an evaluated episode starts this long after the start and runs to the
#: episode's end; its MCOT+ and slip per step leave the start's transient out, as the paper
#: reports steady walking. (The env's ``info["mcot_plus"]`` is the episode so far; a gait's
#: reproduction of the paper's figures takes its last :data:`CONVERGED_STEPS` steps.)
STEADY_AFTER_S = 5.0
#: The walking steps over which the paper's reproduction takes MCOT+: the converged gait's.
CONVERGED_STEPS = 10

#: A surviving run walks when its mean forward speed is at least this fraction of the nominal one.
WALKING_SPEED_FRACTION = 0.5


def positive_power(torque: Any, joint_velocity: Any) -> Any:
    """P+ in W: ``sum_k max(u_k qd_k, 0)``, over the last axis of numpy arrays (one value per
    sample) or over a CasADi column vector (the simulator integrates it symbolically)."""
    if isinstance(torque, (ca.SX, ca.MX)) or isinstance(joint_velocity, (ca.SX, ca.MX)):
        return ca.sum1(ca.fmax(torque * joint_velocity, 0))
    return np.maximum(np.asarray(torque) * np.asarray(joint_velocity), 0.0).sum(axis=-1)


def mcot_plus(
    positive_work_j: float, mass_kg: float, gravity_mps2: float, distance_m: float
) -> float:
    """Positive mechanical cost of transport; NaN unless the distance walked is positive."""
    if not distance_m > 0:  # also NaN for a NaN distance
        return float("nan")
    return positive_work_j / (mass_kg * gravity_mps2 * distance_m)


def walks(survived: bool, mean_speed_mps: float, nominal_speed_mps: float) -> bool:
    """Whether a run walked: it survived and kept up at least half the nominal speed (see the
    module docstring). NaN speeds do not walk."""
    return bool(survived) and mean_speed_mps >= WALKING_SPEED_FRACTION * nominal_speed_mps


#: The share of episodes at a friction that must walk for the friction to count as walkable
#: (a reference's or a gait's range: the lowest grid mu from which every one up walks so often).
WALKABLE_RATE = 0.95
