"""eval.py end to end, as a user runs it: files and schemas, determinism, Ray, kill and resume."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from slippery_biped_env.evaluation.report import SUMMARY_KEYS, SUMMARY_SCHEMA
from slippery_biped_env.evaluation.results import COLUMNS, read_results

ROOT = Path(__file__).resolve().parents[2]
#: A tiny sweep: 4 episodes of 2 s.
TINY = [
    "--agents",
    "reference-slippery,reference-sticky",
    "--gaits",
    "slippery-0.30,sticky-0.30",
    "--controllers",
    "pd",
    "--mu",
    "0.1,1.0",
    "--seeds",
    "1",
    "--episode-seconds",
    "2",
    "--transient-seconds",
    "0.5",
    "--workers",
    "2",
    "--no-progress",
]


def run_eval(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "eval.py", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
        **kwargs,
    )


def table_without_wall_time(path: Path) -> list[list[str]]:
    """results.csv as rows of text, less the one column that varies between runs."""
    with path.open(newline="") as file:
        rows = list(csv.reader(file))
    assert rows[0][-1] == "wall_time_s"
    return [row[:-1] for row in rows]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("eval") / "run"
    result = run_eval(*TINY, "--out", str(out))
    assert result.returncode == 0, result.stderr
    return out


def test_a_tiny_sweep_writes_every_file_with_its_schema(tiny_run):
    names = {p.name for p in tiny_run.iterdir()}
    assert {
        "sweep.json",
        "results.csv",
        "summary.json",
        "report.md",
        "reproduction.md",
        "reproduction.json",
        "figures",
    } <= names
    assert not [n for n in names if ".tmp" in n]  # no temporary file left behind
    results = read_results(tiny_run / "results.csv")  # header and every value checked
    header = (tiny_run / "results.csv").read_text().splitlines()[0]
    assert len(results) == 4 and tuple(header.split(",")) == COLUMNS
    assert {(r.agent, r.mu) for r in results} == {
        (a, m) for a in ("reference-slippery", "reference-sticky") for m in (0.1, 1.0)
    }
    summary = json.loads((tiny_run / "summary.json").read_text())
    assert tuple(summary) == SUMMARY_KEYS and summary["schema"] == SUMMARY_SCHEMA
    assert summary["episodes"]["total"] == 4
    assert {c["policy"] for c in summary["cells"]} == {
        "reference-slippery/pd",
        "reference-sticky/pd",
    }
    for cell in summary["cells"]:
        low, high = cell["walk_rate_ci95"]
        assert 0 <= low <= cell["walk_rate"] <= high <= 1
    report = (tiny_run / "report.md").read_text()
    for heading in (
        "Walk rate",
        "MCOT+",
        "Lowest walkable friction",
        "Paper reproduction",
        "physics faults by reason",
    ):
        assert heading in report
    figures = [
        line.split("](")[1].rstrip(")") for line in report.splitlines() if line.startswith("![")
    ]
    assert len(figures) == 6
    for figure in figures:
        assert (tiny_run / figure).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert summary["files"]["report"] == "report.md"


@pytest.mark.slow
def test_the_same_sweep_gives_an_identical_results_table(tiny_run, tmp_path):
    again = run_eval(*TINY, "--out", str(tmp_path / "again"), "--no-report")
    assert again.returncode == 0, again.stderr
    assert table_without_wall_time(tmp_path / "again" / "results.csv") == table_without_wall_time(
        tiny_run / "results.csv"
    )


@pytest.mark.slow
def test_ray_and_local_executors_agree(tiny_run, tmp_path):
    pytest.importorskip("ray")
    ray = run_eval(*TINY, "--out", str(tmp_path / "ray"), "--no-report", "--executor", "ray")
    assert ray.returncode == 0, ray.stderr
    assert table_without_wall_time(tmp_path / "ray" / "results.csv") == table_without_wall_time(
        tiny_run / "results.csv"
    )


@pytest.mark.slow
def test_a_killed_sweep_resumes_with_only_the_missing_episodes(tmp_path):
    sweep = [
        "--agents",
        "reference-slippery,reference-sticky",
        "--gaits",
        "slippery-0.30,sticky-0.30",
        "--controllers",
        "pd,io",
        "--mu",
        "0.1,0.3,1.0",
        "--seeds",
        "2",
        "--episode-seconds",
        "8",
        "--transient-seconds",
        "0.5",
        "--workers",
        "1",
        "--no-progress",
        "--no-report",
    ]
    total = 2 * 2 * 3 * 2
    out = tmp_path / "killed"
    process = subprocess.Popen(
        [sys.executable, "eval.py", *sweep, "--out", str(out)],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    results = out / "results.csv"
    deadline = time.monotonic() + 300
    try:
        while time.monotonic() < deadline and process.poll() is None:
            if results.exists() and len(results.read_text().splitlines()) > 1:  # a chunk is in
                break
            time.sleep(0.01)
    finally:
        os.killpg(process.pid, signal.SIGKILL)  # the script and its workers, mid-sweep
        process.wait()
    before = read_results(results)  # complete and readable, whatever the instant of the kill
    assert 0 < len(before) < total, "the sweep was not stopped midway"

    resumed = run_eval("--resume", str(out), "--no-report")
    assert resumed.returncode == 0, resumed.stderr
    assert f"{len(before)} already in" in resumed.stdout
    assert f"{total - len(before)} to run" in resumed.stdout
    after = read_results(results)
    assert len(after) == total and len({r.key for r in after}) == total
    kept = {r.key: r for r in after}
    assert all(kept[r.key].wall_time_s == r.wall_time_s for r in before)  # not run again

    fresh = run_eval(*sweep, "--out", str(tmp_path / "fresh"))
    assert fresh.returncode == 0, fresh.stderr
    assert table_without_wall_time(results) == table_without_wall_time(
        tmp_path / "fresh" / "results.csv"
    )
    rerun = run_eval(*sweep, "--out", str(out))  # the same command again: nothing left to do
    assert rerun.returncode == 0 and f"{total} already in" in rerun.stdout


@pytest.mark.slow
def test_video_and_datasets_from_the_command_line(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    pytest.importorskip("minari")
    pytest.importorskip("h5py")
    from slippery_biped_env.evaluation.video import check_rendering

    if check_rendering() is not None:
        pytest.skip(f"no offscreen OpenGL here: {check_rendering()}")
    out = tmp_path / "extras"
    headless = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    result = run_eval(  # as a user runs it: eval.py picks the offscreen backend itself
        *TINY,
        "--out",
        str(out),
        "--video",
        "--video-seconds",
        "0.4",
        "--save-dataset",
        "--dataset-episodes",
        "2",
        env=headless,
    )
    assert result.returncode == 0, result.stderr
    import imageio.v2 as imageio

    reader = imageio.get_reader(out / "video.mp4")
    frame = reader.get_data(0)
    assert frame.ndim == 3 and frame.shape[1] == 2 * 480  # two clips side by side
    reader.close()
    datasets = sorted(
        p.name for p in (out / "datasets" / "slippery-biped" / "reference").iterdir() if p.is_dir()
    )
    assert datasets == ["slippery-0p30-pd-v0", "sticky-0p30-pd-v0"]
    report = (out / "report.md").read_text()
    assert "video.mp4" in report and "slippery-biped/reference/sticky-0p30-pd-v0" in report


def test_the_transitions_scenario_runs_in_quick_form(tmp_path):
    """``--scenario transitions --quick``, cut to one reference and one patch mu: the ice patch
    lies in the episode's env, results record where it started and whether the episode walked
    through it, and the report has the transitions table."""
    out = tmp_path / "run"
    result = run_eval(
        "--quick",
        "--scenario",
        "transitions",
        "--agents",
        "reference-slippery",
        "--controllers",
        "io",
        "--mu",
        "0.1",
        "--seeds",
        "1",
        "--episode-seconds",
        "14",
        "--no-progress",
        "--out",
        str(out),
    )
    assert result.returncode == 0, result.stderr
    (row,) = read_results(out / "results.csv")
    assert row.mu == 0.1 and 1.0 <= row.patch_start_m <= 3.0
    assert json.loads((out / "sweep.json").read_text())["scenario"] == "transitions"
    crossed = row.patch_speed_mps == row.patch_speed_mps  # (not NaN: it got across)
    assert row.walked_through == (row.survived and crossed and row.patch_speed_mps >= 0.15)
    report = (out / "report.md").read_text()
    assert "## Friction transitions" in report and "reference-slippery/io" in report
