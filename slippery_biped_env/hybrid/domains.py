"""Contact domains of the stance foot and the edges of the paper's directed graph.

The paper's graph has two vertices, stick (``0``) and slip (``s``), and seven edges: the smooth
``0->s``, ``s->0`` and ``s->s`` (slip reversal), and the impacts ``I:0->0``, ``I:0->s``, ``I:s->0``,
``I:s->s`` (the domain of the old stance foot before the impact, then that of the new stance foot
after it). The simulator adds a flight vertex (``f``, both feet in the air) reached by lift-off, so
that a gait which hops is simulated rather than cut short; its edges are ``0->f``, ``s->f``,
``I:f->0`` and ``I:f->s``.

Double support (both feet on the ground, as on ice when the trailing foot cannot leave) is the
vertex ``d`` followed by the mode of the stance foot and of the other foot, for example ``d0s``
(stance foot sticking, the other slipping). Its edges name both ends: a two-contact impact
``I:s->d00``, a mode change of one foot ``d00->d0s``, a lift-off back to single support
``d0s->s`` (the foot left on the ground becomes the stance foot).

Two types keep the two ideas apart: a :class:`FootMode` is what one foot does (sticks, slips
forward or backward, is in the air); a :class:`Domain` is the vertex the whole robot is in, one
of the single-support domains (named after the stance foot's mode, :meth:`Domain.of_stance`) or
double support. A pair of modes (:data:`FootModes`, stance foot first) says what both feet do.
"""

from __future__ import annotations

from enum import Enum

__all__ = ["AIRBORNE", "PAPER_EDGES", "Domain", "FootMode", "FootModes", "edge_name", "vertex"]

#: The vertex label of each kind in the paper's graph (``f`` flight, ``d`` double support).
_VERTICES = {"stick": "0", "slip": "s", "flight": "f", "double": "d"}


class _ContactKind:
    """What a foot mode and a domain both say: their kind, slip direction and graph vertex
    (mixed into both enums; each member's value names it, e.g. ``"slip_forward"``)."""

    def __init__(self, value: str):
        # Fixed per member, read in the simulator's loop: computed once here.
        self._kind = value.split("_")[0]
        self._sigma = {"slip_forward": 1, "slip_backward": -1}.get(value, 0)

    #: Members are hashed by identity, as they compare: Enum's own hash is a Python method
    #: (of the member's name), and the event path looks members and pairs of them up in
    #: tables dozens of times per decision.
    __hash__ = object.__hash__

    @property
    def kind(self) -> str:
        """``"stick"``, ``"slip"``, ``"flight"`` (or, for a domain, ``"double"``): the name the
        env reports."""
        return self._kind

    @property
    def slip_direction(self) -> int:
        """sigma = sgn(slip velocity): +1 forward, -1 backward, 0 when not slipping."""
        return self._sigma

    @property
    def vertex(self) -> str:
        """The label in the paper's graph: ``0``, ``s``, ``f`` (flight; ``d`` for double
        support, which :func:`vertex` completes with the feet's modes)."""
        return _VERTICES[self._kind]


class FootMode(_ContactKind, Enum):
    """What one foot does: sticks, slips (forward or backward along x), or is in the air."""

    STICK = "stick"
    SLIP_FORWARD = "slip_forward"
    SLIP_BACKWARD = "slip_backward"
    FLIGHT = "flight"

    @classmethod
    def slip(cls, direction: int) -> FootMode:
        """The slipping mode for slip direction sigma (+1 or -1)."""
        if direction not in (1, -1):
            raise ValueError(f"slip direction must be +1 or -1, not {direction!r}")
        return cls.SLIP_FORWARD if direction > 0 else cls.SLIP_BACKWARD


class Domain(_ContactKind, Enum):
    """The robot's contact domain: single support with the stance foot sticking, slipping
    (forward or backward along x) or in the air (flight: both feet up), or double support."""

    STICK = "stick"
    SLIP_FORWARD = "slip_forward"
    SLIP_BACKWARD = "slip_backward"
    FLIGHT = "flight"
    DOUBLE = "double"

    @property
    def stance_mode(self) -> FootMode:
        """The stance foot's mode in this single-support domain (not defined for DOUBLE)."""
        if self is Domain.DOUBLE:
            raise ValueError("double support has a mode per foot, not one stance mode")
        return _STANCE_MODES[self]

    @classmethod
    def of_stance(cls, mode: FootMode) -> Domain:
        """The single-support domain with the stance foot in ``mode``."""
        return _DOMAINS[mode]

    @classmethod
    def slip(cls, direction: int) -> Domain:
        """The slip domain for slip direction sigma (+1 or -1)."""
        return _DOMAINS[FootMode.slip(direction)]


#: The single-support domain of each stance-foot mode, and back.
_DOMAINS = {mode: Domain(mode.value) for mode in FootMode}
_STANCE_MODES = {domain: mode for mode, domain in _DOMAINS.items()}


#: The seven edges of the paper's hybrid graph.
PAPER_EDGES = ("0->s", "s->0", "s->s", "I:0->0", "I:0->s", "I:s->0", "I:s->s")


#: What both feet do: (stance foot, other foot).
FootModes = tuple[FootMode, FootMode]
#: Both feet in the air (flight).
AIRBORNE: FootModes = (FootMode.FLIGHT, FootMode.FLIGHT)


def vertex(domain: Domain, modes: FootModes | None = None) -> str:
    """The vertex label of ``domain``; in double support with both feet's modes (``d0s``)."""
    if domain is not Domain.DOUBLE:
        return domain.vertex
    if modes is None:
        raise ValueError("a double-support vertex needs both feet's modes")
    return "d" + "".join(mode.vertex for mode in modes)


def edge_name(
    before: Domain,
    after: Domain,
    *,
    impact: bool,
    modes_before: FootModes | None = None,
    modes_after: FootModes | None = None,
) -> str:
    """The graph edge taken from ``before`` to ``after`` (``I:`` marks an impact)."""
    return f"{'I:' if impact else ''}{vertex(before, modes_before)}->{vertex(after, modes_after)}"
