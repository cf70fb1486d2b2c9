"""Train an agent on SlipperyBiped: residual PPO or SAC over the HZD reference, or plain RL.

    python train.py                                        # residual PPO, 1M steps, seed 0
    python train.py --algorithm sac                        # residual SAC, 300k steps
    python train.py --action-mode torque                   # plain PPO on the motors
    python train.py --run-dir runs/mine --resume           # go on from the last checkpoint
    python train.py --seeds 0,1,2 --run-dir runs/three     # one training per seed, in parallel
    tensorboard --logdir runs

The run directory holds config.json (the resolved configuration and the commands that ran),
tb/ (TensorBoard: SB3's losses plus fall rate, MCOT+, speed, slip per step and termination
reasons), checkpoints/step_<N>/ (every --checkpoint-every steps and on SIGINT/SIGTERM, which
end the run after the current rollout) and, when training completes, policy/: the policy as
safetensors + JSON with its card and learning curves, loadable without unpickling by
slippery_biped_env.agents.exported.load_policy. With --export-shipped it is also written to
slippery_biped_env/agents/shipped/<agent>/. Every agent's defaults live in
slippery_biped_env.agents.builders.AGENTS.

With --seeds, each seed is a training of its own in <run-dir>/seed<N>, run as parallel tasks by
eval.py's executors (slippery_biped_env.evaluation.executors): a pool of local processes, --workers
at a time, or Ray tasks with --executor ray (--address for a cluster whose nodes have this package).
A signal stops every training at its next rollout with a checkpoint; resuming with the same --seeds
and the same --run-dir goes on with the seeds that did not finish.
"""

from __future__ import annotations

import json
import math
import os
import platform
import shlex
import signal
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated, Any, Literal

import stable_baselines3
import torch
import tyro
from stable_baselines3.common.callbacks import CallbackList

import slippery_biped_env
from slippery_biped_env.agents.builders import (
    AGENTS,
    agent_name,
    build_model,
    hyperparameters,
    steps_per_rollout,
)
from slippery_biped_env.agents.callbacks import WalkingMetricsCallback
from slippery_biped_env.agents.cards import write_card
from slippery_biped_env.agents.curves import export_learning_curves
from slippery_biped_env.agents.envs import FrictionBands, make_vec_env
from slippery_biped_env.agents.exported import SHIPPED_DIR, export_policy
from slippery_biped_env.agents.regulariser import BehaviourCloningLogger, BehaviourCloningTerm
from slippery_biped_env.agents.resume import CheckpointCallback, GracefulStop, RunCheckpoints
from slippery_biped_env.agents.warm_start import clone_into, expert_rollouts
from slippery_biped_env.envs import LATEST_ENV_ID

#: First episode seed of the warm start's demonstrations (training episodes count from --seed,
#: evaluation episodes from 1000: these overlap neither).
DEMONSTRATION_SEED = 100_000
#: ... and of the behaviour-cloning term's (--bc-weight), apart from the warm start's.
REGULARISER_SEED = 200_000


def _default(text: str) -> Any:
    """The help's default for an option whose None stands for a value worked out at run time:
    tyro would print "(default: None)"; this says what None means, once."""
    return tyro.conf.arg(help_behavior_hint=f"(default: {text})")


