"""results.csv: exact round trip, strict reading, atomic writes."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from slippery_biped_env.evaluation.results import (
    COLUMNS,
    EpisodeResult,
    ResultsFileError,
    atomic_path,
    read_results,
    write_results,
)

ISSUE_COLUMNS = (  # the columns the results table promises, in order
    "agent",
    "controller",
    "gait",
    "physics",
    "mu",
    "speed_mps",
    "seed",
    "walked",
    "fell",
    "termination_reason",
    "steps_walked",
    "distance_m",
    "mean_speed_mps",
    "mcot_plus",
    "slip_per_step_m",
    "patch_start_m",
    "patch_speed_mps",
    "walked_through",
    "wall_time_s",
)


def _result(seed: int, mcot: float) -> EpisodeResult:
    return EpisodeResult(
        "reference-sticky",
        "io",
        "sticky-0.30",
        "hybrid",
        0.1 + 0.2,
        0.3,
        seed,
        False,
        True,
        "hip_too_low",
        3,
        -0.0123456789012345,
        -0.01,
        mcot,
        float("nan"),
        1.5,
        0.21,
        True,
        0.25,
    )


def test_columns_are_the_documented_ones():
    assert COLUMNS == ISSUE_COLUMNS


def test_round_trip_is_exact_sorted_and_keeps_nan(tmp_path):
    rows = [_result(2, float("nan")), _result(1, 0.1234567890123)]
    path = write_results(tmp_path / "results.csv", rows)
    back = read_results(path)
    assert [r.seed for r in back] == [1, 2]  # sorted by key, whatever the finishing order
    assert replace(back[0], slip_per_step_m=0.0) == replace(rows[1], slip_per_step_m=0.0)
    assert back[0].mu == 0.1 + 0.2  # floats survive exactly
    assert math.isnan(back[0].slip_per_step_m) and math.isnan(back[1].mcot_plus)
    assert back[1].fell is True and back[1].walked is False


@pytest.mark.parametrize(
    "text, problem",
    [
        ("agent,controller\n", "header"),
        (",".join(ISSUE_COLUMNS) + "\nreference-sticky,io\n", "values"),
        (",".join(ISSUE_COLUMNS) + "\n" + ",".join(["x"] * len(ISSUE_COLUMNS)) + "\n", "line 2"),
    ],
)
def test_a_damaged_file_is_refused_with_its_line(tmp_path, text, problem):
    path = tmp_path / "results.csv"
    path.write_text(text)
    with pytest.raises(ResultsFileError, match=problem):
        read_results(path)


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = write_results(tmp_path / "results.csv", [_result(1, 0.1)])
    before = path.read_text()
    with pytest.raises(RuntimeError), atomic_path(path) as temporary:
        temporary.write_text("half a fi")
        raise RuntimeError("killed midway")
    assert path.read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.csv"]
