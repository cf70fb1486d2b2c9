"""Statistics and cell summaries on cases with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import trim_mean

from slippery_biped_env.evaluation.results import TIME_LIMIT, EpisodeResult
from slippery_biped_env.evaluation.stats import (
    interquartile_mean,
    median_iqr,
    stratified_bootstrap_interval,
    wilson_interval,
)
from slippery_biped_env.evaluation.summary import ALL_GAITS, cells, lowest_walkable


def test_wilson_interval_matches_known_values():
    # Values from the closed form (z = 1.959964), as tabulated by Newcombe (1998).
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson_interval(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    low, high = wilson_interval(1, 1)
    assert 0 < low < 1 and high == 1.0  # never the degenerate [1, 1] of the normal interval
    assert all(math.isnan(v) for v in wilson_interval(0, 0))
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def test_median_iqr_ignores_nan_and_counts_finite_values():
    spread = median_iqr([1.0, float("nan"), 2.0, 3.0, 4.0, float("inf")])
    assert (spread.median, spread.q1, spread.q3, spread.count) == (2.5, 1.75, 3.25, 4)
    empty = median_iqr([float("nan")])
    assert empty.count == 0 and math.isnan(empty.median)


def _row(mu: float, seed: int, reason: str = TIME_LIMIT, walked: bool = True, **fields):
    values = dict(
        agent="reference-slippery",
        controller="pd",
        gait="slippery-0.30",
        physics="hybrid",
        mu=mu,
        speed_mps=0.3,
        seed=seed,
        walked=walked,
        fell=reason == "hip_too_low",
        termination_reason=reason,
        steps_walked=30,
        distance_m=9.0,
        mean_speed_mps=0.3,
        mcot_plus=0.08 if walked else float("nan"),
        slip_per_step_m=0.01,
        wall_time_s=0.5,
    )
    return EpisodeResult(**(values | fields))


def test_cells_count_endings_apart_and_summarise_walking_episodes_only():
    rows = [
        _row(0.1, 0, "painleve", walked=False),
        _row(0.1, 1, "hip_too_low", walked=False, mcot_plus=0.5),
        _row(0.1, 2, walked=False, mean_speed_mps=-0.01, mcot_plus=float("nan")),  # in place
        _row(0.1, 3, mcot_plus=0.06),
    ]
    (cell,) = cells(rows)
    assert (cell.episodes, cell.walked, cell.survived_too_slow) == (4, 1, 1)
    assert cell.falls == {"hip_too_low": 1} and cell.faults == {"painleve": 1}
    assert cell.mcot_plus.count == 1 and cell.mcot_plus.median == 0.06  # the fall's 0.5 is out
    assert cell.gait == ALL_GAITS


def test_lowest_walkable_mu_needs_every_higher_friction_to_walk():
    rows = [_row(mu, s, walked=(mu != 0.2)) for mu in (0.05, 0.1, 0.2, 0.5, 1.0) for s in (0, 1)]
    rows += [_row(0.5, 2, walked=False)]  # 2 of 3 walk at 0.5: half yes, every no
    (entry,) = lowest_walkable(cells(rows))
    assert entry.half == 0.5  # 0.05 and 0.1 walk, but 0.2 does not: they do not count
    assert entry.every == 1.0
    nowhere = lowest_walkable(cells([_row(1.0, 0, walked=False)]))
    assert nowhere[0].half is None and nowhere[0].every is None


def test_the_interquartile_mean_is_scipys_trimmed_mean_and_ignores_one_broken_seed():
    scores = np.array([[0.9, 0.8], [0.85, 0.75], [0.0, 0.8], [0.95, 0.7]])  # seed 2 failed one task
    assert interquartile_mean(scores) == pytest.approx(trim_mean(scores.ravel(), 0.25))
    assert interquartile_mean(np.arange(1.0, 9.0)) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert interquartile_mean(scores) > scores.mean()  # the broken seed is cut off
    with pytest.raises(ValueError, match="finite"):
        interquartile_mean(np.array([0.5, np.nan]))


def test_the_bootstrap_is_stratified_by_task():
    """Two tasks that always score 0 and 1: every stratified resample keeps half of each, so the
    IQM is 0.5 in each one and the interval collapses. A resample pooled across tasks would not."""
    scores = np.column_stack([np.zeros(5), np.ones(5)])
    assert stratified_bootstrap_interval(scores, repetitions=200) == (0.5, 0.5, 0.5)
    rng = np.random.default_rng(1)
    noisy = rng.uniform(0, 1, (5, 3))
    iqm, low, high = stratified_bootstrap_interval(noisy, repetitions=500, seed=3)
    assert low < iqm < high
    assert stratified_bootstrap_interval(noisy, repetitions=500, seed=3) == (iqm, low, high)
    with pytest.raises(ValueError, match="runs x tasks"):
        stratified_bootstrap_interval(np.ones(4))
