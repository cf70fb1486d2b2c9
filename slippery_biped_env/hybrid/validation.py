"""Checks of what a user gives the simulator: settings, start states and held inputs.

Each raises a ``ValueError`` that names the value and what it should be, before anything is
simulated with it (nothing downstream is left to produce NaN from a bad input).
"""

from __future__ import annotations

import math
from collections.abc import Collection

import numpy as np

__all__ = ["all_finite", "check_held", "check_parameters", "check_settings", "check_state"]


def all_finite(values: np.ndarray) -> bool:
    """Whether every entry of the array is finite: ``np.isfinite(values).all()`` without the
    reduction's set-up, which costs several microseconds on the small arrays checked at every
    control period and sample."""
    return all(map(math.isfinite, values.ravel().tolist()))


def check_settings(
    *,
    max_substep: float,
    substeps_per_call: int,
    tolerance: float,
    min_substep: float,
    rebound_speed: float,
    max_calls_per_advance: int,
) -> None:
    """Integration settings that can work."""
    if not (math.isfinite(max_substep) and max_substep > 0):
        raise ValueError(f"max_substep must be a positive number of seconds, not {max_substep}")
    if substeps_per_call < 1:
        raise ValueError(f"substeps_per_call must be at least 1, not {substeps_per_call}")
    if not (0 < tolerance < 1 and 0 < min_substep <= max_substep):
        raise ValueError("need 0 < tolerance < 1 and 0 < min_substep <= max_substep")
    if not (math.isfinite(rebound_speed) and rebound_speed >= 0):
        raise ValueError(f"rebound_speed must be a non-negative speed in m/s, not {rebound_speed}")
    if max_calls_per_advance < 1:
        raise ValueError(f"max_calls_per_advance must be at least 1, not {max_calls_per_advance}")


def check_state(
    q: np.ndarray, qd: np.ndarray, stance_leg: str, n: int, legs: Collection[str]
) -> tuple[np.ndarray, np.ndarray]:
    """Copies of (q, qd) as float arrays of ``n`` finite values, and a known stance leg."""
    q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    for name, value in (("q", q), ("qd", qd)):
        if value.shape != (n,):
            raise ValueError(f"{name} must have shape ({n},), not {value.shape}")
        if not all_finite(value):
            raise ValueError(f"{name} must be finite, got {value.tolist()}")
    if stance_leg not in legs:
        raise ValueError(f"unknown stance leg {stance_leg!r}: one of {tuple(legs)}")
    return q.copy(), qd.copy()


def check_held(held_input: np.ndarray | None, m: int) -> np.ndarray:
    """The held input as ``m`` finite torques (N m); zeros for None."""
    if held_input is None:
        return np.zeros(m)
    held = np.asarray(held_input, dtype=float)
    if held.shape != (m,):
        raise ValueError(f"the held input must have shape ({m},), not {held.shape}")
    if not all_finite(held):
        raise ValueError(f"the held input must be finite, got {held.tolist()}")
    return held


def check_parameters(values: np.ndarray, count: int) -> np.ndarray:
    """A controller's ``count`` parameters, finite, as a flat float array."""
    values = np.asarray(values, dtype=float).ravel()
    if values.size != count:
        raise ValueError(f"the controller takes {count} parameters, got {values.size}")
    if not all_finite(values):
        raise ValueError("controller parameters must be finite")
    return values
