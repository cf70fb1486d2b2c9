"""The command line of ``eval.py``: arguments, presets, and clear errors before any work.

Defaults (``python eval.py``): the reference sticky and slippery gaits at the paper's four speeds
under PD and IO, every shipped agent on its own gait, frictions 0.05-1.0 (9 values), 5 seeds,
30 s episodes. ``--quick``: the 0.30 m/s gaits only and 2 seeds. Any grid argument given
explicitly overrides the preset.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from dataclasses import dataclass, replace
from datetime import datetime
from pathlib import Path

from slippery_biped_env.envs import EPISODE_SECONDS
from slippery_biped_env.metrics import STEADY_AFTER_S

__all__ = ["DEFAULT", "QUICK", "Preset", "build_parser", "main"]


@dataclass(frozen=True)
class Preset:
    """A sweep's grid before the command line's explicit arguments override it."""

    mu: tuple[float, ...] = (0.05, 0.08, 0.1, 0.12, 0.15, 0.2, 0.3, 0.5, 1.0)
    seeds: int = 5
    gaits: tuple[str, ...] | None = None  # None: the references' gaits at the paper's speeds
    controllers: tuple[str, ...] | None = None  # None: every reference controller
    episode_seconds: float = EPISODE_SECONDS
    transient_seconds: float = STEADY_AFTER_S


DEFAULT = Preset()
#: The patch frictions of ``--scenario transitions`` unless ``--mu`` is given.
TRANSITION_PATCH_MUS = (0.1, 0.07, 0.05)
QUICK = replace(DEFAULT, seeds=2, gaits=("sticky-0.30", "slippery-0.30"))

_EPILOG = """\
Time, measured on this project's 2-core machine with the references and the three shipped agents
(855 episodes by default, 126 with --quick), while the machine was shared with other work
(load 2-4): the default run {default}, --quick {quick}, each with the paper reproduction and
the figures; less on an idle machine. Those times are of SlipperyBiped-v1's continuous
references: on v2, the default since 0.4, a reference samples its controller at 1 kHz and costs
3-5x more (40 % of the default sweep took 19 minutes, the episodes standing in double support on
ice the slowest). A surviving 30 s episode costs 0.3-0.7 s of CPU for a v1 reference (a fall far
less) and about 1.3 s for an agent; each further shipped agent adds 45 episodes to the default
run and 18 to --quick. --video adds about a minute (software
rendering), --save-dataset about half a minute.

