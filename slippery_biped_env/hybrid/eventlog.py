"""The event log of a simulation: every event in order, the ones not yet reported, and the Zeno
window that tells real accumulation of events (chattering) from a busy but finite sequence."""

from __future__ import annotations

from collections import Counter, deque
from typing import Any

import numpy as np

from slippery_biped_env.hybrid.events import Event

__all__ = ["EventLog"]


class EventLog:
    """Events since the last reset; more than ``max_events`` within ``window`` seconds is Zeno.

    :meth:`append` returns the fault detail when the window overflows (naming the edge that
    accumulates), else None; the simulator decides what to do with it.
    """

    def __init__(self, window: float, max_events: int):
        self.window = float(window)
        self.max_events = int(max_events)
        self.events: list[Event] = []
        self._pending: list[Event] = []
        self._recent: deque[tuple[float, str]] = deque()

    def clear(self) -> None:
        self.events, self._pending = [], []
        self._recent.clear()

    def append(self, event: Event) -> tuple[str, dict[str, Any]] | None:
        """Log ``event``; if the Zeno window overflows, the fault's detail and its evidence
        (the accumulating edge and the times of its events in the window)."""
        self.events.append(event)
        self._pending.append(event)
        self._recent.append((event.time, event.edge))
        while self._recent and self._recent[0][0] < event.time - self.window:
            self._recent.popleft()
        if len(self._recent) <= self.max_events or event.edge.startswith("fault:"):
            return None
        edge, count = Counter(edge for _, edge in self._recent).most_common(1)[0]
        times = [time for time, name in self._recent if name == edge]
        gaps = np.diff(times) if len(times) > 1 else np.zeros(1)
        detail = (
            f"{len(self._recent)} events within {self.window} s, {count} of them {edge!r} "
            f"(the accumulating edge) at t = {times[0]:.9f} ... {times[-1]:.9f} s, "
            f"{gaps.min():.2e} to {gaps.max():.2e} s apart"
        )
        evidence = {
            "edge": edge,
            "times": times,
            "window_s": self.window,
            "events": len(self._recent),
        }
        return detail, evidence

    @property
    def recent(self) -> tuple[tuple[float, str], ...]:
        """(time, edge) of the events inside the Zeno window."""
        return tuple(self._recent)

    def restore(self, events: list[Event], recent: tuple[tuple[float, str], ...]) -> None:
        """Back to a saved log (nothing pending: those events were reported already)."""
        self.events, self._pending = list(events), []
        self._recent = deque(recent)

    def take_pending(self) -> list[Event]:
        """The events logged since the last call (reported by each advance)."""
        pending, self._pending = self._pending, []
        return pending
