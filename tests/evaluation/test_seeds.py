"""Ranking training seeds and picking the one to ship, on made-up results with known answers."""

from __future__ import annotations

import math

import pytest

from slippery_biped_env.evaluation.results import TIME_LIMIT, EpisodeResult
from slippery_biped_env.evaluation.seeds import median_seed, rank, seed_table


def _episodes(walks: dict[float, int], dry_mcot: float, episodes: int = 20) -> list[EpisodeResult]:
    """``walks[mu]`` of ``episodes`` walk at each mu; the walking ones on dry ground at
    ``dry_mcot``."""
    rows = []
    for mu, walked in walks.items():
        for seed in range(episodes):
            walks_now = seed < walked
            rows.append(
                EpisodeResult(
                    agent="agent", controller="pd", gait="g", physics="hybrid", mu=mu,
                    speed_mps=0.2, seed=seed, walked=walks_now, fell=False,
                    termination_reason=TIME_LIMIT, steps_walked=30, distance_m=6.0,
                    mean_speed_mps=0.2 if walks_now else 0.01,
                    mcot_plus=(dry_mcot if mu == 1.0 else 0.1) if walks_now else math.nan,
                    slip_per_step_m=0.0,
                )
            )  # fmt: skip
    return rows


def test_the_lowest_walkable_mu_needs_95_percent_and_dry_mcot_counts_walkers_only():
    table = seed_table(_episodes({0.06: 19, 0.07: 20, 1.0: 5}, dry_mcot=0.08))
    assert table.lowest_walkable_mu == 0.06  # 19 of 20 is 95 %
    assert table.walk_rate == {0.06: 0.95, 0.07: 1.0, 1.0: 0.25}
    assert table.dry_mcot_plus == pytest.approx(0.08)
    assert seed_table(_episodes({0.06: 18, 0.07: 20}, dry_mcot=0.08)).lowest_walkable_mu == 0.07
    nowhere = seed_table(_episodes({0.06: 0, 1.0: 0}, dry_mcot=0.08))
    assert nowhere.lowest_walkable_mu is None and math.isnan(nowhere.dry_mcot_plus)


def test_seeds_rank_by_lowest_walkable_mu_then_dry_mcot_and_the_median_is_shipped():
    tables = {
        "a": seed_table(_episodes({0.06: 20, 1.0: 20}, dry_mcot=0.09)),
        "b": seed_table(_episodes({0.06: 10, 0.07: 20, 1.0: 20}, dry_mcot=0.05)),
        "c": seed_table(_episodes({0.06: 20, 1.0: 20}, dry_mcot=0.07)),
        "d": seed_table(_episodes({0.06: 0, 1.0: 0}, dry_mcot=0.01)),
    }
    assert rank(tables) == ["c", "a", "b", "d"]  # 0.06 before 0.07, then MCOT+; none last
    assert median_seed({k: tables[k] for k in "abc"}) == "a"
    assert median_seed(tables) == "a"  # of four, the better of the middle two
