"""Where each gait walks: zero-residual rollouts of the reference over a friction grid.

For every gait file (or shipped gait name) given, under the PD and the IO reference of
``SlipperyBiped-v2`` (sampled at its default rate), every grid mu and every seed: one episode
of ``--seconds`` simulated seconds with a zero residual. A run *walks* as
:func:`slippery_biped_env.metrics.walks` defines it: it survives and keeps at least half the
gait's nominal speed. The table gives per (gait, controller) the walk rate at each mu, the lowest
mu from which every grid point up to 1.0 walks in at least 95 % of episodes, and the mean speed
and MCOT+ of the walking runs.

Each episode is one line of the JSONL ``--output`` (resumable: a rerun skips what is there, and
Ctrl-C loses at most the episode in progress); ``--report`` prints the table from the file alone.
``--index PATH`` also writes the library index: per gait, controller and mu, the walk rate and
the median speed and MCOT+ of the walking runs, with the package version, env id and reference
rate they were measured with (figures of a simulator version, kept next to the gait files rather
than inside them).

Run: ``PYTHONPATH=. python benchmarks/gait_library.py GAIT [GAIT ...] [--seeds 20]
[--seconds 30] [--output lib.jsonl]``.
"""

from __future__ import annotations

import argparse
import json
import math
from collections import defaultdict
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import slippery_biped_env  # (registers the envs)
from slippery_biped_env.envs import DEFAULT_REFERENCE_RATE_HZ, LATEST_ENV_ID
from slippery_biped_env.gait import load_gait
from slippery_biped_env.metrics import walks

#: The friction grid: today's, with 0.04, 0.06 and 0.07 added below 0.1.
MU_GRID = (0.04, 0.05, 0.06, 0.07, 0.08, 0.1, 0.12, 0.15, 0.2, 0.3, 0.5, 1.0)
CONTROLLERS = ("pd", "io")
#: The walk rate from which a mu counts as walkable.
WALKABLE_RATE = 0.95


def episode(gait: str, controller: str, mu: float, seed: int, seconds: float) -> dict:
    """One zero-residual episode: survival, mean hip speed, MCOT+, how it ended."""
    env = gym.make(
        LATEST_ENV_ID,
        gait=gait,
        reference_controller=controller,
        friction=mu,
        max_episode_steps=round(seconds / 0.01),
        disable_env_checker=True,
    )
    _, info = env.reset(seed=seed)
    start_x, steps, terminated, truncated = info["x_position"], 0, False, False
    zero = np.zeros(env.action_space.shape)
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(zero)
        steps += 1
    duration = steps * env.unwrapped.control_period
    speed = (info["x_position"] - start_x) / duration if duration else math.nan
    nominal = load_gait(gait).speed_mps
    env.close()
    return {
        "gait": gait,
        "controller": controller,
        "mu": mu,
        "seed": seed,
        "survived": not terminated,
        "termination": info["termination_reason"],
        "speed_mps": speed,
        "nominal_speed_mps": nominal,
        "mcot_plus": info["mcot_plus"],
        "walks": walks(not terminated, speed, nominal),
    }


def report(rows: list[dict]) -> str:
    """The table of walk rates, lowest walkable mu, speeds and MCOT+."""
    cells: dict[tuple[str, str], dict[float, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for row in rows:
        cells[(row["gait"], row["controller"])][row["mu"]].append(row)
    header = " | ".join(f"{mu:g}" for mu in MU_GRID)
    lines = [f"| gait | ctrl | {header} | lowest walkable mu |"]
    lines.append("|---" * (len(MU_GRID) + 3) + "|")
    for (gait, controller), by_mu in sorted(cells.items()):
        rates, entries = {}, []
        for mu in MU_GRID:
            runs = by_mu.get(mu, [])
            if not runs:
                entries.append("")
                continue
            walking = [r for r in runs if r["walks"]]
            rates[mu] = len(walking) / len(runs)
            speed = np.mean([r["speed_mps"] for r in walking]) if walking else math.nan
            entries.append(f"{rates[mu]:.0%} {speed:.2f}")
        lowest = None
        for mu in sorted(rates, reverse=True):  # walkable from here up to the top of the grid
            if rates[mu] < WALKABLE_RATE:
                break
            lowest = mu
        name = Path(gait).name.removesuffix(".json")  # (a shipped name has a dot in it)
        lines.append(f"| {name} | {controller} | " + " | ".join(entries) + f" | {lowest} |")
    return "\n".join(lines)


def index(rows: list[dict]) -> dict:
    """The library index of these episodes (see the module docstring)."""
    cells: dict[str, dict[str, dict[str, list[dict]]]] = defaultdict(
        lambda: defaultdict(lambda: defaultdict(list))
    )
    for row in rows:
        name = Path(row["gait"]).name.removesuffix(".json")
        cells[name][row["controller"]][f"{row['mu']:g}"].append(row)

    def figures(runs: list[dict]) -> dict:
        walking = [r for r in runs if r["walks"]]

        def median(key: str) -> float | None:  # (None: no walking run with a finite value)
            values = [r[key] for r in walking if r[key] is not None and math.isfinite(r[key])]
            return float(np.median(values)) if values else None

        return {
            "episodes": len(runs),
            "walk_rate": len(walking) / len(runs),
            "speed_mps": median("speed_mps"),
            "mcot_plus": median("mcot_plus"),
        }

    return {
        "version": slippery_biped_env.__version__,
        "env_id": LATEST_ENV_ID,
        "reference_rate_hz": DEFAULT_REFERENCE_RATE_HZ,
        "gaits": {
            gait: {
                controller: {mu: figures(runs) for mu, runs in sorted(by_mu.items())}
                for controller, by_mu in sorted(by_controller.items())
            }
            for gait, by_controller in sorted(cells.items())
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gaits", nargs="*", help="gait files or shipped names")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--mus", default=",".join(map(str, MU_GRID)), help="comma-separated")
    parser.add_argument("--controllers", default=",".join(CONTROLLERS))
    parser.add_argument("--output", type=Path, default=Path("gait_library.jsonl"))
    parser.add_argument("--report", action="store_true", help="print the table from --output")
    parser.add_argument("--index", type=Path, help="also write the library index (JSON) here")
    args = parser.parse_args()
    done = []
    if args.output.exists():
        done = [json.loads(line) for line in args.output.read_text().splitlines() if line]
    if not args.report:
        seen = {(r["gait"], r["controller"], r["mu"], r["seed"]) for r in done}
        todo = [
            (gait, controller, float(mu), 7000 + seed)
            for gait in args.gaits
            for controller in args.controllers.split(",")
            for mu in args.mus.split(",")
            for seed in range(args.seeds)
        ]
        todo = [key for key in todo if key not in seen]
        with args.output.open("a") as output:
            for key in tqdm(todo, desc="episodes"):
                row = episode(*key, seconds=args.seconds)
                output.write(json.dumps(row) + "\n")
                output.flush()
                done.append(row)
    print(report(done))
    if args.index is not None:
        args.index.write_text(json.dumps(index(done), indent=1) + "\n")


if __name__ == "__main__":
    main()
