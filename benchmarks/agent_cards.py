"""Write the shipped agents' evaluation into their cards, from evaluation runs' results.csv.

The learning results of the agents' protocol: 30 s episodes, seeds not used in training
(training seeds count from 0; these from 1000), 20 seeds per grid mu, each agent's own PD
reference (its gait, a zero residual) measured the same way. Produce the results with

    python eval.py --agents reference-slippery,residual-ppo --controllers pd \
        --gaits slippery-0.20-mu0.05 --mu 0.04,0.05,...,1.0 --seeds 20 --first-seed 1000 \
        --out runs/eval-agents
    python eval.py --agents residual-ppo --physics mujoco --mu 0.06,0.07,0.1,0.3,1.0 \
        --seeds 20 --first-seed 1000 --out runs/eval-agents-mujoco

(further agents in runs of their own), then
``python benchmarks/agent_cards.py runs/eval-agents ... --mujoco runs/eval-agents-mujoco ...``,
with ``--command`` naming the commands and ``--section AGENT=FILE`` adding a markdown section
(the seeds' table) to one card. Each card gets a table per grid mu (walk rate with its 95 %
Wilson interval, MCOT+ median and interquartile range, mean speed) next to the reference's, the
MuJoCo transfer table, and ``evaluation.json`` beside it keeps the same numbers, with the two grid
mu the slow card test re-runs (tests/agents/test_shipped_cards.py). A hand-written "Known
weaknesses" section is kept.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from collections import defaultdict
from pathlib import Path

from slippery_biped_env.agents import shipped_agents
from slippery_biped_env.agents.cards import write_card
from slippery_biped_env.envs import EPISODE_SECONDS
from slippery_biped_env.evaluation.policies import SLIPPERY_REFERENCE as REFERENCE
from slippery_biped_env.evaluation.stats import median_iqr, wilson_interval
from slippery_biped_env.gait.library import load_gait
from slippery_biped_env.metrics import WALKABLE_RATE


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


def _by_agent(runs: list[Path]) -> dict[str, dict[tuple[str, float], list[dict[str, str]]]]:
    """The runs' results.csv rows by agent, then by (gait, mu)."""
    by_agent: dict[str, dict[tuple[str, float], list]] = defaultdict(lambda: defaultdict(list))
    for run in runs:
        with open(run / "results.csv", newline="") as handle:
            for row in csv.DictReader(handle):
                by_agent[row["agent"]][(row["gait"], float(row["mu"]))].append(row)
    return by_agent


def _transfer_table(hybrid: dict[float, dict], mujoco: dict[float, dict]) -> str:
    lines = [
        "| mu | walk rate, MuJoCo (95 % CI) | hybrid | MCOT+ median, MuJoCo | hybrid "
        "| speed m/s, MuJoCo | hybrid |",
        "|---|---|---|---|---|---|---|",
    ]
    for mu in sorted(mujoco):
        m, h = mujoco[mu], hybrid.get(mu)
        hybrid_cells = (
            f"{h['walk_rate']:.2f}", f"{h['mcot_plus_median']:.3f}", f"{h['speed_mps_mean']:.3f}"
        ) if h else ("", "", "")  # fmt: skip
        lines.append(
            f"| {mu:g} | {m['walk_rate']:.2f} ({m['walk_rate_low']:.2f}-{m['walk_rate_high']:.2f})"
            f" | {hybrid_cells[0]} | {m['mcot_plus_median']:.3f} | {hybrid_cells[1]}"
            f" | {m['speed_mps_mean']:.3f} | {hybrid_cells[2]} |"
        )
    return "\n".join(lines)


def _commands(commands: list[str]) -> str:
    return " and ".join(f"`{command}`" for command in commands) or "eval.py"


def check_frictions(stats: dict[float, dict]) -> list[str]:
    """The two grid mu the slow card test re-runs: the lowest at which the agent walks in at
    least 95 % of episodes (its edge; the lowest grid mu if it walks nowhere), and dry ground."""
    walks = [mu for mu, s in sorted(stats.items()) if s["walk_rate"] >= WALKABLE_RATE]
    edge = walks[0] if walks else min(stats)
    return [f"{edge:g}", f"{max(stats):g}"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "runs", type=Path, nargs="+", help="evaluation run folders (results.csv), merged"
    )
    parser.add_argument(
        "--command", action="append", default=[], help="an eval.py command that made the runs"
    )
    parser.add_argument(
        "--mujoco",
        type=Path,
        nargs="*",
        default=[],
        help="the same agents' runs with --physics mujoco (transfer)",
    )
    parser.add_argument(
        "--mujoco-command", action="append", default=[], help="an eval.py command of --mujoco"
    )
    parser.add_argument(
        "--section",
        action="append",
        default=[],
        help="AGENT=FILE: a markdown file added to that agent's evaluation (e.g. its seeds)",
    )
    args = parser.parse_args()
    by_agent = _by_agent(args.runs)
    transfer = _by_agent(args.mujoco)
    sections: dict[str, list[str]] = defaultdict(list)
    for spec in args.section:
        name, _, file = spec.partition("=")
        sections[name].append(Path(file).read_text().strip())
    for agent in shipped_agents():
        if agent.name not in by_agent:
            continue
        gait = load_gait(agent.env_kwargs["gait"])
        reference_rows = by_agent[REFERENCE]
        stats = {mu: _stats(rows) for (_, mu), rows in by_agent[agent.name].items()}
        reference = {
            mu: _stats(rows) for (name, mu), rows in reference_rows.items() if name == gait.name
        }
        if set(reference) != set(stats):
            raise SystemExit(f"the {gait.name} reference lacks some of {agent.name}'s mu")
        seeds = sorted({int(r["seed"]) for rows in by_agent[agent.name].values() for r in rows})
        evaluation = (
            f"Measured with {_commands(args.command)} (30 s episodes, seeds "
            f"{seeds[0]}-{seeds[-1]}, none used in training, {len(seeds)} per mu), next to the "
            f"{gait.name} PD reference (the "
            "agent's own, a zero residual) measured the same way. Walking: surviving 30 s at a "
            f"mean speed of at least half the nominal {gait.speed_mps:.2f} m/s. MCOT+ over the "
            "steady window (after the first 5 s), of the walking episodes (nan: none walked).\n\n"
            + _table(stats, reference)
        )
        if agent.name in transfer:
            mujoco = {mu: _stats(rows) for (_, mu), rows in transfer[agent.name].items()}
            evaluation += (
                "\n\n### Transfer to MuJoCo's soft contact\n\n"
                f'The same policy on `physics="mujoco"`, trained on the exact model only: '
                f"{_commands(args.mujoco_command)}.\n\n" + _transfer_table(stats, mujoco)
            )
        for text in sections.get(agent.name, []):
            evaluation += "\n\n" + text
        card = agent.path / "card.md"
        weaknesses = _weaknesses(card)
        write_card(agent.path, evaluation=evaluation, weaknesses=weaknesses)
        numbers = {
            "seeds": seeds,
            "episode_seconds": EPISODE_SECONDS,
            "reference_gait": gait.name,
            "check_mu": check_frictions(stats),
            "per_mu": {f"{mu:g}": s for mu, s in sorted(stats.items())},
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
