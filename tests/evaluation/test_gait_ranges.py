"""Where the library's gaits walk: the rule, the records in the gait files, and the index."""

from __future__ import annotations

import json

import pytest

from slippery_biped_env.envs import DEFAULT_REFERENCE_RATE_HZ, LATEST_ENV_ID
from slippery_biped_env.evaluation.gait_ranges import (
    CONTROLLERS,
    FIRST_SEED,
    WALKABLE_RATE,
    episode,
    lowest_walkable,
    record,
    walk_rates,
)
from slippery_biped_env.gait import load_gait, shipped_gaits
from slippery_biped_env.gait.library import INDEX_PATH


def _index() -> dict:
    return json.loads(INDEX_PATH.read_text())


def test_the_walkable_mu_is_where_walking_holds_from_the_top_down():
    assert lowest_walkable({1.0: 1.0, 0.5: 1.0, 0.3: 0.95, 0.2: 0.5, 0.1: 1.0}) == 0.3
    assert lowest_walkable({1.0: 0.9, 0.5: 1.0}) is None
    assert lowest_walkable({}) is None
    rows = [
        {"gait": "g", "controller": "pd", "mu": 1.0, "walks": True},
        {"gait": "g", "controller": "pd", "mu": 1.0, "walks": False},
    ]
    assert walk_rates(rows) == {("g", "pd"): {1.0: 0.5}}
    assert WALKABLE_RATE == 0.95


def test_a_record_needs_the_grid_down_to_the_first_miss():
    rows = [{"gait": "slippery-0.30", "controller": "pd", "mu": 0.5, "walks": True}]
    with pytest.raises(ValueError, match=r"mu = 1\.0 is not measured"):
        record(rows, seeds=1, seconds=1.0)


def test_the_gaits_that_record_their_range_and_the_index_agree():
    index = _index()
    assert index["env_id"] == LATEST_ENV_ID
    assert index["reference_rate_hz"] == DEFAULT_REFERENCE_RATE_HZ
    recorded = [name for name in shipped_gaits() if "walkable_mu" in load_gait(name).analysis]
    assert {"sticky-0.30", "slippery-0.30", "slippery-0.30-mu0.05"} <= set(recorded)
    assert set(index["gaits"]) == set(recorded)
    for name in recorded:
        walkable = load_gait(name).analysis["walkable_mu"]
        assert walkable["env_id"] == index["env_id"]
        assert walkable["reference_rate_hz"] == index["reference_rate_hz"]
        for controller in CONTROLLERS:
            cells = index["gaits"][name][controller]
            rates = {float(mu): cell["walk_rate"] for mu, cell in cells.items()}
            assert walkable[controller] == lowest_walkable(rates), (name, controller)
            for cell in cells.values():  # (below the first miss, cells may be cut short)
                assert 0 < cell["episodes"] <= walkable["episodes_per_mu"]
                if cell["walk_rate"] >= WALKABLE_RATE:
                    assert cell["episodes"] == walkable["episodes_per_mu"]
                if cell["walk_rate"] > 0:
                    assert cell["speed_mps"] > 0 and cell["mcot_plus"] > 0


def _probes():
    index = _index()
    for name, by_controller in index["gaits"].items():
        walkable = load_gait(name).analysis["walkable_mu"]
        for controller, cells in by_controller.items():
            mus = {1.0} | ({walkable[controller]} if walkable[controller] else set())
            for mu in sorted(mus):
                yield pytest.param(
                    name,
                    controller,
                    mu,
                    cells[f"{mu:g}"]["probe"],
                    index["seconds"],
                    id=f"{name}-{controller}-{mu:g}",
                )


@pytest.mark.slow
@pytest.mark.parametrize(("name", "controller", "mu", "probe", "seconds"), list(_probes()))
def test_the_index_is_not_stale(name, controller, mu, probe, seconds):
    """The index's first-seed episode of each gait at its lowest walkable mu and on dry ground,
    run again: a simulator whose results have moved fails here, and the figures must be
    measured again (``benchmarks/gait_library.py GAIT --seeds 20 --record``)."""
    assert probe["seed"] == FIRST_SEED
    again = episode(name, controller, mu, FIRST_SEED, seconds)
    stale = "the library index is stale: re-run benchmarks/gait_library.py --record"
    assert again["walks"] == probe["walks"], stale
    assert again["termination"] == probe["termination"], stale
    assert again["speed_mps"] == pytest.approx(probe["speed_mps"], rel=0.02), stale
