"""From episode rows to the numbers of the report: cells of policy x friction, and their verdicts.

A *policy* is an agent under one reference controller (``reference-slippery/pd``); the references
pool their four gaits (speeds) in the per-friction tables, and are split by gait where speed
matters (MCOT+ vs speed, lowest walkable friction per gait). Every cell counts how its episodes
ended: walked, survived but too slow (or backwards), fell (by reason), physics fault (by reason).
MCOT+ and slip per step are summarised over the episodes that walked: the energy of a gait that
falls or stands still is not a cost of transport.

The lowest walkable mu of a policy is the lowest friction of the grid from which it walks in at
least half of its episodes at that friction *and at every higher one* (one lucky friction below a
failing one does not count); the report gives the same for "every episode walks".
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from typing import Any

from slippery_biped_env.evaluation.results import EpisodeResult
from slippery_biped_env.evaluation.stats import Spread, median_iqr, wilson_interval

__all__ = ["ALL_GAITS", "Cell", "Walkable", "cells", "lowest_walkable", "policy_of"]

#: The ``gait`` of a cell that pools every gait of its policy.
ALL_GAITS = "all"


def policy_of(result: EpisodeResult) -> str:
    return f"{result.agent}/{result.controller}"


@dataclass(frozen=True)
class Cell:
    """The episodes of one policy (and gait, or all its gaits) at one friction."""

    policy: str
    gait: str
    speed_mps: float | None  # the gait's nominal speed; None when gaits are pooled
    mu: float
    episodes: int
    walked: int
    survived_too_slow: int
    falls: dict[str, int]  # by reason
    faults: dict[str, int]  # by reason
    mcot_plus: Spread  # of the walked episodes
    mean_speed_mps: Spread  # of the walked episodes
    slip_per_step_m: Spread  # of the walked episodes

    @property
    def walk_rate(self) -> float:
        return self.walked / self.episodes

    @property
    def walk_rate_ci95(self) -> tuple[float, float]:
        return wilson_interval(self.walked, self.episodes)

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["walk_rate"] = self.walk_rate
        data["walk_rate_ci95"] = list(self.walk_rate_ci95)
        return data


def _cell(policy: str, gait: str, speed: float | None, mu: float, rows: list[EpisodeResult]):
    walked = [r for r in rows if r.walked]
    return Cell(
        policy=policy,
        gait=gait,
        speed_mps=speed,
        mu=mu,
        episodes=len(rows),
        walked=len(walked),
        survived_too_slow=sum(r.survived and not r.walked for r in rows),
        falls=dict(sorted(Counter(r.termination_reason for r in rows if r.fell).items())),
        faults=dict(sorted(Counter(r.termination_reason for r in rows if r.faulted).items())),
        mcot_plus=median_iqr(r.mcot_plus for r in walked),
        mean_speed_mps=median_iqr(r.mean_speed_mps for r in walked),
        slip_per_step_m=median_iqr(r.slip_per_step_m for r in walked),
    )


def cells(results: Iterable[EpisodeResult], *, by_gait: bool = False) -> list[Cell]:
    """One cell per policy and friction (and gait when ``by_gait``), sorted."""
    groups: dict[tuple[str, str, float], list[EpisodeResult]] = defaultdict(list)
    speeds: dict[str, float] = {}
    for result in results:
        gait = result.gait if by_gait else ALL_GAITS
        speeds[result.gait] = result.speed_mps
        groups[(policy_of(result), gait, result.mu)].append(result)
    return [
        _cell(policy, gait, speeds.get(gait), mu, rows)
        for (policy, gait, mu), rows in sorted(groups.items())
    ]


@dataclass(frozen=True)
class Walkable:
    """The lowest friction from which a policy (on a gait, or all) walks (None: nowhere)."""

    policy: str
    gait: str
    half: float | None  # at least half of the episodes walk at it and above
    every: float | None  # every episode walks at it and above


def _lowest(rates: list[tuple[float, float]], threshold: float) -> float | None:
    lowest = None
    for mu, rate in sorted(rates, reverse=True):
        if rate < threshold:
            break
        lowest = mu
    return lowest


def lowest_walkable(table: list[Cell]) -> list[Walkable]:
    """Per (policy, gait) of the cells, see the module docstring."""
    rates: dict[tuple[str, str], list[tuple[float, float]]] = defaultdict(list)
    for cell in table:
        rates[(cell.policy, cell.gait)].append((cell.mu, cell.walk_rate))
    return [
        Walkable(policy, gait, _lowest(values, 0.5), _lowest(values, 1.0))
        for (policy, gait), values in sorted(rates.items())
    ]
