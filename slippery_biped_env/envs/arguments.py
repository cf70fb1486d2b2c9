"""Checks of ``SlipperyBiped-v0``'s keyword arguments, run before any work starts.

Every check names the argument it rejects: a ``TypeError`` for a value of the wrong kind (a string
where a number belongs, a pair of the wrong length), a ``ValueError`` for one of the right kind
outside its range. Each returns the value in the form the env keeps (floats, tuples), so a numpy
scalar, a 0-d array or a list is as good as the Python number or tuple it stands for.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "MAX_FRICTION",
    "MAX_IMAGE_SIZE",
    "PD_GAIN_LIMITS",
    "choice",
    "finite_number",
    "fits_framebuffer",
    "flag",
    "friction_patches",
    "friction_range",
    "gait",
    "image_size",
    "pd_gains",
    "positive_number",
    "reference_rate",
]

#: Largest friction coefficient the env accepts, globally or in a patch (the observation's bound).
MAX_FRICTION = 10.0
#: Largest (Kp N m/rad, Kd N m s/rad) of the PD reference. Stiffer loops make the adaptive
#: integrator's step collapse: measured per 10 ms env step, Kp = 1e6 with Kd = 1e4 costs about
#: 10x the default gains, Kp = 1e7 about 60x, and Kp = 1e8 does not finish a step in a minute.
PD_GAIN_LIMITS = (1e6, 1e4)
#: Largest rendered image side, pixels (rgb_array is further bounded by the model's framebuffer).
MAX_IMAGE_SIZE = 8192


def _number(name: str, value: Any) -> float:
    """A real number (numpy scalars and 0-d arrays too; booleans and strings are not numbers)."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, not {value!r}")
    return float(value)


def finite_number(name: str, value: Any) -> float:
    number = _number(name, value)
    if not math.isfinite(number):
        raise ValueError(f"{name} must be a finite number, not {value!r}")
    return number


def positive_number(name: str, value: Any) -> float:
    number = _number(name, value)
    if not (math.isfinite(number) and number > 0):
        raise ValueError(f"{name} must be a positive number, not {value!r}")
    return number


def reference_rate(
    value: Any, control_period_s: float, timestep_s: float | None = None
) -> float | None:
    """``None`` (continuous control), or a rate in Hz whose sample period divides the control
    period into a whole number of samples and, where the physics steps at a fixed ``timestep_s``
    (MuJoCo), is a whole number of its steps."""
    if value is None:
        return None
    rate = positive_number("reference_rate", value)
    samples = control_period_s * rate
    if round(samples) < 1 or abs(samples - round(samples)) > 1e-9 * samples:
        raise ValueError(
            f"reference_rate must divide the control period ({control_period_s:g} s) into a "
            f"whole number of samples: {rate:g} Hz gives {samples:g} (try "
            f"{1.0 / control_period_s:g}, {2.0 / control_period_s:g}, ... Hz)"
        )
    if timestep_s is not None:
        steps = 1.0 / (rate * timestep_s)
        if round(steps) < 1 or abs(steps - round(steps)) > 1e-9 * steps:
            raise ValueError(
                f"reference_rate must make the sample period a whole number of the physics "
                f"timestep ({timestep_s:g} s): {rate:g} Hz gives {steps:g} steps"
            )
    return rate


