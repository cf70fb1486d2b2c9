"""Where each gait walks: zero-residual episodes of the reference over a friction grid, the
lowest walkable mu they give, and the library index built from them.

A run *walks* as :func:`slippery_biped_env.metrics.walks` defines it: it survives and keeps at
least half the gait's nominal speed. A gait's walkable mu under a controller is the lowest grid mu
from which every grid mu up to the top walks in at least :data:`WALKABLE_RATE` of its episodes;
:func:`record` writes it into the gait file (``analysis.walkable_mu``), where the adaptive
reference reads its bins. :func:`index` gives the library index: per gait, controller and mu, the
walk rate and the median speed and MCOT+ of the walking runs, and the first seed's episode as a
probe that a slow test re-runs to flag figures a changed simulator has made stale. Both record
the package version, env id and reference rate they were measured with.
``benchmarks/gait_library.py`` is the command line.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

import numpy as np

import slippery_biped_env
from slippery_biped_env.control import REFERENCE_CONTROLLERS
from slippery_biped_env.envs import DEFAULT_REFERENCE_RATE_HZ, LATEST_ENV_ID
from slippery_biped_env.evaluation.episode import play_episode
from slippery_biped_env.evaluation.runner import make_env
from slippery_biped_env.gait import gait_path, load_gait
from slippery_biped_env.metrics import WALKABLE_RATE, walks
from slippery_biped_env.policy import ReferencePolicy

__all__ = [
    "CONTROLLERS",
    "FIRST_SEED",
    "MU_GRID",
    "WALKABLE_RATE",
    "episode",
    "index",
    "lowest_walkable",
    "record",
    "report",
    "walk_rates",
]

#: The first seed of every cell (the index's probe).
FIRST_SEED = 7000

#: The friction grid: today's, with 0.04, 0.06 and 0.07 added below 0.1.
MU_GRID = (0.04, 0.05, 0.06, 0.07, 0.08, 0.1, 0.12, 0.15, 0.2, 0.3, 0.5, 1.0)
CONTROLLERS = REFERENCE_CONTROLLERS


def episode(gait: str, controller: str, mu: float, seed: int, seconds: float) -> dict:
    """One zero-residual episode: survival, mean hip speed, MCOT+, how it ended."""
    env = make_env({"gait": gait, "reference_controller": controller, "friction": mu}, seconds)
    played = play_episode(env, ReferencePolicy(), seed=seed, watchdog=False)
    env.close()
    nominal = load_gait(gait).speed_mps
    survived, info, speed = not played.terminated, played.info, played.mean_speed_mps
    return {
        "gait": gait,
        "controller": controller,
        "mu": mu,
        "seed": seed,
        "survived": survived,
        "termination": info["termination_reason"],
        "speed_mps": speed,
        "nominal_speed_mps": nominal,
        "mcot_plus": info["mcot_plus"],
        "walks": walks(survived, speed, nominal),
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
        lowest = lowest_walkable(rates)
        name = Path(gait).name.removesuffix(".json")  # (a shipped name has a dot in it)
        lines.append(f"| {name} | {controller} | " + " | ".join(entries) + f" | {lowest} |")
    return "\n".join(lines)


def lowest_walkable(rates: dict[float, float]) -> float | None:
    """The lowest mu from which every measured mu up to the top walks in at least
    :data:`WALKABLE_RATE` of its episodes; None if the top itself does not."""
    lowest = None
    for mu in sorted(rates, reverse=True):
        if rates[mu] < WALKABLE_RATE:
            break
        lowest = mu
    return lowest


def walk_rates(rows: list[dict]) -> dict[tuple[str, str], dict[float, float]]:
    """Per (gait, controller), the walk rate at each mu."""
    runs: dict[tuple[str, str], dict[float, list[bool]]] = defaultdict(lambda: defaultdict(list))
    for row in rows:
        runs[(row["gait"], row["controller"])][row["mu"]].append(row["walks"])
    return {
        cell: {mu: sum(walked) / len(walked) for mu, walked in by_mu.items()}
        for cell, by_mu in runs.items()
    }


def record(rows: list[dict], seeds: int, seconds: float) -> list[Path]:
    """Write each gait's walkable mu per controller into its file (``analysis.walkable_mu``),
    which the adaptive reference bins by (:mod:`slippery_biped_env.gait.adaptive`). The grid
    must be measured from its top down to the first mu that misses (lower ones cannot change
    the answer, and a gait that slides in place on ice for 30 s is the slowest episode)."""
    by_gait: dict[str, dict[str, float | None]] = defaultdict(dict)
    for (gait, controller), rates in walk_rates(rows).items():
        for mu in sorted(MU_GRID, reverse=True):  # measured from the top to the first miss
            if mu not in rates:
                raise ValueError(f"{gait} under {controller}: mu = {mu} is not measured")
            if rates[mu] < WALKABLE_RATE:
                break
        by_gait[gait][controller] = lowest_walkable(rates)
    written = []
    for gait, lowest in by_gait.items():
        loaded = load_gait(gait)
        loaded.analysis["walkable_mu"] = {
            **{controller: lowest.get(controller) for controller in CONTROLLERS},
            "walk_rate": WALKABLE_RATE,
            "grid": sorted({row["mu"] for row in rows if row["gait"] == gait}),
            "episodes_per_mu": seeds,
            "seconds": seconds,
            "env_id": LATEST_ENV_ID,
            "reference_rate_hz": DEFAULT_REFERENCE_RATE_HZ,
            "version": slippery_biped_env.__version__,
        }
        written.append(loaded.save(gait_path(gait)))
    return written


def index(rows: list[dict], seconds: float) -> dict:
    """The library index of these episodes of ``seconds`` each (see the module docstring)."""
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

        probe = next((r for r in runs if r["seed"] == FIRST_SEED), None)
        return {
            "episodes": len(runs),
            "walk_rate": len(walking) / len(runs),
            "speed_mps": median("speed_mps"),
            "mcot_plus": median("mcot_plus"),
            "probe": None
            if probe is None
            else {
                "seed": FIRST_SEED,
                "walks": probe["walks"],
                "termination": probe["termination"],
                "speed_mps": probe["speed_mps"],
            },
        }

    return {
        "version": slippery_biped_env.__version__,
        "seconds": seconds,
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
