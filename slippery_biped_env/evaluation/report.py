"""``report.md`` and ``summary.json``: the tables of a run, and the paper's claims beside ours.

The report's tables, in order: walk rate with its 95 % Wilson interval per policy and friction;
why the other episodes did not walk (too slow, fall, physics fault) per policy and friction;
falls and physics faults by reason; MCOT+ median and interquartile range per policy and friction
(walking episodes only); each policy's lowest walkable friction, pooled and per gait; the paper's
claims next to this sweep's numbers; and the reproduction table of
:func:`slippery_biped_env.gait.reproduction.reproduce`, which runs the paper's own experiments.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import asdict
from typing import Any

from slippery_biped_env.control import REFERENCE_CONTROLLERS
from slippery_biped_env.evaluation.results import EpisodeResult
from slippery_biped_env.evaluation.stats import median_iqr
from slippery_biped_env.evaluation.summary import ALL_GAITS, Cell, Walkable, policy_of
from slippery_biped_env.gait.reproduction import PAPER, Reproduction

__all__ = ["SUMMARY_KEYS", "SUMMARY_SCHEMA", "markdown_report", "summary_data"]

#: ``summary.json``'s ``schema`` value; its top-level keys are :data:`SUMMARY_KEYS`.
SUMMARY_SCHEMA = "slippery_biped_env.evaluation.summary/1"
SUMMARY_KEYS = (
    "schema",
    "sweep",
    "episodes",
    "cells",
    "cells_by_gait",
    "lowest_walkable_mu",
    "reproduction",
    "timing",
    "files",
)


def _percent(value: float) -> str:
    return "-" if math.isnan(value) else f"{100 * value:.0f}"


def _number(value: float, digits: int = 3) -> str:
    return "-" if value is None or math.isnan(value) else f"{value:.{digits}f}"


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _grid(table: list[Cell]) -> tuple[list[str], list[float]]:
    return sorted({c.policy for c in table}), sorted({c.mu for c in table})


def _by_policy_mu(table: list[Cell], render) -> str:
    policies, grid = _grid(table)
    lookup = {(c.policy, c.mu): c for c in table}
    rows = [
        [policy, *(render(lookup[(policy, mu)]) if (policy, mu) in lookup else "" for mu in grid)]
        for policy in policies
    ]
    return _table(["policy", *(f"mu {m:g}" for m in grid)], rows)


def _walk_cell(cell: Cell) -> str:
    low, high = cell.walk_rate_ci95
    return f"{_percent(cell.walk_rate)} [{_percent(low)}, {_percent(high)}]"


def _endings_cell(cell: Cell) -> str:
    parts = []
    if cell.survived_too_slow:
        parts.append(f"{cell.survived_too_slow} slow")
    if cell.falls:
        parts.append(f"{sum(cell.falls.values())} fall")
    if cell.faults:
        parts.append(f"{sum(cell.faults.values())} fault")
    return ", ".join(parts) or "all walked"


def _mcot_cell(cell: Cell) -> str:
    spread = cell.mcot_plus
    if not spread.count:
        return "-"
    return f"{spread.median:.3f} ({spread.q1:.3f}-{spread.q3:.3f})"


def _reasons(table: list[Cell]) -> str:
    falls: dict[str, Counter] = {}
    faults: dict[str, Counter] = {}
    for cell in table:
        falls.setdefault(cell.policy, Counter()).update(cell.falls)
        faults.setdefault(cell.policy, Counter()).update(cell.faults)
    fall_names = sorted({r for c in falls.values() for r in c})
    fault_names = sorted({r for c in faults.values() for r in c})
    header = ["policy", "episodes", *(f"fall: {r}" for r in fall_names)]
    header += [f"fault: {r}" for r in fault_names]
    rows = []
    for policy in sorted(falls):
        episodes = sum(c.episodes for c in table if c.policy == policy)
        rows.append(
            [policy, str(episodes), *(str(falls[policy][r]) for r in fall_names)]
            + [str(faults[policy][r]) for r in fault_names]
        )
    return _table(header, rows)


def _transitions(results: list[EpisodeResult]) -> str:
    """Per policy and patch mu: walk-through rate, falls, faults and MCOT+ (walked through)."""
    groups: dict[tuple[str, float], list[EpisodeResult]] = {}
    for result in results:
        if not math.isnan(result.patch_start_m):
            groups.setdefault((policy_of(result), result.mu), []).append(result)
    rows = []
    for (policy, mu), runs in sorted(groups.items()):
        through = [r for r in runs if r.walked_through]
        mcot = median_iqr(r.mcot_plus for r in through)
        rows.append(
            [
                policy,
                f"{mu:g}",
                f"{len(through)}/{len(runs)} ({_percent(len(through) / len(runs))} %)",
                str(sum(r.fell for r in runs)),
                str(sum(r.faulted for r in runs)),
                _number(mcot.median),
            ]
        )
    header = ["policy", "patch mu", "walked through", "falls", "faults", "MCOT+ (median)"]
    return _table(header, rows)


def _walkable(entries: list[Walkable]) -> str:
    rows = [
        [
            e.policy,
            "all gaits" if e.gait == ALL_GAITS else e.gait,
            "none" if e.half is None else f"{e.half:g}",
            "none" if e.every is None else f"{e.every:g}",
        ]
        for e in entries
    ]
    return _table(
        ["policy", "gait", "half or more walk from mu", "every episode walks from mu"], rows
    )


def _paper_vs_sweep(table: list[Cell], design_mu: float) -> str:
    """The paper's claims next to what this sweep measured (pooled over its gaits).

    "Walks" holds when at least half of the episodes walk, "falls" when fewer than half do; the
    slippery friction is the slippery gait's design mu when the grid has it (else its lowest).
    """
    lookup = {(c.policy, c.mu): c for c in table}
    grid = sorted({c.mu for c in table})
    dry = grid[-1]
    slippery_mu = design_mu if design_mu in grid else grid[0]
    rows = []

    def walking(claim: str, cell: Cell | None, walks: bool) -> None:
        if cell is not None:
            holds = (cell.walk_rate >= 0.5) == walks
            verdict = "yes" if holds else "NO"
            expected = "walks" if walks else "falls"
            rows.append([claim, expected, f"walk rate {_walk_cell(cell)} %", verdict])

    for controller in REFERENCE_CONTROLLERS:
        sticky = lookup.get((f"reference-sticky/{controller}", slippery_mu))
        slippery = lookup.get((f"reference-slippery/{controller}", slippery_mu))
        on_dry = lookup.get((f"reference-slippery/{controller}", dry))
        walking(f"sticky gait, slippery ground (mu = {slippery_mu:g}), {controller}", sticky, False)
        walking(
            f"slippery gait, slippery ground (mu = {slippery_mu:g}), {controller}", slippery, True
        )
        walking(f"slippery gait, sticky ground (mu = {dry:g}), {controller}", on_dry, True)
        if slippery and on_dry and slippery.mcot_plus.count and on_dry.mcot_plus.count:
            ratio = on_dry.mcot_plus.median / slippery.mcot_plus.median
            paper_ratio = (
                f"{PAPER['mcot_ratio']} ({PAPER['mcot_sticky_ground']} / {PAPER['mcot_slippery']})"
            )
            measured = (
                f"{ratio:.2f} ({on_dry.mcot_plus.median:.3f} / {slippery.mcot_plus.median:.3f})"
            )
            claim = f"MCOT+ sticky ground / slippery ground, slippery gait, {controller}"
            rows.append([claim, paper_ratio, measured, "yes" if ratio > 1 else "NO"])
        if slippery and slippery.slip_per_step_m.count:
            slip = slippery.slip_per_step_m.median
            rows.append(
                [
                    f"slip per step, slippery gait at mu = {slippery_mu:g}, {controller}",
                    f"{100 * PAPER['slip_per_step_m']:.0f} cm",
                    f"{100 * slip:.2f} cm (median)",
                    "n/a",
                ]
            )
    if not rows:
        return "The sweep holds no reference episodes to compare with the paper.\n"
    return _table(["claim", "paper", "this sweep", "holds"], rows)


def markdown_report(
    *,
    results: list[EpisodeResult],
    table: list[Cell],
    walkable: list[Walkable],
    settings: dict[str, Any],
    reproduction: Reproduction | None,
    design_mu: float,
    figures: dict[str, str],
    extras: list[str],
) -> str:
    """The whole report; ``figures`` maps a caption to a PNG path relative to the report."""
    episodes, walked = len(results), sum(r.walked for r in results)
    lines = [
        "# Evaluation: falls and MCOT+ across friction and speed",
        "",
        f"{episodes} episodes, {walked} walked. "
        + "; ".join(f"{k}: {v}" for k, v in settings.items()),
        "",
        "A *policy* is an agent under one reference controller. An episode **walks** when it "
        "survives its full length with a mean speed of at least half its gait's nominal speed. "
        "Falls (hip too low, torso pitched, knee or torso on the ground, joint limits) and physics "
        "faults of the rigid contact model (Painleve, Zeno, double support, ...) are counted "
        "apart. MCOT+ is taken over the steady window (after the transient) of the episodes that "
        "walked; it is NaN, never 0, without forward progress.",
        "",
        "## Walk rate, % [95 % Wilson interval]",
        "",
        _by_policy_mu(table, _walk_cell),
        "## Why the other episodes did not walk",
        "",
        "*slow*: survived below half the nominal speed (or backwards); *fall*; *fault*: physics "
        "fault of the model.",
        "",
        _by_policy_mu(table, _endings_cell),
        "## Falls and physics faults by reason (all frictions)",
        "",
        _reasons(table),
        "## MCOT+ of the walking episodes: median (interquartile range)",
        "",
        _by_policy_mu(table, _mcot_cell),
        "## Lowest walkable friction",
        "",
        "The lowest mu of the grid from which the policy walks at that mu and every higher one.",
        "",
        _walkable(walkable),
        "## The paper's claims next to this sweep",
        "",
        _paper_vs_sweep(table, design_mu),
    ]
    if any(not math.isnan(r.patch_start_m) for r in results):
        lines += [
            "## Friction transitions: an unannounced ice patch",
            "",
            "Dry ground (mu = 1.0), then a 2 m patch of the column's mu starting 1-3 m ahead "
            "(drawn per seed), then dry ground again. An episode *walks through* when it "
            "survives, crosses the patch's far end and keeps at least half its nominal speed "
            "over the patch. MCOT+ is over the steady window of the episodes that walked through.",
            "",
            _transitions(results),
        ]
    if reproduction is not None:
        body = reproduction.markdown().split("\n", 1)[1].lstrip("\n")
        lines += [
            "## Paper reproduction (the paper's own experiments in the hybrid simulator)",
            "",
            "From `python -m slippery_biped_env.gait reproduce` (the same code), also saved as "
            "`reproduction.md` and `reproduction.json`.",
            "",
            body,
        ]
    lines += ["## Figures", ""]
    for caption, path in figures.items():
        lines += [f"### {caption}", "", f"![{caption}]({path})", ""]
    if extras:
        lines += ["## Also in this folder", "", *(f"- {e}" for e in extras), ""]
    return "\n".join(lines).rstrip() + "\n"


def summary_data(
    *,
    sweep: dict[str, Any],
    results: list[EpisodeResult],
    table: list[Cell],
    table_by_gait: list[Cell],
    walkable: list[Walkable],
    reproduction: Reproduction | None,
    timing: dict[str, float],
    files: dict[str, str],
) -> dict[str, Any]:
    """The content of ``summary.json`` (keys :data:`SUMMARY_KEYS`; NaN is written as null)."""
    return {
        "schema": SUMMARY_SCHEMA,
        "sweep": sweep,
        "episodes": {
            "total": len(results),
            "walked": sum(r.walked for r in results),
            "fell": sum(r.fell for r in results),
            "faulted": sum(r.faulted for r in results),
        },
        "cells": [c.to_dict() for c in table],
        "cells_by_gait": [c.to_dict() for c in table_by_gait],
        "lowest_walkable_mu": [asdict(w) for w in walkable],
        "reproduction": None
        if reproduction is None
        else {
            "settings": reproduction.settings,
            "rows": reproduction.rows,
            "all_hold": reproduction.all_hold,
        },
        "timing": timing,
        "files": files,
    }
