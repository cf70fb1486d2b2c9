"""The statistics of the report: Wilson intervals for rates, median and quartiles for MCOT+,
and the interquartile mean with stratified bootstrap intervals for results over training seeds.

Walk rates come from a handful of episodes per cell (seeds x speeds), where the normal
approximation of a binomial interval breaks down (it gives [1, 1] for 5 of 5); the Wilson score
interval stays inside [0, 1] and is honest at 0 and n. MCOT+ is skewed and undefined (NaN) for
episodes that make no progress, so it is summarised by its median and interquartile range over
the finite values only, with their count.

Across training seeds the field now reports, after Agarwal et al., "Deep Reinforcement Learning
at the Edge of the Statistical Precipice" (NeurIPS 2021), the interquartile mean (IQM: the mean of
the middle 50 % of all run x task scores, robust to a lucky or a broken seed where the mean is
not, and far less noisy than the median with few seeds) with a percentile interval from a
*stratified* bootstrap: each task's runs are resampled with replacement separately, so every
resample keeps each task's weight (here a task is, for example, a friction band).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

__all__ = [
    "Spread",
    "interquartile_mean",
    "median_iqr",
    "stratified_bootstrap_interval",
    "wilson_interval",
]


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


def median_iqr(values: Iterable[float]) -> Spread:
    """Median, first and third quartile (linear interpolation) of the finite values; NaN if none."""
    finite = np.array([v for v in values if math.isfinite(v)], dtype=float)
    if finite.size == 0:
        return Spread(math.nan, math.nan, math.nan, 0)
    q1, median, q3 = np.percentile(finite, [25, 50, 75])
    return Spread(float(median), float(q1), float(q3), int(finite.size))


def interquartile_mean(scores: np.ndarray) -> float:
    """Mean of the middle 50 % of all the scores (every run and task pooled), as ``rliable``'s
    IQM (``scipy.stats.trim_mean`` cutting a quarter from each end). NaN scores are refused."""
    values = np.asarray(scores, dtype=float).ravel()
    if values.size == 0:
        raise ValueError("the interquartile mean of no scores is undefined")
    if not np.all(np.isfinite(values)):
        raise ValueError("the scores must be finite (a run without a score has no place here)")
    ordered = np.sort(values)
    cut = int(0.25 * ordered.size)  # as scipy.stats.trim_mean(values, 0.25)
    return float(ordered[cut : ordered.size - cut].mean())


def stratified_bootstrap_interval(
    scores: np.ndarray,
    *,
    statistic=interquartile_mean,
    repetitions: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """(statistic, low, high) of ``scores`` (runs x tasks): the percentile interval over
    ``repetitions`` resamples that draw, for each task separately, as many runs as it has, with
    replacement."""
    table = np.asarray(scores, dtype=float)
    if table.ndim != 2 or 0 in table.shape:
        raise ValueError(f"the scores must be a runs x tasks table, not of shape {table.shape}")
    if repetitions < 1 or not 0 < confidence < 1:
        raise ValueError("need at least one repetition and a confidence in (0, 1)")
    generator = np.random.default_rng(seed)
    runs, tasks = table.shape
    estimates = np.empty(repetitions)
    columns = np.arange(tasks)
    for repetition in range(repetitions):
        rows = generator.integers(0, runs, size=(runs, tasks))  # per task, its own draw
        estimates[repetition] = statistic(table[rows, columns])
    tail = 100 * (1 - confidence) / 2
    low, high = np.percentile(estimates, [tail, 100 - tail])
    return statistic(table), float(low), float(high)
