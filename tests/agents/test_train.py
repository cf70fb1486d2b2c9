"""train.py as a user runs it: tiny budgets in a subprocess, SIGTERM, resume, bad arguments."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import train
from slippery_biped_env.agents.envs import make_vec_env
from slippery_biped_env.agents.exported import load_policy
from slippery_biped_env.agents.resume import RunCheckpoints

REPO = Path(__file__).resolve().parents[2]
#: Rollouts of 2 envs x 128 steps (PPO), a short warm-up and burn-in (SAC).
TINY = {
    "ppo": ["--n-envs", "2", "--hyperparameters", json.dumps(
        {"n_steps": 128, "batch_size": 128, "n_epochs": 2}
    )],
    "sac": ["--hyperparameters", json.dumps(
        {"learning_starts": 100, "critic_burn_in_steps": 50, "buffer_size": 2000}
    )],
}  # fmt: skip


def _command(run: Path, *extra: str) -> list[str]:
    return [sys.executable, "train.py", "--no-progress-bar", "--run-dir", str(run), *extra]


def _train(run: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        _command(run, *extra), cwd=REPO, capture_output=True, text=True, timeout=600
    )


def _steps(checkpoint: Path) -> int:
    return RunCheckpoints.state(checkpoint)["num_timesteps"]


@pytest.mark.parametrize(
    ("algorithm", "action_mode", "total"),
    [
        pytest.param("sac", "residual", 250),
        pytest.param("ppo", "torque", 512, marks=pytest.mark.slow),
        pytest.param("sac", "torque", 250, marks=pytest.mark.slow),
        pytest.param("ppo", "residual", 512, marks=pytest.mark.slow),
    ],
)
def test_a_tiny_run_trains_checkpoints_and_exports(tmp_path, algorithm, action_mode, total):
    run = tmp_path / "run"
    done = _train(
        run,
        "--algorithm", algorithm, "--action-mode", action_mode,
        "--total-timesteps", str(total), *TINY[algorithm],
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    config = json.loads((run / "config.json").read_text())
    assert config["agent"] == config["name"] == f"{action_mode}-{algorithm}"
    assert config["env_kwargs"]["action_mode"] == action_mode
    assert _steps(RunCheckpoints(run / "checkpoints").latest()) == total
    assert list((run / "tb").glob("train_*/events.out.tfevents.*"))
    policy = load_policy(run / "policy")
    assert policy.config["training"]["num_timesteps"] == total
    assert policy.config["training"]["commands"] == config["commands"]
    assert "python train.py" in (run / "policy" / "card.md").read_text()
    curves = (run / "policy" / "learning_curves.csv").read_text().splitlines()
    assert curves[0] == "step,tag,value"  # (a tiny run may not have finished an episode)
    assert (run / "policy" / "learning_curves.png").is_file()
    action, _ = policy.predict([0.86] + [0.0] * 14)
    assert action.shape == (4,)


def _interrupt_after_first_checkpoint(run: Path, *extra: str, ctrl_c: bool = False) -> int:
    """Starts a run, sends SIGTERM once its first checkpoint exists (or SIGINT to its whole
    process group, as Ctrl-C in a terminal does); its exit status."""
    process = subprocess.Popen(
        _command(run, *extra),
        cwd=REPO,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 300
    try:
        while RunCheckpoints(run / "checkpoints").latest() is None:
            assert process.poll() is None, "the run ended before its first checkpoint"
            assert time.monotonic() < deadline, "no checkpoint within 300 s"
            time.sleep(0.02)
        if ctrl_c:
            os.killpg(process.pid, signal.SIGINT)
        else:
            process.send_signal(signal.SIGTERM)
        return process.wait(timeout=300)
    finally:
        if process.poll() is None:
            process.kill()


def _resumed_model(run: Path, algorithm: str):
    config = json.loads((run / "config.json").read_text())
    venv = make_vec_env(config["env_id"], config["env_kwargs"], config["n_envs"]).venv
    checkpoint = RunCheckpoints(run / "checkpoints").latest()
    return RunCheckpoints.load(checkpoint, algorithm, venv), checkpoint


def test_sigterm_checkpoints_and_resume_ends_at_exactly_the_total(tmp_path):
    run, total, rollout = tmp_path / "run", 2048, 256
    extra = ["--total-timesteps", str(total), "--checkpoint-every", str(rollout), *TINY["ppo"]]
    assert _interrupt_after_first_checkpoint(run, *extra) == 128 + signal.SIGTERM
    stopped_at = _steps(RunCheckpoints(run / "checkpoints").latest())
    assert rollout <= stopped_at < total and stopped_at % rollout == 0
    assert not (run / "policy").exists()  # an interrupted run exports nothing

    resumed = _train(run, "--resume")
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert "resuming from" in resumed.stdout
    model, checkpoint = _resumed_model(run, "ppo")
    assert model.num_timesteps == _steps(checkpoint) == total
    # Adam went on counting: every rollout's 2 epochs x 2 minibatches, none lost or repeated.
    adam = model.policy.optimizer.state_dict()["state"].values()
    assert {state["step"].item() for state in adam} == {total // rollout * 2 * 2}
    statistics = model.get_vec_normalize_env()
    assert statistics.obs_rms.count > total  # every step's observation, before and after
    config = json.loads((run / "config.json").read_text())
    assert len(config["commands"]) == 2 and config["commands"][1].endswith("--resume")
    assert RunCheckpoints.state(checkpoint)["wall_time_s"] > 0
    observation = statistics.reset()
    action, _ = model.predict(observation, deterministic=True)
    assert action.shape == (2, 4)
    policy = load_policy(run / "policy")
    assert policy.config["training"]["num_timesteps"] == total
    assert policy.config["name"] == "residual-ppo"
    statistics.close()

    # A finished run exports again, under another name (a variant ships beside its agent).
    renamed = _train(run, "--resume", "--name", "residual-ppo-variant")
    assert renamed.returncode == 0, renamed.stderr[-3000:]
    again = load_policy(run / "policy")
    assert again.config["name"] == "residual-ppo-variant"
    assert again.config["training"]["num_timesteps"] == total


@pytest.mark.slow
def test_sac_resumes_with_its_replay_buffer(tmp_path):
    run, total = tmp_path / "run", 500
    extra = ["--algorithm", "sac", "--total-timesteps", str(total), "--checkpoint-every", "150"]
    assert _interrupt_after_first_checkpoint(run, *extra, *TINY["sac"]) == 128 + signal.SIGTERM
    checkpoints = RunCheckpoints(run / "checkpoints")
    stopped_at = _steps(checkpoints.latest())
    assert 150 <= stopped_at < total
    resumed = _train(run, "--resume")
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    model, checkpoint = _resumed_model(run, "sac")
    assert model.num_timesteps == total
    assert model.replay_buffer.pos == total  # every transition, none lost at the interruption
    assert [p.parent for p in (run / "checkpoints").glob("step_*/replay_buffer.pkl")] == [
        checkpoint
    ]
    action, _ = model.predict(model.get_vec_normalize_env().reset(), deterministic=True)
    assert action.shape == (1, 4)


@pytest.mark.slow
def test_ctrl_c_with_worker_processes_checkpoints_once_and_stops(tmp_path):
    run = tmp_path / "run"
    extra = ["--total-timesteps", "4096", "--checkpoint-every", "256", "--vec-env", "subproc"]
    status = _interrupt_after_first_checkpoint(run, *extra, *TINY["ppo"], ctrl_c=True)
    assert status == 128 + signal.SIGINT  # the workers ignored it: the trainer saved and ended
    stopped_at = _steps(RunCheckpoints(run / "checkpoints").latest())
    assert 256 <= stopped_at < 4096 and not (run / "policy").exists()


def test_bad_arguments_are_named_before_any_work(tmp_path):
    def rejects(message: str, **fields) -> None:
        with pytest.raises(ValueError, match=message):
            train.configure(train.Args(run_dir=tmp_path / "new", **fields))

    rejects(r"multiple of the 4000 steps .*not 1000: e\.g\. 4000$", total_timesteps=1000)
    rejects(r"not 9000: e\.g\. 8000 or 12000", total_timesteps=9000)
    rejects("--n-envs", n_envs=0)
    rejects("--friction", friction=(0.5, 0.1))
    rejects("must not set 'friction'", env_kwargs='{"friction": 0.3}')
    rejects("--hyperparameters must be a JSON object", hyperparameters="[1]")
    rejects("--env-kwargs must be a JSON object", env_kwargs="{oops")
    rejects("--checkpoint-every", checkpoint_every=0)
    rejects("--friction-bands must be a JSON list", friction_bands="[[0.05, 0.1")
    rejects("sum to 1", friction_bands="[[0.05, 0.1, 0.5]]")
    rejects("--torch-threads", torch_threads=0)
    rejects("--name must be a plain folder name", name="../elsewhere")
    rejects("--resume needs a --run-dir", resume=True)
    (tmp_path / "new").mkdir()
    (tmp_path / "new" / "config.json").write_text("{}")
    rejects("holds a run already")
    done = _train(tmp_path / "cli", "--total-timesteps", "1000")
    assert done.returncode != 0 and "Traceback" not in done.stderr
    assert "--total-timesteps must be a positive multiple" in done.stderr
    assert not (tmp_path / "cli").exists()


def test_help_is_plain_text_with_each_default_said_once():
    """``train.py --help`` prints the module docstring and the fields' docstrings: no reST
    markup, and an option whose None stands for a run-time value names that value, not None."""
    result = subprocess.run(
        [sys.executable, "train.py", "--help"],
        cwd=REPO,
        env={**os.environ, "COLUMNS": "120"},
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert "``" not in result.stdout
    options: list[str] = []  # each option's entry, its lines joined
    for line in result.stdout.splitlines():
        text = line.strip("│ \t")
        if text.startswith("-"):
            options.append(text)
        elif options and text and not text.startswith("╰"):
            options[-1] += " " + text
    options = [" ".join(option.split()) for option in options]
    assert len(options) > 20
    for option in options:
        assert "(default: None)" not in option
        assert option.count("(default:") <= 1, option
    (total,) = [o for o in options if o.startswith("--total-timesteps")]
    assert total.endswith("(default: the agent's budget, 1M PPO, 300k SAC)")


def test_seeds_make_one_run_per_seed_and_resume_the_unfinished(tmp_path):
    runs = train.seed_runs(train.Args(seeds="0,2,3", run_dir=tmp_path))
    assert [(run.seed, run.run_dir) for run in runs] == [
        (seed, tmp_path / f"seed{seed}") for seed in (0, 2, 3)
    ]
    assert all(not run.seeds and not run.progress_bar for run in runs)
    (tmp_path / "seed0" / "policy").mkdir(parents=True)  # finished
    (tmp_path / "seed2").mkdir()
    (tmp_path / "seed2" / "config.json").write_text("{}")  # started: resumed
    resumed = train.seed_runs(train.Args(seeds="0,2,3", run_dir=tmp_path, resume=True))
    assert [(run.seed, run.resume) for run in resumed] == [(2, True), (3, False)]
    for bad, message in (("0,0", "names a seed twice"), ("0,one", "comma-separated integers")):
        with pytest.raises(ValueError, match=message):
            train.seed_runs(train.Args(seeds=bad, run_dir=tmp_path))
    with pytest.raises(ValueError, match="--resume with --seeds needs the --run-dir"):
        train.seed_runs(train.Args(seeds="0,1", resume=True))


@pytest.mark.slow
def test_seeds_train_in_parallel_each_in_its_own_run(tmp_path):
    run = tmp_path / "seeds"
    tiny = ["--total-timesteps", "256", *TINY["ppo"]]
    done = _train(run, "--seeds", "0,1", "--workers", "2", *tiny)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "seed 0: done" in done.stdout and "seed 1: done" in done.stdout
    for seed in (0, 1):
        config = json.loads((run / f"seed{seed}" / "config.json").read_text())
        assert config["seed"] == seed and config["run_dir"] == str(run / f"seed{seed}")
        load_policy(run / f"seed{seed}" / "policy")  # exported, loadable
    again = _train(run, "--seeds", "0,1", "--resume", *tiny)
    assert again.returncode == 0 and "every seed's run has finished already" in again.stdout


@pytest.mark.slow
def test_ctrl_c_stops_every_seed_with_a_checkpoint_and_resume_finishes_them(tmp_path):
    run = tmp_path / "seeds"
    tiny = ["--total-timesteps", "8192", "--checkpoint-every", "256", *TINY["ppo"]]
    command = _command(run, "--seeds", "0,1", "--workers", "2", *tiny)
    process = subprocess.Popen(command, cwd=REPO, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL, start_new_session=True)  # fmt: skip
    seeds = [RunCheckpoints(run / f"seed{seed}" / "checkpoints") for seed in (0, 1)]
    deadline = time.monotonic() + 300
    try:
        while any(seed.latest() is None for seed in seeds):
            assert process.poll() is None, "the runs ended before their first checkpoints"
            assert time.monotonic() < deadline, "no checkpoints within 300 s"
            time.sleep(0.02)
        os.killpg(process.pid, signal.SIGINT)  # as Ctrl-C in a terminal: every process
        assert process.wait(timeout=300) == 128 + signal.SIGINT
    finally:
        if process.poll() is None:
            process.kill()
    for seed in (0, 1):
        assert 256 <= _steps(seeds[seed].latest()) < 8192
        assert not (run / f"seed{seed}" / "policy").exists()
    resumed = _train(run, "--seeds", "0,1", "--resume", *tiny)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert all(_steps(seed.latest()) == 8192 for seed in seeds)


def test_a_run_with_the_behaviour_cloning_term_logs_it(tmp_path):
    run = tmp_path / "run"
    done = _train(
        run,
        "--total-timesteps", "512", *TINY["ppo"],
        "--bc-weight", "0.5", "--bc-demonstrations", "64",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    config = json.loads((run / "config.json").read_text())
    assert config["regulariser"]["weight"] == 0.5
    curves = (run / "policy" / "learning_curves.csv").read_text()
    assert "regulariser/bc_mse" in curves and "regulariser/bc_weight" in curves
    training = load_policy(run / "policy").config["training"]
    assert training["regulariser"] == config["regulariser"]