@dataclass
class Args:
    algorithm: Literal["ppo", "sac"] = "ppo"
    """learning algorithm (stable-baselines3)"""
    action_mode: Literal["residual", "torque"] = "residual"
    """'residual': a torque added to the HZD reference controller; 'torque': the motors alone"""
    gait: str = "slippery-0.30"
    """the reference gait: a shipped gait's name or a gait file"""
    friction: tuple[float, float] = (0.05, 1.0)
    """range of the friction coefficient mu, drawn per episode (low high)"""
    friction_distribution: Literal["uniform", "log-uniform"] = "uniform"
    """how mu is drawn from --friction: uniformly, or uniformly in log mu (more low-mu episodes)"""
    friction_bands: str = ""
    """instead of --friction's range, hold friction bands at fixed shares of the episodes, as a
    JSON list of [low, high, share] (shares summing to 1; mu log-uniform inside a band), e.g.
    '[[0.05, 0.1, 0.4], [0.1, 0.3, 0.3], [0.3, 1.0, 0.3]]' keeps 40 % of the episodes at the
    low-friction edge (slippery_biped_env.agents.envs.FrictionBands); each episode's band is in its
    summary"""
    warm_start: Literal["none", "io"] = "none"
    """kick-start a residual agent by cloning this reference controller's residual over the env's
    own (slippery_biped_env.agents.warm_start): 'io' makes a PD-residual agent start out walking
    like IO does"""
    warm_start_steps: int = 20_000
    """env steps of expert demonstrations for --warm-start (apart from --total-timesteps, which
    counts the RL steps)"""
    bc_weight: float = 0.0
    """weight of a behaviour-cloning term that holds the --bc-expert's skill at low friction while
    RL refines the rest: every actor update also minimises bc_weight x the mean squared error
    between the policy's deterministic action and the expert's residual, on demonstrations drawn
    once at --bc-friction (slippery_biped_env.agents.regulariser; TensorBoard: regulariser/bc_mse);
    0: off"""
    bc_expert: Literal["io", "pd"] = "io"
    """the demonstrator of --bc-weight: this reference controller acting through the env's own
    ('pd' over the env's PD reference is a zero residual: it holds the reference's own walking
    at low friction, where a fine-tuned gait loses it)"""
    bc_friction: tuple[float, float] = (0.05, 0.12)
    """the friction range of --bc-weight's demonstrations (low high): the edge to keep"""
    bc_demonstrations: int = 20_000
    """env steps of --bc-weight's demonstrations (apart from --total-timesteps)"""
    total_timesteps: Annotated[int | None, _default("the agent's budget, 1M PPO, 300k SAC")] = None
    """env steps in all, resumed ones included"""
    n_envs: Annotated[int | None, _default("4 for PPO, 1 for SAC")] = None
    """envs stepped together"""
    seed: int = 0
    """seed of the model and of the envs' episodes"""
    seeds: str = ""
    """instead of --seed, several trainings, one per seed, as comma-separated seeds (e.g.
    '0,1,2'): each in <run-dir>/seed<N>, run in parallel (--executor, --workers)"""
    executor: Literal["local", "ray"] = "local"
    """with --seeds: local worker processes, or Ray tasks"""
    workers: Annotated[int | None, _default("one per seed, at most the CPU count")] = None
    """with --seeds: trainings run at the same time (1: one after the other, in this process)"""
    address: Annotated[str | None, _default("Ray started on this machine")] = None
    """with --seeds and --executor ray: the Ray cluster's address"""
    run_dir: Annotated[Path | None, _default("runs/<agent>-seed<seed>-<date>-<time>")] = None
    """run directory"""
    resume: bool = False
    """continue --run-dir from its last checkpoint with its saved config (may raise the total)"""
    checkpoint_every: int = 50_000
    """env steps between checkpoints (taken at the next rollout start)"""
    env_id: str = LATEST_ENV_ID
    """registered environment id"""
    env_kwargs: str = "{}"
    """further gym.make kwargs as JSON, e.g. '{"energy_cost_weight": 2.0}'"""
    hyperparameters: str = "{}"
    """overrides of the agent's SB3 hyperparameters as JSON, e.g. '{"learning_rate": 1e-4}'"""
    normalize_reward: Annotated[bool | None, _default("yes for PPO, no for SAC")] = None
    """normalise rewards too, not only observations"""
    vec_env: Literal["batched", "dummy", "subproc"] = "batched"
    """how the envs are stepped: 'batched', one gym.make_vec VectorEnv in this process (the same
    episodes as 'dummy', single envs in this process, with less per-step overhead); 'subproc',
    one worker process each"""
    export_shipped: bool = False
    """also export the final policy into slippery_biped_env/agents/shipped/<name>/ (package data)"""
    name: Annotated[str | None, _default("the agent's, e.g. residual-ppo")] = None
    """the exported policy's name, and its folder under slippery_biped_env/agents/shipped/: a
    variant of an agent
    (say, one that observes the friction estimate) ships beside it; may be given on --resume"""
    progress_bar: bool = True
    """show a progress bar"""
    device: str = "cpu"
    """torch device"""
    torch_threads: int = 1
    """torch's CPU threads: these small networks gain nothing from more, and on a busy CPU extra
    threads wait for each other (SAC ran 10x slower with 2 threads on 2 shared cores)"""


