"""Sample efficiency: what training runs can do after so many env steps, from their checkpoints.

The learning curves beside a card are the training episodes' own statistics: a stochastic policy,
frictions drawn from the training bands. This measures the deterministic policy of each saved
checkpoint the way ``eval.py`` measures a shipped agent, on held-out seeds: its walk rate at the
low-friction edge and its MCOT+ on dry ground, against env steps, for every run (every training
seed, residual and plain alike) next to the reference the residual agents start from.

    python benchmarks/sample_efficiency.py \\
        --run residual-ppo/seed0=runs/residual-ppo/seed0 --run torque-ppo/seed0=runs/torque-ppo \\
        --every 200000 --out runs/sample-efficiency

Each checkpoint is exported once into ``<run>/exports/step_<N>/`` (a policy folder as
``train.py`` writes one), and the episodes are one ``eval.py`` sweep in ``--out``: interrupted,
the same command goes on with the episodes that ``results.csv`` lacks. ``--out`` then holds
``sample_efficiency.csv`` (one row per run, step and mu) and ``sample_efficiency.png``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import statistics
from collections import defaultdict
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from slippery_biped_env.agents.envs import make_vec_env
from slippery_biped_env.agents.exported import CONFIG_FILE, export_policy
from slippery_biped_env.agents.resume import RunCheckpoints
from slippery_biped_env.evaluation.harness import RunOptions, evaluate
from slippery_biped_env.evaluation.policies import SLIPPERY_REFERENCE as REFERENCE
from slippery_biped_env.evaluation.results import EpisodeResult
from slippery_biped_env.evaluation.sweep import Sweep

STEP_PREFIX = "step_"


def export_checkpoint(run_dir: Path, checkpoint: Path, steps: int) -> Path:
    """The checkpoint's deterministic policy as an exported folder (made once, then reused)."""
    target = run_dir / "exports" / f"{STEP_PREFIX}{steps}"
    if (target / CONFIG_FILE).is_file():
        return target
    config = json.loads((run_dir / "config.json").read_text())
    venv = make_vec_env(config["env_id"], config["env_kwargs"], 1, vec_env="dummy")
    model = RunCheckpoints.load(checkpoint, config["algorithm"], venv.venv)
    training = {"run_dir": str(run_dir), "num_timesteps": steps, "seed": config["seed"]}
    export_policy(
        model,
        target,
        name=config["agent"],
        env_id=config["env_id"],
        env_kwargs=config["env_kwargs"],
        training=training,
        vec_normalize=model.get_vec_normalize_env(),
    )
    venv.close()
    return target


def _runs(specs: list[str]) -> dict[str, Path]:
    runs = {}
    for spec in specs:
        label, _, folder = spec.partition("=")
        if not (label and folder and "/" in label):
            raise SystemExit(f"--run {spec!r}: write GROUP/SEED=RUN_DIR, e.g. ppo/seed0=runs/a")
        if not (Path(folder) / "config.json").is_file():
            raise SystemExit(f"--run {spec!r}: {folder} holds no training run (config.json)")
        runs[label] = Path(folder)
    return runs


@dataclass(frozen=True)
class Point:
    """One run's checkpoint at one mu: its held-out episodes summarised."""

    run: str
    steps: int
    mu: float
    episodes: int
    walk_rate: float
    mcot_plus_median: float  # of the walking episodes; NaN if none walked


def summarise(
    results: list[EpisodeResult],
    agents: dict[str, tuple[str, int]],
    low_mu: list[float],
    dry_mu: float,
) -> list[Point]:
    """One point per (run, step, mu) of the low-friction edge and dry ground."""
    by_key: dict[tuple[str, float], list[EpisodeResult]] = defaultdict(list)
    for result in results:
        by_key[(result.agent, result.mu)].append(result)
    points = []
    for (agent, mu), episodes in sorted(by_key.items()):
        if agent not in agents or mu not in (*low_mu, dry_mu):
            continue
        label, steps = agents[agent]
        walking = [e.mcot_plus for e in episodes if e.walked and math.isfinite(e.mcot_plus)]
        points.append(
            Point(
                run=label,
                steps=steps,
                mu=mu,
                episodes=len(episodes),
                walk_rate=sum(e.walked for e in episodes) / len(episodes),
                mcot_plus_median=statistics.median(walking) if walking else math.nan,
            )
        )
    return points


