"""Bad input gets a clear error naming the argument, before any episode runs."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest

from slippery_biped_env.evaluation import cli, policies
from slippery_biped_env.evaluation.harness import RunOptions, prepare
from slippery_biped_env.evaluation.sweep import Sweep

GOOD = dict(
    agents=("reference-slippery",),
    controllers=("pd",),
    gaits=("slippery-0.30",),
    mu_grid=(0.1, 1.0),
    seeds=(0,),
    episode_seconds=2.0,
    transient_seconds=0.5,
)


@pytest.mark.parametrize(
    "change, message",
    [
        ({"mu_grid": ()}, "--mu"),
        ({"mu_grid": (0.1, -0.2)}, "--mu: friction -0.2"),
        ({"mu_grid": (0.1, float("nan"))}, "--mu"),
        ({"mu_grid": (0.1, 0.1)}, "--mu repeats"),
        ({"controllers": ("pid",)}, "unknown controller 'pid'"),
        ({"seeds": ()}, "--seeds"),
        ({"episode_seconds": 0.0}, "--episode-seconds"),
        ({"transient_seconds": 2.0}, "--transient-seconds"),
        ({"agents": ()}, "--agents"),
    ],
)
def test_malformed_sweeps_are_refused(change, message):
    with pytest.raises(ValueError, match=message):
        Sweep(**(GOOD | change))


@pytest.mark.parametrize(
    "change, message",
    [
        ({"agents": ("reference-icy",)}, "unknown agent 'reference-icy'"),
        ({"gaits": ("slippery-0.99",)}, "unknown gait 'slippery-0.99'"),
        ({"gaits": ("sticky-0.30",)}, "reference-slippery has no slippery gait"),
    ],
)
def test_unknown_agents_and_gaits_are_refused(tmp_path, change, message):
    with pytest.raises(ValueError, match=message):
        prepare(Sweep(**(GOOD | change)), RunOptions(out=tmp_path / "run"))
    assert not (tmp_path / "run").exists()  # refused before anything was written


@dataclass
class _Shipped:
    name: str
    env_kwargs: dict
    path: Path
    env_id: str = "SlipperyBiped-v0"

    def load(self):  # pragma: no cover - never reached: the checkpoint is missing
        raise AssertionError("loaded a missing checkpoint")


def test_a_missing_checkpoint_is_refused(tmp_path, monkeypatch):
    ghost = _Shipped("residual-ghost", {"gait": "slippery-0.30"}, tmp_path / "nowhere.zip")
    monkeypatch.setattr(policies, "_shipped", lambda: [ghost])
    sweep = Sweep(**(GOOD | {"agents": ("residual-ghost",)}))
    with pytest.raises(ValueError, match=r"checkpoint .*nowhere.zip is missing"):
        prepare(sweep, RunOptions(out=tmp_path / "run"))


def test_an_unwritable_output_folder_is_refused(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(ValueError, match="--out"):
        prepare(Sweep(**GOOD), RunOptions(out=blocker))
    with pytest.raises(ValueError, match="--out"):
        prepare(Sweep(**GOOD), RunOptions(out=blocker / "run"))


def test_a_folder_of_another_sweep_is_refused(tmp_path):
    from slippery_biped_env.evaluation.results import write_json

    (tmp_path / "run").mkdir()
    write_json(tmp_path / "run" / "sweep.json", Sweep(**GOOD).to_dict())
    other = Sweep(**(GOOD | {"mu_grid": (0.2,)}))
    with pytest.raises(ValueError, match="differs in mu_grid"):
        prepare(other, RunOptions(out=tmp_path / "run"))
    prepare(other, RunOptions(out=tmp_path / "run", overwrite=True))  # explicitly discarded


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--mu", "0.1,abc"], "'abc' is not a number"),
        (["--seeds", "0"], "--seeds must be at least 1"),
        (["--agents", "nobody"], "unknown agent 'nobody'"),
        (["--resume", "somewhere", "--mu", "0.1"], "--resume takes the sweep"),
    ],
)
def test_the_command_line_reports_bad_arguments(tmp_path, capsys, argv, message):
    try:
        code = cli.main([*argv, "--out", str(tmp_path / "run"), "--no-progress"])
    except SystemExit as exit_:  # argparse errors exit with status 2
        code = exit_.code
    assert code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_help_documents_the_presets_and_the_measured_time(capsys):
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    text = capsys.readouterr().out
    for fragment in ("--quick", "--executor", "--resume", "--save-dataset", "measured on"):
        assert fragment in text


def test_an_executor_is_asked_for_by_its_name_and_a_bad_one_is_named():
    from slippery_biped_env.evaluation.executors import LocalExecutor, SerialExecutor, executor_for

    assert isinstance(executor_for("local", 1), SerialExecutor)
    assert executor_for("local", 3) == LocalExecutor(3)
    for args, message in (
        (("threads", 2), "--executor must be 'local' or 'ray'"),
        (("local", 0), "--workers must be at least 1"),
        (("local", 2, "ray://head:10001"), "--address is for --executor ray"),
    ):
        with pytest.raises(ValueError, match=message):
            executor_for(*args)