def resolve(args: Args) -> dict[str, Any]:
    """The run's full configuration from the arguments, checked before any work starts."""
    name = agent_name(args.algorithm, args.action_mode)
    recipe = AGENTS[name]
    extra = _json_object(args.env_kwargs, "--env-kwargs")
    for own in ("friction", "friction_distribution", "gait", "action_mode"):
        if own in extra:
            raise ValueError(f"--env-kwargs must not set {own!r}: use --{own.replace('_', '-')}")
    low, high = args.friction
    if not 0 < low <= high:
        raise ValueError(f"--friction needs 0 < low <= high, not {args.friction}")
    bands = _friction_bands(args.friction_bands)
    if args.warm_start != "none" and args.action_mode != "residual":
        raise ValueError("--warm-start clones a residual: it needs --action-mode residual")
    if args.warm_start != "none" and args.warm_start_steps < 1:
        raise ValueError(f"--warm-start-steps must be at least 1, not {args.warm_start_steps}")
    regulariser = _regulariser(args)
    resolved = hyperparameters(name, _json_object(args.hyperparameters, "--hyperparameters"))
    n_envs = recipe.n_envs if args.n_envs is None else args.n_envs
    if n_envs < 1:
        raise ValueError(f"--n-envs must be at least 1, not {n_envs}")
    total = recipe.total_timesteps if args.total_timesteps is None else args.total_timesteps
    rollout = steps_per_rollout(name, resolved, n_envs)
    _check_total(total, rollout)
    if args.checkpoint_every < 1:
        raise ValueError(f"--checkpoint-every must be at least 1, not {args.checkpoint_every}")
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return {
        "agent": name,
        "name": args.name or name,
        "description": recipe.description,
        "algorithm": args.algorithm,
        "env_id": args.env_id,
        "env_kwargs": {
            "friction": [low, high],
            "friction_distribution": args.friction_distribution,
            "gait": args.gait,
            "action_mode": args.action_mode,
            **extra,
        },
        "friction_bands": bands,
        "total_timesteps": total,
        "n_envs": n_envs,
        "steps_per_rollout": rollout,
        "seed": args.seed,
        "hyperparameters": resolved,
        "normalize_reward": recipe.normalize_reward
        if args.normalize_reward is None
        else args.normalize_reward,
        "vec_env": args.vec_env,
        "warm_start": None
        if args.warm_start == "none"
        else {"expert": args.warm_start, "steps": args.warm_start_steps},
        "regulariser": regulariser,
        "checkpoint_every": args.checkpoint_every,
        "device": args.device,
        "run_dir": str(args.run_dir or Path("runs") / f"{name}-seed{args.seed}-{stamp}"),
        "commands": [],
        "versions": {
            "slippery_biped_env": slippery_biped_env.__version__,
            "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__,
            "python": platform.python_version(),
        },
        "machine": {"cpu_count": os.cpu_count(), "platform": platform.platform()},
    }


def _export_name(config: dict[str, Any]) -> str:
    """The exported policy's name (a run configured before --name existed: its agent's)."""
    name = str(config.get("name") or config["agent"])
    if not name or "/" in name or name.startswith("."):
        raise ValueError(f"--name must be a plain folder name, not {name!r}")
    return name


def _regulariser(args: Args) -> dict[str, Any] | None:
    """The behaviour-cloning term's settings (None without --bc-weight), checked."""
    if not (math.isfinite(args.bc_weight) and args.bc_weight >= 0):
        raise ValueError(f"--bc-weight must be a non-negative number, not {args.bc_weight}")
    if args.bc_weight == 0:
        return None
    if args.action_mode != "residual":
        raise ValueError("--bc-weight clones a residual: it needs --action-mode residual")
    low, high = args.bc_friction
    if not 0 < low <= high:
        raise ValueError(f"--bc-friction needs 0 < low <= high, not {args.bc_friction}")
    if args.bc_demonstrations < 1:
        raise ValueError(f"--bc-demonstrations must be at least 1, not {args.bc_demonstrations}")
    return {
        "kind": "behaviour_cloning",
        "weight": args.bc_weight,
        "expert": args.bc_expert,
        "friction": [low, high],
        "steps": args.bc_demonstrations,
    }


