"""The README's headline results: written from ``eval.py``'s results files, never by hand.

Each row is one policy (a shipped agent, or a reference controller on a gait), read from a
``results.csv`` that ``eval.py`` wrote and that is kept under ``benchmarks/results/``: the lowest
grid mu at which it walks in at least 95 % of episodes (as the RL protocol defines it,
:mod:`slippery_biped_env.evaluation.seeds`), and its speed and MCOT+ on dry ground. The figures
beside the table are ``eval.py``'s own, copied from the run that measured the agents.

    python benchmarks/readme_results.py            # rewrite the README's table
    python benchmarks/readme_results.py --check    # exit 1 if the README's table is stale
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

from slippery_biped_env.evaluation.policies import SLIPPERY_REFERENCE
from slippery_biped_env.evaluation.results import read_results
from slippery_biped_env.evaluation.seeds import seed_table

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
BEGIN, END = "<!-- results: begin -->", "<!-- results: end -->"


@dataclass(frozen=True)
class Row:
    label: str
    results: str  # a results.csv, relative to the repository root
    agent: str
    controller: str | None = None  # a reference's controller (None: any)
    gait: str | None = None  # a reference's gait (None: any)


AGENTS_CSV = "benchmarks/results/agents/residual-ppo_and_reference_results.csv"
ROWS = (
    Row("PD reference, `slippery-0.20-mu0.05`", AGENTS_CSV, SLIPPERY_REFERENCE, "pd"),
    Row(
        "PD reference, `adaptive-0.20` (on its friction estimate)",
        "benchmarks/results/lowmu/adaptive-0.20_pd_margin_results.csv",
        "reference-adaptive",
        "pd",
    ),
    Row(
        "IO reference, `adaptive-0.30` (on its friction estimate)",
        "benchmarks/results/lowmu/adaptive-0.30_nearest_down_results.csv",
        "reference-adaptive",
        "io",
    ),
    Row("`residual-ppo` (over the PD reference, blind to mu)", AGENTS_CSV, "residual-ppo"),
    Row(
        "`residual-ppo-estimate` (the same, observing its friction estimate)",
        "benchmarks/results/agents/residual-ppo-estimate_results.csv",
        "residual-ppo-estimate",
    ),
    Row(
        "`residual-sac` (SAC over the PD reference, blind to mu)",
        "benchmarks/results/agents/residual-sac_results.csv",
        "residual-sac",
    ),
    Row(
        "`torque-ppo` (plain PPO on the motors)",
        "benchmarks/results/agents/torque-ppo_results.csv",
        "torque-ppo",
    ),
)


def table(rows: tuple[Row, ...] = ROWS) -> str:
    lines = [
        "| policy | lowest walkable mu | dry-ground speed (m/s) | dry-ground MCOT+ | source |",
        "|---|---|---|---|---|",
    ]
    for row in rows:
        results = [
            r
            for r in read_results(ROOT / row.results)
            if r.agent == row.agent
            and (row.controller is None or r.controller == row.controller)
            and (row.gait is None or r.gait == row.gait)
        ]
        if not results:
            raise SystemExit(f"{row.results} has no episode of {row.agent} ({row.controller})")
        summary = seed_table(results)
        lowest = "none" if summary.lowest_walkable_mu is None else f"{summary.lowest_walkable_mu:g}"
        episodes = max(summary.episodes.values())
        speed, cost = (_figure(v) for v in (summary.dry_speed_mps, summary.dry_mcot_plus))
        source = f"[{episodes} seeds per mu]({row.results})"
        lines.append(f"| {row.label} | {lowest} | {speed} | {cost} | {source} |")
    return "\n".join(lines)


def _figure(value: float) -> str:
    """Three decimals; a dash where no episode walked (no speed or cost of walking)."""
    return f"{value:.3f}" if math.isfinite(value) else "-"


def with_table(text: str, rows: tuple[Row, ...] = ROWS) -> str:
    """``text`` (the README) with the table between its markers replaced."""
    if BEGIN not in text or END not in text:
        raise SystemExit(f"the README needs the markers {BEGIN} and {END}")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{table(rows)}\n{END}{tail}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check; exit 1 if stale")
    args = parser.parse_args()
    text = README.read_text(encoding="utf-8")
    new = with_table(text)
    if args.check:
        if new != text:
            print("README.md's results table is stale: run benchmarks/readme_results.py")
            return 1
        return 0
    README.write_text(new, encoding="utf-8")
    print(table())
    return 0


if __name__ == "__main__":
    sys.exit(main())
