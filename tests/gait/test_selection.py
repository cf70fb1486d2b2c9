"""Stability as a design criterion: the optimiser's local optima ranked by their sampled map."""

from __future__ import annotations

import math

import pytest

from slippery_biped_env.gait import GaitProblem
from slippery_biped_env.gait.__main__ import candidate_intervals
from slippery_biped_env.gait.selection import most_stable


def test_candidate_interval_counts_spread_around_the_default():
    assert candidate_intervals(32, 1) == [32]
    assert candidate_intervals(32, 3) == [32, 28, 36]
    assert candidate_intervals(10, 3) == [10, 14, 18]  # none below 8


@pytest.mark.slow
def test_the_most_stable_candidate_is_kept_with_every_candidate_on_record():
    problems = [(f"{n}", GaitProblem.sticky(0.30, intervals=n)) for n in (10, 14)]
    gait, candidates = most_stable(problems, mu=1.0, controller="pd")
    assert [c.label for c in candidates] == ["10", "14"]
    finite = [c for c in candidates if math.isfinite(c.max_multiplier)]
    assert finite and all(c.max_multiplier < 1 for c in finite)  # sticky-0.30 on dry ground
    best = min(finite, key=lambda c: c.max_multiplier)
    assert gait is best.gait
    stored = gait.analysis["sampled_stability"]
    assert stored["reference_rate_hz"] == 1000.0 and stored["mu"] == 1.0
    assert stored["pd"]["max_multiplier"] == best.max_multiplier
    assert gait.solver["selection"]["chosen"] == best.label
    assert set(gait.solver["selection"]["candidates"]) == {"10", "14"}