def _friction_bands(text: str) -> list[list[float]] | None:
    """--friction-bands, checked as FrictionBands checks it (None: not given)."""
    if not text:
        return None
    try:
        bands = json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f"--friction-bands must be a JSON list: {error}") from None
    if not isinstance(bands, list) or not all(isinstance(band, list) for band in bands):
        raise ValueError(f"--friction-bands must be a list of [low, high, share], not {text!r}")
    FrictionBands.check(bands)
    return bands


def _json_object(text: str, flag: str) -> dict[str, Any]:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f"{flag} must be a JSON object: {error}") from None
    if not isinstance(value, dict):
        raise ValueError(f"{flag} must be a JSON object, not {text!r}")
    return value


def _check_total(total: int, rollout: int) -> None:
    """Training stops at rollout boundaries, so the total must be a whole number of rollouts."""
    if total < 1 or total % rollout:
        below, above = total // rollout * rollout, (total // rollout + 1) * rollout
        example = f"{below} or {above}" if below > 0 else f"{rollout}"
        raise ValueError(
            f"--total-timesteps must be a positive multiple of the {rollout} steps of a rollout "
            f"(n_envs x steps per env), not {total}: e.g. {example}"
        )


def configure(args: Args) -> tuple[dict[str, Any], Path | None]:
    """(the run's configuration, the checkpoint to resume from or None); a ValueError names
    what is wrong with the arguments."""
    if args.torch_threads < 1:
        raise ValueError(f"--torch-threads must be at least 1, not {args.torch_threads}")
    if not args.resume:
        config = resolve(args)
        if (Path(config["run_dir"]) / "config.json").exists():
            raise ValueError(
                f"{config['run_dir']} holds a run already: --resume it or pick another"
            )
        _export_name(config)
        return config, None
    if args.run_dir is None or not (args.run_dir / "config.json").is_file():
        raise ValueError(f"--resume needs a --run-dir with a config.json, not {args.run_dir}")
    config = json.loads((args.run_dir / "config.json").read_text())
    config["run_dir"] = str(args.run_dir)
    if args.name is not None:
        config["name"] = args.name
        _export_name(config)
    if args.total_timesteps is not None:
        _check_total(args.total_timesteps, config["steps_per_rollout"])
        config["total_timesteps"] = args.total_timesteps
    checkpoint = RunCheckpoints(args.run_dir / "checkpoints").latest()
    if checkpoint is None:
        raise ValueError(f"{args.run_dir} has no checkpoint to resume from")
    done = RunCheckpoints.state(checkpoint)["num_timesteps"]
    if done > config["total_timesteps"]:
        raise ValueError(f"the run is at {done} steps already, beyond {config['total_timesteps']}")
    return config, checkpoint


def warm_start(model: Any, config: dict[str, Any], progress_bar: bool) -> float:
    """Clone the expert's residual into the fresh ``model``
    (:mod:`slippery_biped_env.agents.warm_start`); returns
    the fit's final mean squared error (actions in [-1, 1])."""
    expert, steps = config["warm_start"]["expert"], config["warm_start"]["steps"]
    demonstrations = expert_rollouts(
        config["env_id"],
        config["env_kwargs"],
        expert,
        steps,
        seed=DEMONSTRATION_SEED + config["seed"],
        progress_bar=progress_bar,
    )
    mse = clone_into(model, demonstrations, seed=config["seed"])[-1]
    print(f"warm start: {steps:,} steps of the {expert} reference cloned, mse {mse:.2e}")
    return mse