def flag(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, not {value!r}")
    return bool(value)


def choice(name: str, value: Any, options: Sequence[str]) -> str:
    if not isinstance(value, str) or value not in options:
        raise ValueError(f"{name} must be {' or '.join(map(repr, options))}, not {value!r}")
    return value


def gait(value: Any) -> None:
    """A gait is named by a string or a path (what it names is checked when it is loaded)."""
    if not isinstance(value, (str, os.PathLike)):
        raise TypeError(f"gait must be a gait's name or a gait file's path, not {value!r}")


def _pair(name: str, value: Any, meaning: str) -> tuple[Any, Any]:
    """Two items, from a tuple, a list or a 1-d array (a string or a mapping is no pair)."""
    if isinstance(value, np.ndarray) and value.ndim == 1:
        value = value.tolist()
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise TypeError(f"{name} must be {meaning}, not {value!r}")
    if len(value) != 2:
        raise ValueError(f"{name} must be {meaning}, not {value!r}")
    return value[0], value[1]


def friction_range(friction: Any) -> tuple[float, float]:
    """``(low, high)`` of the per-episode mu: a number (low = high) or a pair."""
    if isinstance(friction, numbers.Real) or (
        isinstance(friction, np.ndarray) and friction.ndim == 0
    ):
        low = high = _number("friction", friction)
    else:
        pair = _pair("friction", friction, "a number or a (low, high) pair")
        low, high = (_number("friction", v) for v in pair)
    if not (math.isfinite(low) and math.isfinite(high) and 0 < low <= high):
        raise ValueError(f"friction must be positive and finite with low <= high, not {friction!r}")
    if high > MAX_FRICTION:
        raise ValueError(f"friction above {MAX_FRICTION} is outside the model's range")
    return low, high


def friction_patches(patches: Any) -> tuple[tuple[float, float, float], ...]:
    """``(x_start, x_end, mu)`` strips: a sequence of triples (or an (n, 3) array), or None.

    Each mu lies in (0, MAX_FRICTION], as the global friction does; where the strips lie is checked
    by :class:`~slippery_biped_env.hybrid.FrictionField` (ordered ends, no overlaps).
    """
    shape = "a sequence of (x_start, x_end, mu) triples"
    if patches is None:
        return ()
    if isinstance(patches, np.ndarray):
        if patches.ndim != 2 or patches.shape[1] != 3:
            raise ValueError(
                f"friction_patches must be {shape}: an array of shape (n, 3), not {patches.shape}"
            )
        patches = patches.tolist()
    if isinstance(patches, (str, bytes)) or not isinstance(patches, Sequence):
        raise TypeError(f"friction_patches must be {shape}, not {patches!r}")
    if patches and all(isinstance(v, numbers.Real) for v in patches):
        raise TypeError(
            f"friction_patches must be {shape}: for a single strip write [{tuple(patches)!r}]"
        )
    out = []
    for i, patch in enumerate(patches):
        if isinstance(patch, np.ndarray):
            patch = patch.tolist()
        if isinstance(patch, (str, bytes)) or not isinstance(patch, Sequence):
            raise TypeError(
                f"friction_patches[{i}] must be an (x_start, x_end, mu) triple, not {patch!r}"
            )
        if len(patch) != 3:
            raise ValueError(
                f"friction_patches[{i}] must be an (x_start, x_end, mu) triple, not {patch!r}"
            )
        x_start, x_end = (finite_number(f"friction_patches[{i}] x", v) for v in patch[:2])
        mu = _number(f"friction_patches[{i}] mu", patch[2])
        if not (math.isfinite(mu) and 0 < mu <= MAX_FRICTION):
            raise ValueError(
                f"friction patch ({x_start}, {x_end}, {patch[2]!r}) needs 0 < mu <= {MAX_FRICTION}"
            )
        out.append((x_start, x_end, mu))
    return tuple(out)


def pd_gains(gains: Any) -> tuple[float, float]:
    """``(Kp, Kd)`` of the PD reference, each within :data:`PD_GAIN_LIMITS` (and >= 0)."""
    kp, kd = _pair("pd_gains", gains, "a (kp, kd) pair")
    values = (_number("pd_gains kp", kp), _number("pd_gains kd", kd))
    for name, value, limit in zip(("kp", "kd"), values, PD_GAIN_LIMITS, strict=True):
        if not (math.isfinite(value) and 0 <= value <= limit):
            raise ValueError(f"pd_gains {name} must lie in [0, {limit:g}], not {value!r}")
    return values


def image_size(width: Any, height: Any) -> tuple[int, int]:
    """Rendered image width and height in pixels, each in [1, MAX_IMAGE_SIZE]."""
    size = []
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
            raise TypeError(f"{name} must be a whole number of pixels, not {value!r}")
        pixels = int(value)
        if not 1 <= pixels <= MAX_IMAGE_SIZE:
            raise ValueError(f"{name} must lie in [1, {MAX_IMAGE_SIZE}] pixels, not {value!r}")
        size.append(pixels)
    return size[0], size[1]


def fits_framebuffer(size: tuple[int, int], model: Any) -> None:
    """Offscreen images cannot exceed the model's framebuffer (``<global offwidth offheight>``)."""
    limits = (int(model.vis.global_.offwidth), int(model.vis.global_.offheight))
    for name, value, limit in zip(("width", "height"), size, limits, strict=True):
        if value > limit:
            raise ValueError(
                f"{name} {value} exceeds the model's offscreen framebuffer ({limit} pixels) for"
                " render_mode 'rgb_array'"
            )
