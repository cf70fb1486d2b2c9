"""The statistics of the report: Wilson intervals for rates, median and quartiles for MCOT+.

Walk rates come from a handful of episodes per cell (seeds x speeds), where the normal
approximation of a binomial interval breaks down (it gives [1, 1] for 5 of 5); the Wilson score
interval stays inside [0, 1] and is honest at 0 and n. MCOT+ is skewed and undefined (NaN) for
episodes that make no progress, so it is summarised by its median and interquartile range over
the finite values only, with their count.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

__all__ = ["Spread", "median_iqr", "wilson_interval"]


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion; (nan, nan) for zero trials."""
    if not 0 <= successes <= trials:
        raise ValueError(f"need 0 <= successes <= trials, got {successes} of {trials}")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), not {confidence}")
    if trials == 0:
        return math.nan, math.nan
    z = NormalDist().inv_cdf(0.5 + confidence / 2)
    p, n = successes / trials, trials
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class Spread:
    """Median and quartiles of the finite values, and how many there were."""

    median: float
    q1: float
    q3: float
    count: int

    @property
    def iqr(self) -> float:
        return self.q3 - self.q1


def median_iqr(values: Iterable[float]) -> Spread:
    """Median, first and third quartile (linear interpolation) of the finite values; NaN if none."""
    finite = np.array([v for v in values if math.isfinite(v)], dtype=float)
    if finite.size == 0:
        return Spread(math.nan, math.nan, math.nan, 0)
    q1, median, q3 = np.percentile(finite, [25, 50, 75])
    return Spread(float(median), float(q1), float(q3), int(finite.size))
