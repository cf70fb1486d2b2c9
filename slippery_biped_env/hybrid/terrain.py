"""Ground friction: a Coulomb coefficient mu, constant or varying in patches along x.

Static and kinetic friction are the same coefficient, as in the paper. A friction field models a
partly lubricated treadmill: patches ``(x_start, x_end, mu)`` on top of a default coefficient. The
simulator asks for mu where the stance foot is, and for the next patch boundary ahead of a slipping
foot, so that crossing a boundary is an event located like any other.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

__all__ = ["FrictionField"]


@dataclass(frozen=True)
class FrictionField:
    """Friction coefficient along the ground: ``default_mu`` outside the patches."""

    default_mu: float
    patches: tuple[tuple[float, float, float], ...] = ()

    def __post_init__(self) -> None:
        _check_mu(self.default_mu, "default friction")
        ordered = sorted(tuple(float(v) for v in patch) for patch in self.patches)
        for x_start, x_end, mu in ordered:
            if not (math.isfinite(x_start) and math.isfinite(x_end) and x_start < x_end):
                raise ValueError(f"friction patch ({x_start}, {x_end}, {mu}) needs x_start < x_end")
            _check_mu(mu, f"friction of patch ({x_start}, {x_end})")
        for (_, end, _), (start, _, _) in itertools.pairwise(ordered):
            if start < end:
                raise ValueError(f"friction patches overlap near x = {start} m")
        object.__setattr__(self, "patches", tuple(ordered))

    @classmethod
    def of(
        cls, friction: float | FrictionField, patches: Iterable[Sequence[float]] = ()
    ) -> FrictionField:
        """A field from a coefficient (plus optional patches), or the field itself."""
        if isinstance(friction, FrictionField):
            return friction
        return cls(float(friction), tuple(tuple(p) for p in patches))  # type: ignore[misc]

    def mu_at(self, x: float) -> float:
        """Friction coefficient at horizontal position x (patches are half-open, [start, end))."""
        for x_start, x_end, mu in self.patches:
            if x_start <= x < x_end:
                return mu
        return self.default_mu

    @staticmethod
    def just_ahead(x: float, direction: int) -> float:
        """Where a foot at x sliding in ``direction`` counts as being (a nanometre on): a foot that
        has reached a boundary to round-off has crossed it, so it meets the friction beyond and
        the next boundary ahead, never the one it is on again."""
        if direction == 0:
            return x
        step = max(1e-9, 1e-12 * abs(x))
        return x + step if direction > 0 else x - step

    def mu_beyond(self, boundary: float, direction: int) -> float:
        """Friction just past ``boundary`` for a foot moving in ``direction``."""
        return self.mu_at(self.just_ahead(boundary, direction))

    def next_boundary(self, x: float, direction: int) -> float:
        """The nearest patch boundary strictly ahead of x in ``direction`` (+-inf if none)."""
        edges = [edge for patch in self.patches for edge in patch[:2]]
        if direction > 0:
            return min((e for e in edges if e > x), default=math.inf)
        return max((e for e in edges if e < x), default=-math.inf)


def _check_mu(mu: float, what: str) -> None:
    """mu = 0 is frictionless ground, a valid limit for the simulator."""
    if not (isinstance(mu, (int, float)) and math.isfinite(mu) and mu >= 0):
        raise ValueError(f"{what} must be a non-negative finite number, not {mu!r}")
