"""What a walking step is, defined once for the simulator's users (env, Poincare map, reproduction).

A step is a touchdown that makes the other foot the stance foot (an impact with a stance swap),
taken at least :data:`MIN_STEP_DURATION_S` after the previous step (or the start). The minimum
duration keeps chattering out of the count: on ice a foot can touch down, leave and touch down
again within milliseconds (23 such "steps" were once counted in 40 ms while the hip moved 1 cm),
and a lift-off in double support can swap the stance label without any touchdown. The paper's
gaits take 0.4-0.6 s a step, so 0.1 s never cuts a real one.
"""

from __future__ import annotations

from collections.abc import Iterable

from slippery_biped_env.hybrid.events import Event

__all__ = ["MIN_STEP_DURATION_S", "StepCounter", "is_step"]

#: s: the shortest time between two steps.
MIN_STEP_DURATION_S = 0.1


def is_step(event: Event, last_step_time: float) -> bool:
    """Whether ``event`` is a step, the previous step (or the start) being at ``last_step_time``."""
    return (
        event.is_impact
        and event.stance_after != event.stance_before
        and event.time - last_step_time >= MIN_STEP_DURATION_S
    )


class StepCounter:
    """Counts steps in a stream of events from a start at ``start_time``."""

    def __init__(self, start_time: float = 0.0):
        self.reset(start_time)

    def reset(self, start_time: float = 0.0) -> None:
        self.last_step_time = float(start_time)
        self.count = 0

    def steps_in(self, events: Iterable[Event]) -> list[Event]:
        """The events that are steps, in order (the count and the last step time advance)."""
        steps = []
        for event in events:
            if is_step(event, self.last_step_time):
                steps.append(event)
                self.last_step_time = event.time
        self.count += len(steps)
        return steps