def regularise(model: Any, config: dict[str, Any], progress_bar: bool) -> BehaviourCloningTerm:
    """Attach the behaviour-cloning term to ``model``
    (:mod:`slippery_biped_env.agents.regulariser`), on
    demonstrations drawn at the configured friction (the same ones on every resume)."""
    settings = config["regulariser"]
    low, high = settings["friction"]
    demonstrations = expert_rollouts(
        config["env_id"],
        {**config["env_kwargs"], "friction": [low, high]},
        settings["expert"],
        settings["steps"],
        seed=REGULARISER_SEED + config["seed"],
        progress_bar=progress_bar,
    )
    print(
        f"behaviour cloning: weight {settings['weight']:g} on {settings['steps']:,} steps of the "
        f"{settings['expert']} reference at mu {low:g}-{high:g}"
    )
    return BehaviourCloningTerm(model, demonstrations, settings["weight"], seed=config["seed"])


def seed_runs(args: Args) -> list[Args]:
    """The trainings --seeds asks for: these arguments once per seed, in <run-dir>/seed<N>
    (<run-dir> defaulting to runs/<agent>-seeds<first>-<last>-<date>-<time>). Resuming, a seed
    whose run has finished (its policy exported) is left out."""
    try:
        seeds = [int(seed) for seed in args.seeds.split(",")]
    except ValueError:
        raise ValueError(f"--seeds must be comma-separated integers, not {args.seeds!r}") from None
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds names a seed twice: {args.seeds!r}")
    parent = args.run_dir
    if parent is None:
        if args.resume:
            raise ValueError("--resume with --seeds needs the --run-dir of the seeds' runs")
        name = agent_name(args.algorithm, args.action_mode)
        stamp = time.strftime("%Y%m%d-%H%M%S")
        parent = Path("runs") / f"{name}-seeds{seeds[0]}-{seeds[-1]}-{stamp}"
    runs = [
        replace(args, seed=seed, seeds="", run_dir=parent / f"seed{seed}", progress_bar=False)
        for seed in seeds
    ]
    if args.resume:  # finished seeds are left out; one that never started starts now
        runs = [
            replace(run, resume=(run.run_dir / "config.json").is_file())  # type: ignore[operator]
            for run in runs
            if not (run.run_dir / "policy").is_dir()  # type: ignore[operator]
        ]
    return runs


def _train_seed(args: Args) -> tuple[int, int]:
    """One seed's training in an executor's worker: (seed, exit status)."""
    try:
        return args.seed, main(args)
    except SystemExit as error:  # bad arguments, reported by main
        print(error, file=sys.stderr)
        return args.seed, 2


def train_seeds(args: Args) -> int:
    """Every seed's training (:func:`seed_runs`) as parallel tasks; 0 if all finished."""
    from slippery_biped_env.evaluation.executors import (
        executor_for,  # (the executors eval.py runs episodes with)
    )

    try:
        runs = seed_runs(args)
        for run in runs:  # every seed's arguments checked before any work starts
            configure(run)
        workers = args.workers or max(1, min(len(runs), os.cpu_count() or 1))
        executor = executor_for(args.executor, workers, args.address)
    except ValueError as error:
        raise SystemExit(f"train.py: {error}") from None
    if not runs:
        print("every seed's run has finished already")
        return 0
    where = ", ".join(str(run.run_dir) for run in runs)
    print(f"{len(runs)} trainings ({where}), {workers} at a time", flush=True)
    statuses: dict[int, int] = {}

    def finished(result: tuple[int, int]) -> None:
        seed, status = result
        statuses[seed] = status
        verdict = "done" if status == 0 else f"stopped (exit status {status})"
        print(f"seed {seed}: {verdict} [{len(statuses)}/{len(runs)}]", flush=True)

    try:
        executor.map(_train_seed, runs, finished)
    except KeyboardInterrupt:  # the workers got it too: each checkpointed at its next rollout
        print("stopped; go on with the same command and --resume", file=sys.stderr)
        return 128 + signal.SIGINT
    return max(statuses.values(), default=0)


