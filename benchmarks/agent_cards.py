"""Write the shipped agents' evaluation into their cards, from an evaluation run's results.csv.

The learning results of the RL issue's protocol: 30 s episodes, seeds not used in training
(training seeds count from 0; these from 1000), at least 20 seeds per grid mu, the slippery-0.30
PD reference measured the same way. Produce the results with

    python eval.py --agents reference-slippery,residual-ppo,residual-sac,torque-ppo \\
        --controllers pd --gaits slippery-0.30 --seeds 20 --first-seed 1000 --out runs/eval-agents

then run ``python benchmarks/agent_cards.py runs/eval-agents``. Each card gets a table per grid mu
(walk rate with its 95 % Wilson interval, MCOT+ median and interquartile range, mean speed) next
to the reference's, and ``evaluation.json`` beside it keeps the same numbers for the test that
re-runs a few of those episodes (tests/agents/test_shipped_cards.py).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from collections import defaultdict
from pathlib import Path

from agents import shipped_agents
from agents.cards import write_card
from evaluation.stats import median_iqr, wilson_interval
from slippery_biped_env.envs import EPISODE_SECONDS

REFERENCE = "reference-slippery"


def _stats(rows: list[dict[str, str]]) -> dict[str, float]:
    walked = sum(row["walked"] == "true" for row in rows)
    low, high = wilson_interval(walked, len(rows))
    # MCOT+ of the walking episodes only: an episode that stands still has a tiny distance and
    # a meaningless cost of transport (NaN without progress, huge with a millimetre of it).
    mcots = [
        float(row["mcot_plus"])
        for row in rows
        if row["walked"] == "true" and math.isfinite(float(row["mcot_plus"]))
    ]
    spread = median_iqr(mcots) if mcots else None
    speeds = [float(row["mean_speed_mps"]) for row in rows]
    return {
        "episodes": len(rows),
        "walk_rate": walked / len(rows),
        "walk_rate_low": low,
        "walk_rate_high": high,
        "mcot_plus_median": spread.median if spread else math.nan,
        "mcot_plus_q25": spread.q1 if spread else math.nan,
        "mcot_plus_q75": spread.q3 if spread else math.nan,
        "mcot_plus_min": min(mcots) if mcots else math.nan,
        "mcot_plus_max": max(mcots) if mcots else math.nan,
        "speed_mps_mean": sum(speeds) / len(speeds),
        "speed_mps_min": min(speeds),
        "speed_mps_max": max(speeds),
    }


def _table(agent: dict[float, dict], reference: dict[float, dict]) -> str:
    lines = [
        "| mu | walk rate (95 % CI) | reference | MCOT+ median [IQR] | reference | speed m/s |",
        "|---|---|---|---|---|---|",
    ]
    for mu in sorted(agent):
        a, r = agent[mu], reference[mu]
        lines.append(
            f"| {mu:g} | {a['walk_rate']:.2f} ({a['walk_rate_low']:.2f}-{a['walk_rate_high']:.2f})"
            f" | {r['walk_rate']:.2f} | {a['mcot_plus_median']:.3f} [{a['mcot_plus_q25']:.3f}, "
            f"{a['mcot_plus_q75']:.3f}] | {r['mcot_plus_median']:.3f} | {a['speed_mps_mean']:.3f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="the evaluation run folder (results.csv)")
    parser.add_argument("--command", default="", help="the eval.py command that made the run")
    args = parser.parse_args()
    by_agent: dict[str, dict[float, list]] = defaultdict(lambda: defaultdict(list))
    with open(args.run / "results.csv", newline="") as handle:
        for row in csv.DictReader(handle):
            by_agent[row["agent"]][float(row["mu"])].append(row)
    stats = {
        name: {mu: _stats(rows) for mu, rows in grid.items()} for name, grid in by_agent.items()
    }
    reference = stats[REFERENCE]
    for agent in shipped_agents():
        if agent.name not in stats:
            continue
        seeds = sorted({int(r["seed"]) for rows in by_agent[agent.name].values() for r in rows})
        evaluation = (
            f"Measured with `{args.command}` (30 s episodes, seeds {seeds[0]}-{seeds[-1]}, none "
            f"used in training, {len(seeds)} per mu), next to the slippery-0.30 PD reference "
            "measured the same way. Walking: surviving 30 s at a mean speed of at least half the "
            "nominal 0.30 m/s. MCOT+ over the steady window (after the first 5 s), of the walking "
            "episodes (nan: none walked).\n\n" + _table(stats[agent.name], reference)
        )
        card = agent.path / "card.md"
        weaknesses = _weaknesses(card)
        write_card(agent.path, evaluation=evaluation, weaknesses=weaknesses)
        numbers = {
            "seeds": seeds,
            "episode_seconds": EPISODE_SECONDS,
            "per_mu": {f"{mu:g}": s for mu, s in stats[agent.name].items()},
        }
        (agent.path / "evaluation.json").write_text(json.dumps(numbers, indent=2) + "\n")
        print(f"{agent.name}: card and evaluation.json written")


def _weaknesses(card: Path) -> str | None:
    """Keep a hand-written weaknesses section, if the card has one."""
    text = card.read_text()
    marker = "## Known weaknesses"
    if marker not in text:
        return None
    section = text.split(marker, 1)[1].strip()
    return None if section.startswith("Not measured yet") else section


if __name__ == "__main__":
    main()
