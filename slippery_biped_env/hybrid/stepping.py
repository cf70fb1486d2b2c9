"""Error-controlled stepping of one contact domain, and location of its first guard zero.

The simulator hands this module the compiled functions of the current domain and the state; it
gets back the state after one compiled call of ``substeps_per_call`` Dormand-Prince steps, or at
the first guard zero within it, located by Brent's method on the step length (so an event time is
as accurate as the integrator, not as coarse as its step). What happens at that zero is the
simulator's business; a stepping failure comes back as a named fault, not an exception.

The step length adapts between calls: a call whose error estimate exceeds the tolerance (before
its first event) is repeated with shorter steps; a comfortable one lets the next call take longer
ones, up to ``max_substep``. The stepper keeps what must persist between calls: that step length,
the guard values at the current state (a guard fires when it goes from positive to
non-positive), a foot known to rise from ground level although not yet seen above it, and the
count of events taken at one instant (a guard that keeps refiring there is a stall).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from slippery_biped_env.dynamics import CompiledFunction
from slippery_biped_env.hybrid.arithmetic import NUMERIC, Arithmetic
from slippery_biped_env.hybrid.events import Verdict
from slippery_biped_env.hybrid.guards import GuardSlot
from slippery_biped_env.hybrid.integrator import DomainFunctions

__all__ = [
    "MAX_STALLS",
    "SEPARATING_TOLERANCE_M",
    "EventStepper",
    "InputLoader",
    "StepOutcome",
    "grown_step_length",
    "reached",
    "takes_single_step",
]

#: Guards handled at the same instant without leaving it: more is a ``stalled`` fault.
MAX_STALLS = 20
#: m: how far below the ground a foot known to rise may be seen (round-off of its height) before
#: it counts as going down after all, and is decided as a touchdown.
SEPARATING_TOLERANCE_M = 1e-12
_NO_HITS = np.zeros(0, dtype=np.intp)

#: Fills a compiled function's inputs for the current domain: (function, state, step length h),
#: with h = 0 for a function that takes no step length or to leave it at zero.
InputLoader = Callable[[CompiledFunction, np.ndarray, float], None]


def reached(time: Any, end_time: Any, ops: Arithmetic = NUMERIC) -> Any:
    """Whether integration to ``end_time`` is done at ``time`` (up to round-off of step sums)."""
    return end_time - time <= 1e-13 * ops.maximum(1.0, end_time)


def grown_step_length(
    step_length: Any, h: Any, worst: Any, max_substep: Any, ops: Arithmetic = NUMERIC
) -> Any:
    """The step length after an accepted step of ``h`` s whose error norm was ``worst`` (<= 1).

    It grows by the usual fifth-root rule (at most fivefold). A step cut short by the end of the
    interval (``h`` below the step length) says nothing against the current length, which it
    never shortens.
    """
    # (Growth is capped at 5 for any error below (0.9 / 5)^5 = 1.9e-4, so flooring the error at
    # 1e-10 changes nothing but keeps 0 ** -0.2 out of the arithmetic.)
    growth = ops.minimum(5.0, 0.9 * ops.maximum(worst, 1e-10) ** (-0.2))
    limited_by_end = h < step_length  # a short remainder, not the error, set this step
    return ops.minimum(
        max_substep, ops.select(limited_by_end, ops.maximum(step_length, h * growth), h * growth)
    )


def takes_single_step(
    step_length: Any, max_substep: Any, remaining: Any, ops: Arithmetic = NUMERIC
) -> Any:
    """Whether a remainder of ``remaining`` s is taken in one step (``single_step_remainders``)."""
    return remaining <= ops.minimum(step_length, max_substep)


@dataclass(frozen=True)
class StepOutcome:
    """What one call of :meth:`EventStepper.advance` did.

    ``state`` and ``time`` are where the simulation now is. ``substeps`` are the accepted steps
    before it (each column a state after a step of ``step_length`` s from ``start_time``), for
    recording. ``guard`` is the guard that reached zero there (``None``: no event); ``located``
    tells a zero found inside the call from a foot that could not be seen above the ground at
    all (an immediate touchdown, the state unchanged). ``fault`` is the
    :class:`~.events.Verdict` of a step that cannot be taken.
    """

    state: np.ndarray
    time: float
    start_time: float
    step_length: float
    substeps: np.ndarray
    guard: GuardSlot | None = None
    located: bool = False
    fault: Verdict | None = None


class EventStepper:
    """Adaptive Dormand-Prince stepping with guard location (see the module docstring).

    Args:
        max_substep, min_substep: longest and shortest step, s; needing a shorter one than
            ``min_substep`` to meet the tolerance is a ``step_underflow`` fault.
        substeps_per_call: steps per compiled ``integrate`` call (its compile-time constant).
        single_step_remainders: an interval no longer than the current step length is taken in
            one step (the compiled ``step``) instead of ``substeps_per_call`` shorter ones. A
            sampled controller asks for many short intervals (one per sample), each of which
            one error-controlled step covers; continuous control keeps the equal substeps.
    """

    def __init__(
        self,
        *,
        max_substep: float,
        min_substep: float,
        substeps_per_call: int,
        single_step_remainders: bool = False,
    ):
        self.max_substep = float(max_substep)
        self.min_substep = float(min_substep)
        self.substeps_per_call = int(substeps_per_call)
        self.single_step_remainders = bool(single_step_remainders)
        #: s: the step length the next call starts from.
        self.step_length = self.max_substep
        #: The current domain's guard values at the current state.
        self.guards = np.ones(0)
        #: Indices of the touchdown guards whose feet are known to rise from ground level
        #: although not yet seen above it (round-off): each may stay non-positive until it turns
        #: positive. Both feet can (a lift-off at the instant of an impact leaves both there).
        self.separating: frozenset[int] = frozenset()
        #: Events located at one instant in a row, and that instant.
        self.stalls, self.last_event_time = 0, math.nan

    def restart(self) -> None:
        """Forget the last run (a run must not depend on the step length of the one before)."""
        self.step_length = self.max_substep
        self.separating = frozenset()
        self.stalls, self.last_event_time = 0, math.nan

    def advance(
        self,
        functions: DomainFunctions,
        load_inputs: InputLoader,
        state: np.ndarray,
        time: float,
        end_time: float,
    ) -> StepOutcome:
        """One compiled call towards ``end_time``, or up to the first guard zero in it."""
        while True:
            remaining = end_time - time
            if self.single_step_remainders and takes_single_step(
                self.step_length, self.max_substep, remaining
            ):
                n_sub, h = 1, remaining
                step = functions.step
                load_inputs(step, state, h)
                step.evaluate()
                res = step.res
                states, guards = res.x_next[:, None], res.guards[:, None]
                errors = res.error.reshape(1, 1)
            else:
                n_sub = self.substeps_per_call
                h = min(self.step_length, self.max_substep, remaining / n_sub)
                integrate = functions.integrate
                load_inputs(integrate, state, h)
                integrate.evaluate()
                res = integrate.res
                states, guards, errors = res.states, res.guards, res.errors
            crossed = guards <= 0
            if crossed.any():  # (the common case, every guard positive throughout, skips this)
                # After the first step every guard must be positive, except a touchdown guard that
                # entered at zero; later, a guard fires when it goes from positive to non-positive.
                crossed[:, 0] &= (self.guards > 0) | functions.entry_strict
                crossed[:, 1:] &= guards[:, :-1] > 0
                hits = np.flatnonzero(crossed.any(axis=0))
            else:
                hits = _NO_HITS
            checked = n_sub if hits.size == 0 else int(hits[0]) + 1
            lifting = functions.entry_strict | (self.guards > 0) | (guards[:, 0] > 0)
            for index in self.separating:  # a foot known to rise, below round-off so far
                if (guards[index] >= -SEPARATING_TOLERANCE_M).all():  # (lower: it went down)
                    lifting[index] = True
            # (A single step is all first step: a guard crossing in it may lie after the foot's
            # return, so the foot is looked at first, with shorter steps.)
            if not lifting.all() and (hits.size == 0 or hits[0] > 0 or n_sub == 1):
                # A foot that entered at ground level (just lifted off) is back at or below it
                # after one step: it returns within that step. Shorten the step until the foot
                # is seen above the ground, so that its next landing is located like any other.
                if h > self.min_substep:
                    self.step_length = max(self.min_substep, 0.2 * h)
                    continue
                # A foot that cannot be seen above the ground is on it: a grazing contact (or, if
                # it moves down, a landing), decided like any touchdown.
                guard = functions.guards[int(np.flatnonzero(~lifting)[0])]
                return self._stay(state, time, h, guard=guard)
            if hits.size and hits[0] == 0 and h > self.min_substep:
                entered_at_zero = crossed[:, 0] & functions.entry_strict & (self.guards <= 0)
                if entered_at_zero.any():
                    # A guard that entered at zero (a foot that has just started to slide, say)
                    # is back at or below zero after the first step. It may have risen and
                    # returned within that step (a slide of microseconds): shorten the step
                    # until it is seen positive, so that its return is located like any zero.
                    # Only if it is not positive even after the shortest step does it fire at
                    # the entry instant (the mode entered cannot last).
                    self.step_length = max(self.min_substep, 0.2 * h)
                    continue
            worst = float(errors[0, :checked].max())
            # The compiled error norm (an fmax) skips a NaN; a NaN state stays NaN once it appears.
            if not np.isfinite(states[:, checked - 1]).all():
                worst = math.nan
            if worst <= 1.0:  # NaN fails this test
                break
            if h <= self.min_substep:
                if not np.isfinite(worst):
                    fault = Verdict("non_finite", "the state or a guard became NaN or infinite")
                else:
                    fault = Verdict(
                        "step_underflow",
                        f"the error tolerance cannot be met with steps of {h:.1e} s",
                    )
                return self._stay(state, time, h, fault=fault)
            shrink = 0.2 if not np.isfinite(worst) else max(0.2, 0.9 * worst ** (-0.2))
            self.step_length = max(self.min_substep, h * shrink)
        self.step_length = grown_step_length(self.step_length, h, worst, self.max_substep)
        if self.separating:  # the rising feet seen above the ground are ordinary again
            self.separating = frozenset(i for i in self.separating if guards[i, checked - 1] <= 0)
        if hits.size == 0:
            self.guards = guards[:, -1].copy()
            return StepOutcome(states[:, -1].copy(), time + n_sub * h, time, h, states)
        k = int(hits[0])
        start = state if k == 0 else states[:, k - 1].copy()
        if k > 0:
            self.guards = guards[:, k - 1].copy()
        return self._locate(
            functions, load_inputs, start, time, time + k * h, h, states[:, :k], crossed[:, k]
        )

    def _locate(
        self,
        functions: DomainFunctions,
        load_inputs: InputLoader,
        start: np.ndarray,
        call_start_time: float,
        time: float,
        h: float,
        substeps: np.ndarray,
        candidates: np.ndarray,
    ) -> StepOutcome:
        """The earliest guard zero in (0, h] after ``start`` (at ``time``), stepped to."""
        step = functions.step
        load_inputs(step, start, 0.0)
        step_length = step.arg.h

        def guard_after(length: float, index: int) -> float:
            step_length[0] = length
            step.evaluate()
            return float(step.res.guards[index])

        roots = {}
        for index in (int(i) for i in np.flatnonzero(candidates)):
            # The compiled loop and the single step round differently, so a guard that is ~0 at
            # either end of the step may show no sign change here: the zero is at that end.
            if guard_after(0.0, index) <= 0:
                roots[index] = 0.0
            elif guard_after(h, index) > 0:
                roots[index] = h
            else:
                roots[index] = brentq(
                    guard_after, 0.0, h, args=(index,), xtol=1e-15, rtol=4 * np.finfo(float).eps
                )
        index = min(roots, key=lambda i: (roots[i], i))
        guard = functions.guards[index]
        if roots[index] == 0.0 and time == self.last_event_time:
            self.stalls += 1
            if self.stalls > MAX_STALLS:
                fault = Verdict(
                    "stalled",
                    f"the {guard.name!r} guard keeps firing at t = {time:.9f} s without a "
                    "transition that clears it",
                )
                return StepOutcome(start, time, call_start_time, h, substeps, fault=fault)
        else:
            self.stalls = 0
        self.last_event_time = time
        step_length[0] = roots[index]
        step.evaluate()
        self.guards = step.res.guards.copy()
        return StepOutcome(
            step.res.x_next.copy(),
            time + roots[index],
            call_start_time,
            h,
            substeps,
            guard=guard,
            located=True,
        )

    @staticmethod
    def _stay(
        state: np.ndarray,
        time: float,
        h: float,
        *,
        guard: GuardSlot | None = None,
        fault: Verdict | None = None,
    ) -> StepOutcome:
        """No step taken: an immediate touchdown, or a fault, at the current state."""
        return StepOutcome(
            state, time, time, h, np.zeros((state.size, 0)), guard=guard, fault=fault
        )