def plot(points: list[Point], low_mu: list[float], dry_mu: float, path: Path) -> None:
    """One panel per low-friction mu (walk rate), then dry ground's walk rate and MCOT+, against
    env steps: a line per run, coloured by its group, the reference dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [(mu, "walk_rate", f"mu {mu:g}", "walk rate") for mu in (*low_mu, dry_mu)]
    panels.append((dry_mu, "mcot_plus_median", f"mu {dry_mu:g}", "MCOT+ (walking episodes)"))
    figure, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.6))
    groups = sorted({p.run.split("/")[0] for p in points if p.run != REFERENCE})
    colours = {group: f"C{index}" for index, group in enumerate(groups)}
    markers = "osD^v<>"
    for axis, (mu, field, title, ylabel) in zip(axes, panels, strict=True):
        for index, run in enumerate(sorted({p.run for p in points})):
            mine = sorted((p for p in points if p.run == run and p.mu == mu), key=lambda p: p.steps)
            values = [getattr(p, field) for p in mine]
            if run == REFERENCE:
                axis.axhline(values[0], color="k", linestyle="--", label="reference")
                continue
            axis.plot(
                [p.steps / 1e6 for p in mine],
                values,
                color=colours[run.split("/")[0]],
                marker=markers[index % len(markers)],
                alpha=0.8,
                label=run,
            )
        axis.set(xlabel="env steps (millions)", ylabel=ylabel, title=title)
        if field == "walk_rate":
            axis.set_ylim(-0.05, 1.05)
    axes[0].legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", action="append", required=True, help="GROUP/SEED=RUN_DIR")
    parser.add_argument("--every", type=int, default=200_000, help="env steps between points")
    parser.add_argument("--low-mu", default="0.06,0.07", help="the edge's grid mu")
    parser.add_argument("--dry-mu", type=float, default=1.0)
    parser.add_argument("--seeds", type=int, default=10, help="episodes per mu and checkpoint")
    parser.add_argument("--first-seed", type=int, default=8000)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    low_mu = [float(mu) for mu in args.low_mu.split(",")]
    agents: dict[str, tuple[str, int]] = {REFERENCE: (REFERENCE, 0)}
    gaits = set()
    for label, run_dir in _runs(args.run).items():
        config = json.loads((run_dir / "config.json").read_text())
        gaits.add(config["env_kwargs"]["gait"])
        for steps, checkpoint in RunCheckpoints(run_dir / "checkpoints").by_steps().items():
            if steps % args.every == 0:
                folder = export_checkpoint(run_dir, checkpoint, steps)
                agents[str(folder)] = (label, steps)
                print(f"{label} at {steps:,} steps: {folder}")
    if len(gaits) != 1:
        raise SystemExit(f"the runs use different gaits ({sorted(gaits)}): one reference only")
    sweep = Sweep(
        agents=tuple(agents),
        controllers=("pd",),
        gaits=(gaits.pop(),),
        mu_grid=(*low_mu, args.dry_mu),
        seeds=tuple(range(args.first_seed, args.first_seed + args.seeds)),
    )
    outcome = evaluate(sweep, RunOptions(out=args.out, workers=args.workers, report=False))
    points = summarise(outcome.results, agents, low_mu, args.dry_mu)
    with open(args.out / "sample_efficiency.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=[f.name for f in fields(Point)])
        writer.writeheader()
        writer.writerows(asdict(point) for point in points)
    plot(points, low_mu, args.dry_mu, args.out / "sample_efficiency.png")
    print(f"wrote {args.out / 'sample_efficiency.csv'} and sample_efficiency.png")


if __name__ == "__main__":
    main()
