"""The gait file format, the library's names, and the optimiser's command line."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from slippery_biped_env.gait import Gait, GaitFileError, gait_path, load_gait


@pytest.fixture(scope="module")
def gait() -> Gait:
    return load_gait("sticky-0.30")


def test_round_trip_is_exact(gait, tmp_path):
    again = Gait.load(gait.save(tmp_path / "copy.json"))
    assert again.to_dict() == gait.to_dict()
    np.testing.assert_array_equal(again.alpha, gait.alpha)
    assert again.domains == gait.domains


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.pop("alpha"), "missing field 'alpha'"),
        (lambda d: d.update(alpha=[[1, 2], [3, 4]]), "'alpha' must be 4 x 5"),
        (lambda d: d.update(speed_mps=-0.3), "'speed_mps' must be positive"),
        (lambda d: d.update(format="pickle"), "'format' must be"),
        (lambda d: d["orbit"][0].update(domain="skating"), "orbit\\[0\\].domain"),
        (lambda d: d["orbit"][0]["q"][0].__setitem__(0, "x"), "orbit\\[0\\].q' must be numeric"),
        (lambda d: d.update(impact="bounce"), "'impact' must be one of"),
        (lambda d: d["orbit"][0].update(u=[r[:2] for r in d["orbit"][0]["u"]]), "needs 4 columns"),
        (lambda d: d["orbit"][0].update(q=d["orbit"][0]["q"][:-1]), "rows"),
        (lambda d: d["orbit"][0].update(time=d["orbit"][0]["time"][::-1]), "must increase"),
        (lambda d: d["post_impact"].update(q=d["post_impact"]["q"][:6]), "needs 7 columns"),
        (lambda d: d.update(stance_leg="middle"), "'stance_leg' must be one of"),
        (lambda d: d.update(impact="slip"), "does not match the first domain"),
        (lambda d: d.update(robot="amber9"), "unknown robot"),
        (lambda d: d["orbit"][0].update(domain="flight"), "no flight phase"),
        (lambda d: d.update(alpha=[[str(v) for v in r] for r in d["alpha"]]), "must be numeric"),
        (lambda d: d["analysis"].pop("total_mass_kg"), "analysis.total_mass_kg"),
        (lambda d: d["analysis"].update(actuator_dofs=[3, 4, 5, 99]), "actuator_dofs' must list"),
        (lambda d: d["analysis"].update(actuator_dofs=[3, 3, 5, 6]), "4 distinct dof indices"),
        (lambda d: d["analysis"].update(actuator_dofs=[3, 4, 5]), "actuator_dofs' must list"),
        (lambda d: d["analysis"].update(total_mass_kg=10**400), "must be a finite number"),
        (lambda d: d["analysis"].update(gravity_mps2=-9.81), "gravity_mps2' must be positive"),
        (lambda d: d["alpha"][0].__setitem__(0, 10**400), "'alpha' must be numeric"),
        (lambda d: d.update(cost=-(10**400)), "'cost' must be a finite number"),
        (lambda d: d["analysis"]["stability"].pop("pd"), "missing field 'analysis.stability.pd'"),
        (lambda d: d["analysis"]["stability"]["io"].pop("max_multiplier"), "io.max_multiplier"),
        (lambda d: d["analysis"]["stability"]["io"].update(converged="yes"), "io.converged"),
        (lambda d: d["analysis"]["stability"]["io"].update(converged=False), "io.error"),
        (lambda d: d["analysis"]["stability"]["pd"].update(edges=[1]), "edges' must list"),
        (lambda d: d["analysis"]["stability"].update(pd_gains=[600]), "needs 2 columns"),
        (lambda d: d["analysis"].update(stability=[]), "stability' must be a dict"),
    ],
)
def test_malformed_files_are_named(gait, tmp_path, change, message):
    data = gait.to_dict()
    change(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(GaitFileError, match=message):
        Gait.load(path)


def test_mcot_plus_pairs_each_torque_with_its_own_joint(amber, gait):
    """MCOT+ of the orbit from first principles: u (actuator order) times B^T qd."""
    work = 0.0
    for phase in gait.orbit:
        joint_speed = phase.qd @ amber.tree.actuation  # actuator velocities, actuator order
        power = np.maximum(phase.u * joint_speed, 0.0).sum(axis=1)
        work += np.trapezoid(power, phase.time)
    weight_distance = amber.tree.total_mass * 9.81 * gait.step_length_m
    assert gait.mcot_plus == pytest.approx(work / weight_distance, rel=1e-12)


def test_not_json_and_missing_files_are_named(tmp_path):
    path = tmp_path / "broken.json"
    for text in ("{not json", '{"cost": ' + "9" * 5000 + "}", "[" * 100_000):
        path.write_text(text)  # not JSON; an integer too long to parse; nesting too deep
        with pytest.raises(GaitFileError, match="not valid JSON"):
            Gait.load(path)
    with pytest.raises(GaitFileError, match="no gait file"):
        Gait.load(tmp_path / "absent.json")


def test_unknown_gait_names_list_the_available_ones():
    with pytest.raises(ValueError, match=r"unknown gait .sticky-9.99.*sticky-0.30"):
        gait_path("sticky-9.99")


def _cli(*args: str) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "slippery_biped_env.gait", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=300, check=False)


def test_command_line_optimises_and_saves_a_gait(tmp_path):
    output = tmp_path / "gait.json"
    result = _cli(
        "optimize",
        "--family",
        "sticky",
        "--speed",
        "0.30",
        "--intervals",
        "10",
        "--no-analysis",
        "--output",
        str(output),
    )
    assert result.returncode == 0, result.stderr
    assert "iter" in result.stdout and "objective" in result.stdout  # IPOPT's progress
    saved = Gait.load(output)
    assert saved.speed_mps == 0.30 and saved.solver["intervals"] == [10]
    shown = _cli("show", str(output))
    assert shown.returncode == 0 and "sticky-0.30" in shown.stdout


def test_command_line_show_names_bad_analysis_fields_without_a_traceback(gait, tmp_path):
    broken = {
        "dofs": lambda d: d["analysis"].update(actuator_dofs=[3, 4, 5, 70]),
        "stability": lambda d: d["analysis"]["stability"]["io"].pop("step_duration_s"),
        "huge": lambda d: d["analysis"].update(gravity_mps2=10**400),
    }
    for name, change in broken.items():
        data = gait.to_dict()
        change(data)
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(data))
        result = _cli("show", str(path))
        assert result.returncode == 2, result.stderr
        assert result.stderr.startswith("error:") and "Traceback" not in result.stderr
        assert str(path) in result.stderr


def test_command_line_rejects_bad_arguments():
    result = _cli("optimize", "--family", "sticky", "--speed", "-1")
    assert result.returncode == 2 and "--speed must be positive" in result.stderr
    result = _cli("show", "no-such-gait")
    assert result.returncode == 2 and "unknown gait" in result.stderr


def test_user_gaits_load_by_name_and_never_shadow_the_shipped_ones(gait, tmp_path, monkeypatch):
    from slippery_biped_env.gait import available_gaits, shipped_gaits, user_gait_directory
    from slippery_biped_env.gait.library import LIBRARY_DIR

    monkeypatch.setenv("SLIPPERY_BIPED_GAITS", str(tmp_path / "gaits"))
    assert user_gait_directory() == tmp_path / "gaits"
    assert available_gaits() == shipped_gaits()  # no user directory yet: nothing extra
    mine = gait.save(tmp_path / "gaits" / "mine-0.30.json")
    gait.save(tmp_path / "gaits" / "sticky-0.30.json")  # a rebuilt copy of a shipped gait
    assert gait_path("mine-0.30") == mine
    assert load_gait("mine-0.30").to_dict() == gait.to_dict()
    assert gait_path("sticky-0.30") == LIBRARY_DIR / "sticky-0.30.json"
    assert "mine-0.30" in available_gaits() and "mine-0.30" not in shipped_gaits()


def test_command_line_library_writes_to_the_user_directory_not_the_package(tmp_path, monkeypatch):
    """The rebuild itself takes minutes, so the solver is replaced by the shipped solutions."""
    from slippery_biped_env.gait import __main__ as cli
    from slippery_biped_env.gait.library import LIBRARY_DIR

    monkeypatch.setenv("SLIPPERY_BIPED_GAITS", str(tmp_path / "gaits"))
    solved = []

    def shipped_solution(problem, *, verbose, analyse):
        solved.append(problem)
        return load_gait(f"sticky-{problem.speed_mps:.2f}")

    monkeypatch.setattr(cli, "optimise", shipped_solution)
    before = {path: path.stat().st_mtime_ns for path in LIBRARY_DIR.glob("*.json")}
    assert cli.main(["library", "--family", "sticky"]) == 0
    assert len(solved) == 4
    assert sorted(p.name for p in (tmp_path / "gaits").iterdir()) == [
        f"sticky-{speed}.json" for speed in ("0.26", "0.30", "0.38", "0.42")
    ]
    assert {path: path.stat().st_mtime_ns for path in LIBRARY_DIR.glob("*.json")} == before
    assert cli.main(["library", "--family", "sticky", "--out", str(tmp_path / "elsewhere")]) == 0
    assert len(list((tmp_path / "elsewhere").glob("sticky-*.json"))) == 4
