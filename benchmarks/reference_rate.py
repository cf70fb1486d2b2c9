"""Which sample rate should the sampled reference controller run at? (the measurement behind v2)

For the sticky-0.30 and slippery-0.30 gaits under PD and IO, zero residual, this runs every
allowed rate (its period divides the 10 ms control period and is a whole number of MuJoCo's
0.5 ms steps: 100, 200, 400, 500, 1000, 2000 Hz; 4000 Hz on the hybrid physics only, as the
comparison for 1000 Hz) and the continuous controller, over a friction grid with 10 seeds per
mu, and measures what the evaluation harness measures
(:func:`slippery_biped_env.evaluation.runner.run_episode`):
walking, mean speed, MCOT+ and slip per step over the steady window.

A rate R qualifies when, against the next allowed rate at least 4x higher:

* walking speed, MCOT+ and slip per step change by less than 2 % (means over the seeds, at every
  operating mu: a grid mu of at least 0.15 where both rates walk in every seed);
* the lowest grid mu at which the reference walks in at least 95 % of the seeds is the same;

for both gaits under both controllers. The lowest qualifying rate is v2's default.

Every finished episode is appended to ``--output`` (JSON lines) at once: Ctrl-C loses nothing, and
a rerun with the same output runs only what is missing. ``--report`` prints the tables from an
output file without running anything. The whole grid at every rate costs hours on two cores (a
4 kHz episode runs at a few simulated seconds per second), so it is run in two stages into one
output: the metrics at the operating points for every rate with a few seeds, then the full grid
with 10 seeds for the candidate rate and its 4x comparison:

    python benchmarks/reference_rate.py --seeds 3 --mus 0.15,0.2,0.3,1.0
    python benchmarks/reference_rate.py --seeds 10 --rates 1000,4000

Run: ``python benchmarks/reference_rate.py [--seeds 10] [--seconds 20] [--workers 2]
[--output reference_rate.jsonl] [--rates 100,200,...] [--mus ...] [--report]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from slippery_biped_env.envs import LATEST_ENV_ID
from slippery_biped_env.evaluation.runner import run_chunk
from slippery_biped_env.evaluation.sweep import EpisodeSpec, frozen_kwargs
from slippery_biped_env.gait.library import load_gait

GAITS = ("sticky-0.30", "slippery-0.30")
CONTROLLERS = ("pd", "io")
#: Hz; None is the continuous controller. 4000 Hz is the 4x comparison of 1000 Hz.
RATES: tuple[float | None, ...] = (100.0, 200.0, 400.0, 500.0, 1000.0, 2000.0, 4000.0, None)
MU_GRID = (0.05, 0.06, 0.07, 0.08, 0.1, 0.12, 0.15, 0.2, 0.3, 1.0)
#: Operating points for the metric comparison start here (below, the gaits are at their edge).
OPERATING_MU = 0.15
METRICS = ("mean_speed_mps", "mcot_plus", "slip_per_step_m")
TOLERANCE = 0.02
WALK_SHARE = 0.95
TRANSIENT_S = 5.0


def specs(
    seeds: int, rates: tuple[float | None, ...], mus: tuple[float, ...] = MU_GRID
) -> list[EpisodeSpec]:
    out = []
    for rate in rates:
        for gait in GAITS:
            speed = load_gait(gait).speed_mps
            for controller in CONTROLLERS:
                kwargs = frozen_kwargs(
                    {"gait": gait, "reference_controller": controller, "reference_rate": rate}
                )
                for mu in mus:
                    for seed in range(seeds):
                        out.append(
                            EpisodeSpec(
                                agent=f"reference-{gait.split('-')[0]}",
                                controller=controller,
                                gait=gait,
                                mu=mu,
                                seed=seed,
                                speed_mps=speed,
                                env_kwargs=kwargs,
                                env_id=LATEST_ENV_ID,
                            )
                        )
    return out


def _rate_name(rate: float | None) -> str:
    return "continuous" if rate is None else f"{rate:g}Hz"


def _rate_of(spec: EpisodeSpec) -> float | None:
    return dict(spec.env_kwargs)["reference_rate"]


def _run(group: list[EpisodeSpec], seconds: float) -> list[dict[str, Any]]:
    rate = _rate_of(group[0])
    results = run_chunk(group, seconds, TRANSIENT_S)
    return [{**asdict(result), "reference_rate": rate} for result in results]


def _key(rate: float | None, controller: str, gait: str, mu: float, seed: int) -> tuple[Any, ...]:
    return (rate, controller, gait, float(mu), int(seed))


def _spec_key(spec: EpisodeSpec) -> tuple[Any, ...]:
    return _key(_rate_of(spec), spec.controller, spec.gait, spec.mu, spec.seed)


def run(args: argparse.Namespace) -> None:
    todo = specs(args.seeds, args.rates, args.mus)
    done = _load(args.output)
    remaining = [s for s in todo if _spec_key(s) not in done]
    # One chunk per (config, mu): the worker reuses its env across the seeds.
    chunks: dict[tuple[Any, ...], list[EpisodeSpec]] = defaultdict(list)
    for spec in remaining:
        chunks[spec.config].append(spec)
    # The costliest (highest-rate) work first, so the pool ends evenly.
    order = sorted(chunks.values(), key=lambda c: -(_rate_of(c[0]) or 0))
    with (
        ProcessPoolExecutor(args.workers) as pool,
        args.output.open("a") as out,
        tqdm(total=len(todo), initial=len(todo) - len(remaining), desc="episodes") as bar,
    ):
        futures = [pool.submit(_run, chunk, args.seconds) for chunk in order]
        for future in as_completed(futures):
            for row in future.result():
                out.write(json.dumps(row) + "\n")
                bar.update()
            out.flush()


def _load(path: Path) -> dict[tuple[Any, ...], dict[str, Any]]:
    rows: dict[tuple[Any, ...], dict[str, Any]] = {}
    if path.exists():
        for line in path.read_text().splitlines():
            if line.strip():
                row = json.loads(line)
                key = (
                    row["reference_rate"],
                    row["controller"],
                    row["gait"],
                    row["mu"],
                    row["seed"],
                )
                rows[_key(*key)] = row
    return rows


def report(path: Path, rates: tuple[float | None, ...]) -> str:
    rows = list(_load(path).values())
    by: dict[tuple[Any, ...], list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        by[(row["reference_rate"], row["gait"], row["controller"], row["mu"])].append(row)

    def cell(rate: float | None, gait: str, controller: str, mu: float) -> list[dict[str, Any]]:
        return by.get((rate, gait, controller, mu), [])

    def frontier(rate: float | None, gait: str, controller: str) -> float | None:
        for mu in MU_GRID:
            episodes = cell(rate, gait, controller, mu)
            if episodes and sum(e["walked"] for e in episodes) >= WALK_SHARE * len(episodes):
                return mu
        return None

    def mean(rate, gait, controller, mu, metric) -> float:
        values = [e[metric] for e in cell(rate, gait, controller, mu)]
        values = [v for v in values if v is not None and math.isfinite(v)]
        return float(np.mean(values)) if values else math.nan

    lines = [
        "## Per rate: lowest walkable grid mu, and speed / MCOT+ / slip per step at mu = 1 and 0.3",
        "",
    ]
    lines.append(
        "| gait | ref. | rate | lowest mu (>= 95 %) | v (m/s) mu=1 | MCOT+ mu=1 | v mu=0.3 "
        "| MCOT+ mu=0.3 | slip/step mu=0.3 (mm) | episodes |"
    )
    lines.append("|---|---|---|---|---|---|---|---|---|---|")
    for gait in GAITS:
        for controller in CONTROLLERS:
            for rate in rates:
                n = sum(len(cell(rate, gait, controller, mu)) for mu in MU_GRID)
                if not n:
                    continue
                low = frontier(rate, gait, controller)
                lines.append(
                    f"| {gait} | {controller} | {_rate_name(rate)} | {low if low else '-'} | "
                    f"{mean(rate, gait, controller, 1.0, 'mean_speed_mps'):.4f} | "
                    f"{mean(rate, gait, controller, 1.0, 'mcot_plus'):.4f} | "
                    f"{mean(rate, gait, controller, 0.3, 'mean_speed_mps'):.4f} | "
                    f"{mean(rate, gait, controller, 0.3, 'mcot_plus'):.4f} | "
                    f"{1000 * mean(rate, gait, controller, 0.3, 'slip_per_step_m'):.2f} | {n} |"
                )
    lines += ["", "## R against the next allowed rate at least 4x higher", ""]
    lines.append(
        "| R | vs | gait | ref. | largest change (metric at mu) | same lowest mu | qualifies |"
    )
    lines.append("|---|---|---|---|---|---|---|")
    sampled = sorted(r for r in rates if r is not None)
    verdicts: dict[float, bool] = {}
    for rate in sampled:
        higher = [r for r in sampled if r >= 4 * rate - 1e-9]
        if not higher:
            continue
        other = higher[0]
        ok_all = True
        for gait in GAITS:
            for controller in CONTROLLERS:
                worst, where = 0.0, "-"
                for mu in MU_GRID:
                    if mu < OPERATING_MU:
                        continue
                    a, b = cell(rate, gait, controller, mu), cell(other, gait, controller, mu)
                    if not a or not b or not all(e["walked"] for e in a + b):
                        continue
                    for metric in METRICS:
                        x = mean(rate, gait, controller, mu, metric)
                        y = mean(other, gait, controller, mu, metric)
                        if math.isfinite(x) and math.isfinite(y) and y != 0:
                            change = abs(x - y) / abs(y)
                            if change > worst:
                                worst, where = change, f"{metric} at {mu}"
                same = frontier(rate, gait, controller) == frontier(other, gait, controller)
                ok = worst < TOLERANCE and same
                ok_all &= ok
                lines.append(
                    f"| {rate:g} | {other:g} | {gait} | {controller} | {100 * worst:.2f} % "
                    f"({where}) | {'yes' if same else 'no'} | {'yes' if ok else 'no'} |"
                )
        verdicts[rate] = ok_all
    chosen = next((rate for rate in sampled if verdicts.get(rate)), None)
    lines += ["", f"lowest qualifying rate: {chosen:g} Hz" if chosen else "no rate qualifies"]
    return "\n".join(lines)


def _rates(text: str) -> tuple[float | None, ...]:
    return tuple(None if part == "continuous" else float(part) for part in text.split(","))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument("--output", type=Path, default=Path("reference_rate.jsonl"))
    parser.add_argument(
        "--rates",
        type=_rates,
        default=RATES,
        help="comma-separated Hz, 'continuous' for the continuous controller",
    )
    parser.add_argument(
        "--mus",
        type=lambda text: tuple(float(part) for part in text.split(",")),
        default=MU_GRID,
        help="comma-separated friction coefficients (default: the grid; the metrics need "
        "mu >= 0.15, the lowest walkable mu the whole grid)",
    )
    parser.add_argument("--report", action="store_true", help="only print the tables")
    args = parser.parse_args(argv)
    if not args.report:
        try:
            run(args)
        except KeyboardInterrupt:
            print("interrupted: the finished episodes are kept", file=sys.stderr)
            return 130
    print(report(args.output, args.rates))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