Run folder (--out): sweep.json, results.csv (one row per episode), summary.json, report.md,
reproduction.md/.json, figures/*.png, and video.mp4 / datasets/ when asked. Every file is written
atomically. Rerunning the same sweep into the same folder (or --resume FOLDER) runs only the
episodes results.csv lacks.
"""
#: Wall-clock times of the epilog, measured as it says.
MEASURED = {"default": "6.9 minutes", "quick": "78 s"}


def _floats(text: str) -> list[float]:
    values = []
    for token in text.replace(",", " ").split():
        try:
            values.append(float(token))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{token!r} is not a number") from None
    if not values:
        raise argparse.ArgumentTypeError("no friction values")
    return values


def _names(text: str) -> list[str]:
    names = [t for t in text.replace(",", " ").split() if t]
    if not names:
        raise argparse.ArgumentTypeError("no names")
    return names


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python eval.py",
        description="Evaluate the reference HZD controllers and the shipped residual-RL agents "
        "of SlipperyBiped-v2 on falls and MCOT+ across friction and speed, and reproduce the "
        "paper's claims: results table, report with tables, figures, optional video and "
        "Minari datasets.",
        epilog=_EPILOG.format(**MEASURED),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    grid = parser.add_argument_group("the sweep (defaults: see --quick and the description)")
    grid.add_argument(
        "--quick", action="store_true", help="a small sweep: the 0.30 m/s gaits only, 2 seeds"
    )
    grid.add_argument(
        "--agents",
        type=_names,
        default=None,
        metavar="NAMES",
        help="comma-separated agents (default: every one; see --list-agents), or the folder of"
        " an exported policy, such as a training run's policy/",
    )
    grid.add_argument(
        "--controllers",
        type=_names,
        default=None,
        metavar="NAMES",
        help="reference controllers, from pd, io (default: pd,io); shipped agents keep their own",
    )
    grid.add_argument(
        "--gaits",
        type=_names,
        default=None,
        metavar="NAMES",
        help="gaits the references run, names or files (default: sticky-* and "
        "slippery-* at 0.26, 0.30, 0.38, 0.42 m/s), or adaptive-<speed> for the adaptive "
        "references (reference-adaptive, on the friction estimate, and "
        "reference-adaptive-oracle, on the true mu); shipped agents keep their own",
    )
    grid.add_argument(
        "--mu",
        type=_floats,
        default=None,
        metavar="LIST",
        help="comma-separated friction grid (default: 0.05,0.08,0.1,0.12,0.15,0.2,0.3,0.5,1.0)",
    )
    grid.add_argument(
        "--seeds",
        type=int,
        default=None,
        metavar="N",
        help="seeds per configuration, counted from --first-seed (default: 5; quick: 2)",
    )
    grid.add_argument("--first-seed", type=int, default=0, metavar="S", help="first seed")
    grid.add_argument(
        "--physics",
        default="hybrid",
        metavar="NAME",
        help="the env's physics backend for every episode: hybrid (the exact stick/slip "
        "simulator, default) or mujoco (MuJoCo's soft contact)",
    )
    grid.add_argument(
        "--scenario",
        default="uniform",
        choices=("uniform", "transitions"),
        help="uniform: mu everywhere (default); transitions: dry ground (mu 1.0) with one "
        "unannounced 2 m ice patch of each --mu (default 0.1, 0.07, 0.05) starting 1-3 m ahead, "
        "reported as the walk-through rate per patch mu",
    )
    grid.add_argument(
        "--episode-seconds",
        type=float,
        default=None,
        metavar="S",
        help=f"episode length in simulated seconds (default: {EPISODE_SECONDS:g})",
    )
    grid.add_argument(
        "--transient-seconds",
        type=float,
        default=None,
        metavar="S",
        help=f"start of each episode left out of MCOT+ and slip (default: {STEADY_AFTER_S:g})",
    )
    run = parser.add_argument_group("running")
    run.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="FOLDER",
        help="run folder (default: runs/eval-<timestamp>)",
    )
    run.add_argument(
        "--resume",
        type=Path,
        default=None,
        metavar="FOLDER",
        help="finish the sweep saved in FOLDER (its grid; no grid arguments)",
    )
    run.add_argument(
        "--overwrite", action="store_true", help="discard results of a different sweep in --out"
    )
    run.add_argument(
        "--executor",
        choices=("local", "ray"),
        default="local",
        help="local processes (default) or Ray tasks",
    )
    run.add_argument(
        "--address",
        default=None,
        help="Ray cluster address (with --executor ray; default: start Ray locally)",
    )
    run.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        metavar="N",
        help=f"parallel worker processes (default: the CPU count, {os.cpu_count()}; 1 runs the "
        "episodes in this process)",
    )
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument(
        "--no-report",
        action="store_true",
        help="only results.csv: no reproduction, figures, summary or report",
    )
    outputs = parser.add_argument_group("extra outputs")
    outputs.add_argument(
        "--video",
        action="store_true",
        help="also write video.mp4 (MuJoCo-rendered; needs the video extra)",
    )
    outputs.add_argument(
        "--video-seconds",
        type=float,
        default=6.0,
        metavar="S",
        help="simulated seconds of the video (default 6)",
    )
    outputs.add_argument(
        "--save-dataset",
        action="store_true",
        help="also write Minari datasets of the reference rollouts (needs the minari extra)",
    )
    outputs.add_argument(
        "--dataset-episodes",
        type=int,
        default=18,
        metavar="N",
        help="episodes per dataset, friction cycling through the grid",
    )
    parser.add_argument("--list-agents", action="store_true", help="list the agents and exit")
    return parser


def _sweep(args: argparse.Namespace, parser: argparse.ArgumentParser):
    from slippery_biped_env.control import REFERENCE_CONTROLLERS
    from slippery_biped_env.evaluation.policies import available_agents
    from slippery_biped_env.evaluation.sweep import Sweep
    from slippery_biped_env.gait.library import FAMILIES, PAPER_SPEEDS_MPS

    preset = QUICK if args.quick else DEFAULT
    seeds = preset.seeds if args.seeds is None else args.seeds
    if seeds < 1:
        parser.error(f"--seeds must be at least 1, not {seeds}")
    if args.first_seed < 0:
        parser.error(f"--first-seed must be non-negative, not {args.first_seed}")
    gaits = args.gaits or preset.gaits
    if gaits is None:
        gaits = [f"{family}-{speed:.2f}" for family in FAMILIES for speed in PAPER_SPEEDS_MPS]
    agents = args.agents or _default_agents(available_agents(), list(gaits))
    return Sweep(
        agents=tuple(agents),
        controllers=tuple(args.controllers or preset.controllers or REFERENCE_CONTROLLERS),
        gaits=tuple(gaits),
        mu_grid=tuple(
            args.mu or (TRANSITION_PATCH_MUS if args.scenario == "transitions" else preset.mu)
        ),
        scenario=args.scenario,
        seeds=tuple(range(args.first_seed, args.first_seed + seeds)),
        physics=args.physics,
        episode_seconds=preset.episode_seconds
        if args.episode_seconds is None
        else args.episode_seconds,
        transient_seconds=preset.transient_seconds
        if args.transient_seconds is None
        else args.transient_seconds,
    )


def _default_agents(candidates, gaits: list[str]) -> list[str]:
    """Every agent, less the references that have no gait of their family in ``gaits`` (the
    adaptive ones run only where ``--gaits`` names ``adaptive-<speed>``); unknown gaits are
    left for the sweep to name."""
    from slippery_biped_env.gait.adaptive import family_and_speed

    families = set()
    for gait in gaits:
        with contextlib.suppress(ValueError):
            families.add(family_and_speed(gait)[0])
    return [c.name for c in candidates if not c.reference or c.family in families]


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)

    import json

    from slippery_biped_env.evaluation.harness import RunOptions, evaluate
    from slippery_biped_env.evaluation.policies import available_agents
    from slippery_biped_env.evaluation.sweep import Sweep

    out: Path | None = None
    if args.list_agents:
        for candidate in available_agents():
            kind = "reference" if candidate.reference else f"shipped ({candidate.checkpoint})"
            print(f"{candidate.name}\t{kind}")
        return 0
    try:
        if args.resume is not None:
            grid_given = (
                [
                    name
                    for name in (
                        "agents",
                        "controllers",
                        "gaits",
                        "mu",
                        "seeds",
                        "episode_seconds",
                        "transient_seconds",
                    )
                    if getattr(args, name) is not None
                ]
                + (["quick"] if args.quick else [])
                + (["out"] if args.out else [])
            )
            if grid_given:
                flag = grid_given[0].replace("_", "-")
                parser.error(f"--resume takes the sweep from its folder; drop --{flag}")
            saved = args.resume / "sweep.json"
            if not saved.is_file():
                raise ValueError(f"--resume {args.resume}: no sweep.json there")
            try:
                sweep = Sweep.from_dict(json.loads(saved.read_text()))
            except (TypeError, json.JSONDecodeError) as error:
                raise ValueError(
                    f"--resume {args.resume}: sweep.json is not valid ({error})"
                ) from None
            out = args.resume
        else:
            sweep = _sweep(args, parser)
            out = args.out or Path("runs") / f"eval-{datetime.now():%Y%m%d-%H%M%S}"
        options = RunOptions(
            out=out,
            executor=args.executor,
            address=args.address,
            workers=args.workers,
            progress=not args.no_progress,
            report=not args.no_report,
            video=args.video,
            video_seconds=args.video_seconds,
            dataset=args.save_dataset,
            dataset_episodes=args.dataset_episodes,
            overwrite=args.overwrite,
        )
        outcome = evaluate(sweep, options)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            f"interrupted: finished episodes are saved in {out}/results.csv; "
            f"finish with: python eval.py --resume {out}",
            file=sys.stderr,
        )
        return 130
    walked = sum(r.walked for r in outcome.results)
    print(f"{len(outcome.results)} episodes ({outcome.ran} run now), {walked} walked")
    for name in ("report", "results", "summary"):
        if name in outcome.files:
            print(f"{name}: {outcome.out / outcome.files[name]}")
    return 0
