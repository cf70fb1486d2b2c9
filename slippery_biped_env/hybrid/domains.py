"""Contact domains of the stance foot and the edges of the paper's directed graph.

The paper's graph has two vertices, stick (``0``) and slip (``s``), and seven edges: the smooth
``0->s``, ``s->0`` and ``s->s`` (slip reversal), and the impacts ``I:0->0``, ``I:0->s``, ``I:s->0``,
``I:s->s`` (the domain of the old stance foot before the impact, then that of the new stance foot
after it). The simulator adds a flight vertex (``f``, both feet in the air) reached by lift-off, so
that a gait which hops is simulated rather than cut short; its edges are ``0->f``, ``s->f``,
``I:f->0`` and ``I:f->s``.
"""

from __future__ import annotations

from enum import Enum

__all__ = ["PAPER_EDGES", "Domain", "edge_name"]


class Domain(Enum):
    """What the stance foot does: sticks, slips (forward or backward along x), or is airborne."""

    STICK = "stick"
    SLIP_FORWARD = "slip_forward"
    SLIP_BACKWARD = "slip_backward"
    FLIGHT = "flight"

    def __init__(self, value: str):
        # Fixed per member, read in the simulator's loop: computed once here.
        self._kind = value.split("_")[0]
        self._sigma = {"slip_forward": 1, "slip_backward": -1}.get(value, 0)

    @property
    def kind(self) -> str:
        """``"stick"``, ``"slip"`` or ``"flight"``: the name the environment reports."""
        return self._kind

    @property
    def slip_direction(self) -> int:
        """sigma = sgn(slip velocity): +1 forward, -1 backward, 0 when not slipping."""
        return self._sigma

    @property
    def vertex(self) -> str:
        """The vertex label in the paper's graph: ``0``, ``s`` (or ``f`` for flight)."""
        return {"stick": "0", "slip": "s", "flight": "f"}[self._kind]

    @classmethod
    def slip(cls, direction: int) -> Domain:
        """The slip domain for slip direction sigma (+1 or -1)."""
        if direction not in (1, -1):
            raise ValueError(f"slip direction must be +1 or -1, not {direction!r}")
        return cls.SLIP_FORWARD if direction > 0 else cls.SLIP_BACKWARD


#: The seven edges of the paper's hybrid graph.
PAPER_EDGES = ("0->s", "s->0", "s->s", "I:0->0", "I:0->s", "I:s->0", "I:s->s")


def edge_name(before: Domain, after: Domain, *, impact: bool) -> str:
    """The graph edge taken from ``before`` to ``after`` (``I:`` marks an impact)."""
    return f"{'I:' if impact else ''}{before.vertex}->{after.vertex}"
