"""Results over training seeds: each seed's table, the median seed, and the IQM with intervals.

An agent that one lucky seed produces is not a result. Given one ``eval.py`` results file per
training seed (each with the reference measured on the same episodes), this writes:

- each seed's walk rate per grid mu, its lowest walkable mu and its dry-ground MCOT+ and speed;
- the seeds ranked by lowest walkable mu, then by dry-ground MCOT+ (lower first), and the median
  seed among them, the one to ship;
- the interquartile mean over the per-(seed, mu) walk rates and, separately, over the per-seed
  dry-ground MCOT+ (the median of its walking episodes), each with a 95 % stratified bootstrap
  interval (Agarwal et al. 2021; :mod:`slippery_biped_env.evaluation.stats`).

    python benchmarks/seed_statistics.py --run seed0=runs/eval-seed0/results.csv \\
        --run seed1=runs/eval-seed1/results.csv --run seed2=runs/eval-seed2/results.csv \\
        --out benchmarks/results/agents/residual-ppo_seeds.md

"Walkable" is the reference's criterion of the agents' protocol: at least 95 % of a grid mu's
episodes walk (`slippery_biped_env.metrics.walks`). The lowest walkable mu is the lowest such
grid mu; a seed with none ranks last.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from slippery_biped_env.evaluation.policies import SLIPPERY_REFERENCE as REFERENCE
from slippery_biped_env.evaluation.results import EpisodeResult, read_results
from slippery_biped_env.evaluation.seeds import SeedTable, median_seed, rank, seed_table
from slippery_biped_env.evaluation.stats import stratified_bootstrap_interval

#: The low-friction grid mu whose walk rates get an IQM of their own: pooled with the rest, the
#: trimmed mean would cut exactly the cells where the seeds differ.
EDGE_MU = 0.1


def _split(path: Path, agent: str | None) -> tuple[list[EpisodeResult], list[EpisodeResult]]:
    results = read_results(path)
    agents = sorted({r.agent for r in results} - {REFERENCE})
    if agent is None:
        if len(agents) != 1:
            raise SystemExit(f"{path} holds agents {agents}: name one as LABEL=CSV:AGENT")
        agent = agents[0]
    mine = [r for r in results if r.agent == agent]
    if not mine:
        raise SystemExit(f"{path} has no episode of agent {agent!r}")
    return mine, [r for r in results if r.agent == REFERENCE]


def report(tables: dict[str, SeedTable], reference: SeedTable | None) -> str:
    """The per-seed table, the median seed and the IQM table, as markdown."""
    grid = sorted({mu for table in tables.values() for mu in table.walk_rate})
    order = rank(tables)
    median = median_seed(tables)
    header = " | ".join(f"{mu:g}" for mu in grid)
    lines = [
        f"| run | {header} | lowest walkable mu | dry MCOT+ | dry speed m/s |",
        "|---|" + "---|" * (len(grid) + 3),
    ]
    rows = [(label, tables[label]) for label in order]
    if reference is not None:
        rows.append(("reference", reference))
    for label, table in rows:
        cells = " | ".join(
            f"{table.walk_rate[mu]:.2f}" if mu in table.walk_rate else "" for mu in grid
        )
        lowest = "none" if table.lowest_walkable_mu is None else f"{table.lowest_walkable_mu:g}"
        name = f"{label} (median)" if label == median else label
        dry = f"{table.dry_mcot_plus:.3f} | {table.dry_speed_mps:.3f}"
        lines.append(f"| {name} | {cells} | {lowest} | {dry} |")
    scores = np.array([[tables[label].walk_rate[mu] for mu in grid] for label in order])
    edge = [index for index, mu in enumerate(grid) if mu <= EDGE_MU]
    lines += [
        "",
        f"Ranked by lowest walkable mu, then dry-ground MCOT+; the median seed is **{median}**.",
        "",
        "| interquartile mean over the seeds | IQM | 95 % stratified bootstrap interval |",
        "|---|---|---|",
        _iqm_row("walk rate, per (seed, grid mu)", scores),
        _iqm_row(f"walk rate, per (seed, grid mu <= {EDGE_MU:g})", scores[:, edge]),
    ]
    costs = np.array([[tables[label].dry_mcot_plus] for label in order])
    finite = costs[np.isfinite(costs[:, 0])]
    if finite.size:
        label = f"dry-ground MCOT+, per seed ({finite.size} of {len(order)} walk there)"
        lines.append(_iqm_row(label, finite))
    else:
        lines.append(f"| dry-ground MCOT+ | none of the {len(order)} seeds walks there | |")
    if len(order) < 4:
        lines.append(f"\nThe IQM of {len(order)} per-seed scores trims none: it is their mean.")
    return "\n".join(lines) + "\n"


def _iqm_row(label: str, scores: np.ndarray) -> str:
    value, low, high = stratified_bootstrap_interval(scores)
    return f"| {label} | {value:.3f} | {low:.3f}-{high:.3f} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", action="append", required=True, help="LABEL=RESULTS.csv[:AGENT]")
    parser.add_argument("--out", type=Path, required=True, help="markdown file (JSON beside it)")
    args = parser.parse_args()
    tables: dict[str, SeedTable] = {}
    reference: list[EpisodeResult] = []
    for spec in args.run:
        label, _, rest = spec.partition("=")
        path, _, agent = rest.partition(":")
        if not (label and path):
            raise SystemExit(f"--run {spec!r}: write LABEL=RESULTS.csv[:AGENT]")
        mine, theirs = _split(Path(path), agent or None)
        tables[label] = seed_table(mine)
        reference = reference or theirs
    text = report(tables, seed_table(reference) if reference else None)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    plain = {label: _plain(asdict(table)) for label, table in tables.items()}
    summary = {"runs": plain, "ranked": rank(tables)}
    args.out.with_suffix(".json").write_text(json.dumps(summary, indent=2) + "\n")
    print(text)


def _plain(value: object) -> object:
    """JSON-friendly: float keys as grid-mu strings."""
    if isinstance(value, dict):
        return {f"{k:g}" if isinstance(k, float) else k: _plain(v) for k, v in value.items()}
    return value


if __name__ == "__main__":
    main()
