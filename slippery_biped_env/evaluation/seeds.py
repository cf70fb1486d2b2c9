"""Results over training seeds: one table per seed, their ranking, and the seed to ship.

An agent that one lucky seed produces is not a result. The agents' protocol trains three seeds,
ranks them by their lowest walkable mu and then by dry-ground MCOT+, and ships the median one. Its
lowest walkable mu is the protocol's mu*: the lowest grid mu at which at least :data:`WALKABLE_RATE`
of the episodes walk (:func:`slippery_biped_env.metrics.walks`), as the protocol defines it for the
reference too. It does not ask, as the report's
:func:`slippery_biped_env.evaluation.summary.lowest_walkable` does, that every higher grid mu walks
as well: the protocol checks those separately, so a seed that faults on dry ground is not ranked as
if it walked nowhere. A seed that walks nowhere ranks last. The interquartile means over seeds are
:mod:`slippery_biped_env.evaluation.stats`'s.
"""

from __future__ import annotations

import math
import statistics
from collections import defaultdict
from dataclasses import dataclass

from slippery_biped_env.evaluation.results import EpisodeResult
from slippery_biped_env.metrics import WALKABLE_RATE

__all__ = ["DRY_MU", "SeedTable", "median_seed", "rank", "seed_table"]

#: Dry ground: where the MCOT+ that breaks ties is measured.
DRY_MU = 1.0


@dataclass(frozen=True)
class SeedTable:
    """What one run (one training seed, or the reference) did over the grid."""

    walk_rate: dict[float, float]  # per grid mu
    episodes: dict[float, int]
    lowest_walkable_mu: float | None
    dry_mcot_plus: float  # median of the walking episodes on dry ground; NaN if none walks
    dry_speed_mps: float

    @property
    def rank_key(self) -> tuple[float, float]:
        """Lowest walkable mu (none last), then lower dry-ground MCOT+ (none last)."""
        lowest = math.inf if self.lowest_walkable_mu is None else self.lowest_walkable_mu
        cost = self.dry_mcot_plus if math.isfinite(self.dry_mcot_plus) else math.inf
        return (lowest, cost)


def seed_table(results: list[EpisodeResult]) -> SeedTable:
    """Walk rate per grid mu, lowest walkable mu, and dry-ground MCOT+ and speed of one run."""
    by_mu: dict[float, list[EpisodeResult]] = defaultdict(list)
    for result in results:
        by_mu[result.mu].append(result)
    rates = {mu: sum(r.walked for r in rows) / len(rows) for mu, rows in sorted(by_mu.items())}
    walkable = [mu for mu, rate in rates.items() if rate >= WALKABLE_RATE]
    dry = [r for r in by_mu.get(DRY_MU, []) if r.walked and math.isfinite(r.mcot_plus)]
    return SeedTable(
        walk_rate=rates,
        episodes={mu: len(rows) for mu, rows in sorted(by_mu.items())},
        lowest_walkable_mu=min(walkable) if walkable else None,
        dry_mcot_plus=statistics.median(r.mcot_plus for r in dry) if dry else math.nan,
        dry_speed_mps=statistics.mean(r.mean_speed_mps for r in dry) if dry else math.nan,
    )


def rank(tables: dict[str, SeedTable]) -> list[str]:
    """The runs' labels, best first (:attr:`SeedTable.rank_key`)."""
    return sorted(tables, key=lambda label: tables[label].rank_key)


def median_seed(tables: dict[str, SeedTable]) -> str:
    """The middle of :func:`rank` (of an even number, the better of the middle two)."""
    order = rank(tables)
    return order[(len(order) - 1) // 2]
