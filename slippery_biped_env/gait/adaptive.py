"""A reference that adapts its gait to the ground: the library's gaits at one speed, chosen by
the friction from which each walks and the speed at which it settles there.

``adaptive-<speed>`` (for example ``adaptive-0.30``) names every shipped gait of that speed: the
sticky one and the slippery ones designed for lower and lower friction. A robot that knows (or
estimates) the friction under its stance foot picks, at each step, one of the gaits that walk at
that friction under its reference controller: of those whose closed loop settles about as near
the nominal speed there as the nearest one (within :data:`SPEED_TIE_FRACTION` of it), the one
that needs the least friction, which keeps the widest margin for ground it has not met yet.

Both figures are measured, not designed, and come from the library. Each gait file records the
lowest grid mu from which the gait walks under each reference controller
(``analysis["walkable_mu"]``, 20 seeds per grid mu), and the library index
(:data:`~slippery_biped_env.gait.library.INDEX_PATH`) the median speed it settles to at each grid
mu; both are written by ``benchmarks/gait_library.py --record``, and a slow test flags them when
the simulator has moved. The design mu would not do: a slippery gait walks somewhat below its
design mu under one controller and not at all under another, a sticky gait's orbit uses at most
0.14 of the cone (``sticky-0.30``) while its closed loop walks only from 0.3 (PD), and off their
design friction the gaits settle to other orbits, at up to 2.7 times their nominal speed (the
slippery 0.30 m/s gait under IO on dry ground). A gait without a record for a controller is not
part of that controller's adaptive reference.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

from slippery_biped_env.gait.gait import Gait
from slippery_biped_env.gait.library import INDEX_PATH, load_gait, shipped_gaits
from slippery_biped_env.metrics import WALKABLE_RATE

__all__ = [
    "ADAPTIVE_PREFIX",
    "BIN_TOLERANCE",
    "AdaptiveGaits",
    "adaptive_speed",
    "family_and_speed",
    "is_adaptive",
    "walkable_mu",
]

#: Relative: a friction this close below a bin reaches it. A slide measures mu to round-off, and
#: the bins are grid values, so ground of mu = 0.1 must select the gait that walks from 0.1.
BIN_TOLERANCE = 0.02

#: Settled speeds this close (a fraction of the nominal speed) to the nearest one's are equally
#: good: the choice among them goes to the gait with the widest margin, the one that needs the
#: least friction. A robot that meets an unannounced ice patch learns of it only from its first
#: slide there, and walks that step with the gait it has: on the 0.20 m/s library, the sticky gait
#: that settles 0.047 m/s from nominal at mu 0.3 (against the ice gait's 0.08) fell on every
#: 0.07 patch, while the ice gait alone walks through 19 of 20.
SPEED_TIE_FRACTION = 0.25

#: ``adaptive-<speed>``: the adaptive reference over the shipped gaits at that speed (m/s).
ADAPTIVE_PREFIX = "adaptive-"


def is_adaptive(name: object) -> bool:
    """Whether ``name`` names an adaptive reference (``adaptive-<speed>``) rather than a gait."""
    return isinstance(name, str) and name.startswith(ADAPTIVE_PREFIX)


def adaptive_speed(name: str) -> float:
    """The speed (m/s) in ``adaptive-<speed>``; a ValueError says what is wrong with the name."""
    if not is_adaptive(name):
        raise ValueError(f"{name!r} is not an adaptive reference: write 'adaptive-<speed>'")
    try:
        speed = float(name[len(ADAPTIVE_PREFIX) :])
    except ValueError:
        speed = math.nan
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"{name!r}: the speed after 'adaptive-' must be a positive number")
    return speed


def family_and_speed(name: str) -> tuple[str, float]:
    """The family (``sticky``, ``slippery``, or ``adaptive`` for ``adaptive-<speed>``) and the
    nominal speed (m/s) of what ``name`` names; a ValueError names an unknown gait."""
    if is_adaptive(name):
        return "adaptive", adaptive_speed(name)
    gait = load_gait(name)
    return gait.family, gait.speed_mps


def walkable_mu(gait: Gait, controller: str) -> float | None:
    """The lowest grid mu from which ``gait`` walks under ``controller`` ("pd" or "io"), as its
    file records it; None where it walks at no grid mu or nothing is recorded."""
    record = gait.analysis.get("walkable_mu") or {}
    value = record.get(controller)
    return None if value is None else float(value)


@dataclass(frozen=True)
class AdaptiveGaits:
    """The gaits of one speed under one reference controller, with where they walk and how fast.

    Attributes:
        name: ``adaptive-<speed>``.
        controller: the reference controller the figures were measured under.
        speed_mps: the nominal speed every gait walks at.
        gaits: the gaits, lowest walkable mu first.
        walkable_mu: the lowest mu each walks from.
        settled_speed_mps: per gait, grid mu -> the median speed it settles to there (the
            library index's walking cells).
    """

    name: str
    controller: str
    speed_mps: float
    gaits: tuple[Gait, ...]
    walkable_mu: tuple[float, ...]
    settled_speed_mps: tuple[dict[float, float], ...]

    @classmethod
    def named(cls, name: str, controller: str) -> AdaptiveGaits:
        """The shipped gaits at the speed in ``adaptive-<speed>`` that walk under
        ``controller``, with the library index's speeds; a ValueError names what is wrong (not
        that form, no speed, fewer than two such gaits, no index)."""
        speed = adaptive_speed(name)
        gaits = [load_gait(gait) for gait in shipped_gaits()]
        at_speed = [gait for gait in gaits if math.isclose(gait.speed_mps, speed, abs_tol=1e-9)]
        walking = [gait for gait in at_speed if walkable_mu(gait, controller) is not None]
        if len(walking) < 2:
            speeds = sorted({round(gait.speed_mps, 6) for gait in gaits})
            raise ValueError(
                f"{name!r}: an adaptive reference needs at least two shipped gaits at "
                f"{speed:g} m/s with a walkable mu range under {controller!r}; there are "
                f"{len(walking)} (of {len(at_speed)} at that speed; speeds with gaits: {speeds})"
            )
        try:
            index = json.loads(INDEX_PATH.read_text())
        except (OSError, ValueError) as error:
            raise ValueError(f"{name!r} needs the library index {INDEX_PATH}: {error}") from None
        speeds_by_gait = []
        for gait in walking:
            cells = index.get("gaits", {}).get(gait.name, {}).get(controller, {})
            speeds_by_gait.append(
                {
                    float(mu): float(cell["speed_mps"])
                    for mu, cell in cells.items()
                    if cell["walk_rate"] >= WALKABLE_RATE and cell["speed_mps"] is not None
                }
            )
        return cls.of(name, controller, walking, speeds_by_gait)

    @classmethod
    def of(
        cls,
        name: str,
        controller: str,
        gaits: list[Gait],
        settled_speed_mps: list[dict[float, float]],
    ) -> AdaptiveGaits:
        """Adaptive over ``gaits`` (one speed, robot and phase variable; each with a walkable
        mu under ``controller``) with their settled speeds by grid mu."""
        if len({gait.robot for gait in gaits}) != 1 or len({g.phase_variable for g in gaits}) != 1:
            raise ValueError(f"{name!r}: the gaits must share their robot and phase variable")
        if len({round(gait.speed_mps, 9) for gait in gaits}) != 1:
            raise ValueError(f"{name!r}: the gaits must share their speed")
        if len(settled_speed_mps) != len(gaits):
            raise ValueError(f"{name!r}: one table of settled speeds per gait")
        bins = []
        for gait in gaits:
            mu = walkable_mu(gait, controller)
            if mu is None:
                raise ValueError(f"{name!r}: {gait.name} has no walkable mu under {controller!r}")
            bins.append(mu)
        order = sorted(range(len(gaits)), key=lambda i: (bins[i], gaits[i].design_mu))
        return cls(
            name,
            controller,
            float(gaits[0].speed_mps),
            tuple(gaits[i] for i in order),
            tuple(bins[i] for i in order),
            tuple(dict(settled_speed_mps[i]) for i in order),
        )

    @property
    def levels(self) -> tuple[float, ...]:
        """The distinct walkable mus, lowest first: the rungs a cautious robot climbs."""
        return tuple(sorted(set(self.walkable_mu)))

    def select(self, mu: float) -> int:
        """The gait for friction ``mu``: of those that walk there (walkable mu reached within
        :data:`BIN_TOLERANCE`; the lowest gait if none does), the ones whose settled speed at
        the highest grid mu not above ``mu`` lies within :data:`SPEED_TIE_FRACTION` of the
        nominal speed of the nearest one; of those, the one that needs the least friction (then
        the nearer speed). Gaits with no figure there count as ties of each other."""
        reach = _reach(mu)
        walking = self.walking_at(mu)

        def miss(i: int) -> float:
            known = [grid for grid in self.settled_speed_mps[i] if grid <= reach]
            if not known:
                return math.inf
            return abs(self.settled_speed_mps[i][max(known)] - self.speed_mps)

        nearest = min(miss(i) for i in walking)
        near = [i for i in walking if miss(i) <= nearest + SPEED_TIE_FRACTION * self.speed_mps]
        return min(near, key=lambda i: (self.walkable_mu[i], miss(i), i))

    def select_from(self, current: int, mu: float) -> int:
        """The gait for friction ``mu`` when gait ``current`` runs now.

        A switch is the riskiest moment of the adaptive reference: blended over a step from a
        gait for more friction to one for less, IO fell in every episode at mu = 0.12 (from
        slippery-0.30 to the ice gait, while either gait alone walks there), and in most at
        0.07-0.08. So:

        * while ``current`` walks at ``mu``, :meth:`select`'s choice is taken only if it needs
          more friction (a cheaper gait on grippier ground); a switch down would only bring the
          settled speed nearer the nominal one;
        * when ``current`` no longer walks at ``mu``, the switch is forced, and goes to the
          nearest gait down: of those that walk there, the one that needs the most friction
          (ties: the nearest in the library's order), the smallest change of gait.
        """
        need = self.walkable_mu
        if current in self.walking_at(mu):
            best = self.select(mu)
            return best if need[best] > need[current] else current
        return max(self.walking_at(mu), key=lambda i: (need[i], -abs(i - current)))

    def walking_at(self, mu: float) -> list[int]:
        """The gaits that walk at friction ``mu`` (walkable mu reached within
        :data:`BIN_TOLERANCE`); the lowest gait if none does."""
        reach = _reach(mu)
        return [i for i, need in enumerate(self.walkable_mu) if need <= reach] or [0]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(gait.name for gait in self.gaits)


def _reach(mu: float) -> float:
    """The highest walkable mu, or grid mu, that counts as reached at friction ``mu``."""
    return mu * (1.0 + BIN_TOLERANCE)