def main(args: Args) -> int:
    if args.seeds:
        return train_seeds(args)
    try:
        config, checkpoint = configure(args)
    except ValueError as error:  # bad arguments: say which, before any work, without a traceback
        raise SystemExit(f"train.py: {error}") from None
    torch.set_num_threads(args.torch_threads)
    run_dir = Path(config["run_dir"])
    config["commands"].append(shlex.join(["python", "train.py", *sys.argv[1:]]))
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.json").write_text(json.dumps(config, indent=2) + "\n")
    total = config["total_timesteps"]
    print(f"{config['agent']} on {config['env_id']}, {total:,} steps, in {run_dir}")

    # Envs and model: fresh, or exactly as the last checkpoint left them.
    venv = make_vec_env(
        config["env_id"],
        config["env_kwargs"],
        config["n_envs"],
        vec_env=config["vec_env"],
        normalize_reward=config["normalize_reward"],
        gamma=config["hyperparameters"]["gamma"],
        friction_bands=config.get("friction_bands"),
    )
    checkpoints = RunCheckpoints(run_dir / "checkpoints")
    tensorboard = run_dir / "tb"
    if checkpoint is None:
        model = build_model(
            config["agent"],
            venv,
            seed=config["seed"],
            overrides=config["hyperparameters"],
            tensorboard_log=tensorboard,
            device=config["device"],
        )
        wall_before_s = 0.0
        if config.get("warm_start"):
            config["warm_start"]["clone_mse"] = warm_start(model, config, args.progress_bar)
            (run_dir / "config.json").write_text(json.dumps(config, indent=2) + "\n")
    else:
        model = RunCheckpoints.load(
            checkpoint,
            config["algorithm"],
            venv.venv,
            device=config["device"],
            tensorboard_log=str(tensorboard),
        )
        model.set_random_seed(config["seed"] + model.num_timesteps)  # new episodes, not repeats
        wall_before_s = RunCheckpoints.state(checkpoint)["wall_time_s"]
        print(f"resuming from {checkpoint} at {model.num_timesteps:,} steps")

    # Train, checkpointing at rollout starts; a signal ends the run at the next one.
    started = time.monotonic()

    def state() -> dict[str, Any]:
        wall_time_s = wall_before_s + time.monotonic() - started
        return {"wall_time_s": wall_time_s, "commands": config["commands"]}

    callbacks: list[Any] = [WalkingMetricsCallback()]
    if config.get("regulariser"):
        callbacks.append(BehaviourCloningLogger(regularise(model, config, args.progress_bar)))
    stop = GracefulStop().install()
    saver = CheckpointCallback(
        checkpoints, config["checkpoint_every"], stop, state, last_saved_steps=model.num_timesteps
    )
    model.learn(
        total_timesteps=total - model.num_timesteps,
        callback=CallbackList([*callbacks, saver]),
        reset_num_timesteps=checkpoint is None,
        tb_log_name="train",
        progress_bar=args.progress_bar,
    )
    stop.restore()
    if saver.stopped:
        print(f"stopped by signal {stop.requested} at {saver.last_saved_steps:,} steps; go on with")
        print(f"  python train.py --run-dir {shlex.quote(str(run_dir))} --resume")
        venv.close()
        return 128 + int(stop.requested or 0)

    # Done: a last checkpoint (to train on later), then the policy without pickles, with its card.
    if saver.last_saved_steps != model.num_timesteps:
        saver.save()
    training = {
        "description": config["description"],
        "commands": config["commands"],
        "num_timesteps": model.num_timesteps,
        "seed": config["seed"],
        "wall_time_s": state()["wall_time_s"],
        "n_envs": config["n_envs"],
        "hyperparameters": config["hyperparameters"],
        "normalize_reward": config["normalize_reward"],
        "friction_bands": config.get("friction_bands"),
        "warm_start": config.get("warm_start"),
        "regulariser": config.get("regulariser"),
        "versions": config["versions"],
        "machine": config["machine"],
    }
    targets = [run_dir / "policy"] + (
        [SHIPPED_DIR / _export_name(config)] if args.export_shipped else []
    )
    for target in targets:
        export_policy(
            model,
            target,
            name=_export_name(config),
            env_id=config["env_id"],
            env_kwargs=config["env_kwargs"],
            training=training,
            vec_normalize=model.get_vec_normalize_env(),
        )
        export_learning_curves(run_dir, target)
        write_card(target)
        print(f"exported {target}")
    venv.close()
    return 0


if __name__ == "__main__":
    # The module docstring is the --help text, printed as it stands: plain text, no reST markup,
    # and no line that starts with anything but a letter (tyro breaks the line before one).
    sys.exit(main(tyro.cli(Args, description=__doc__)))
