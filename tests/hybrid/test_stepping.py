"""The stepper and the guard table on their own: event location against free fall, and the
compiled guard vectors against the table that names them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slippery_biped_env.hybrid import PassiveController
from slippery_biped_env.hybrid.guards import ENTRY_STRICT, GUARDS, Guard, GuardSlot, guard_index
from slippery_biped_env.hybrid.integrator import ACCOUNTS, build_domain_functions
from slippery_biped_env.hybrid.stepping import EventStepper
from tests.hybrid.scenarios import POSTURE, stance_state

SUBSTEPS = 10


@pytest.fixture(scope="module")
def functions(amber):
    return build_domain_functions(amber, PassiveController(), SUBSTEPS)


def _loader(function, state, h):
    """Inputs of a single-support or flight function: no held torque, mu 1, no patches."""
    arg = function.arg
    arg.x[:] = state
    arg.v[:] = 0.0
    arg.mu[:] = 1.0
    arg.sigma[:] = 0.0
    arg.x_b[:] = 1e12
    if hasattr(arg, "h"):
        arg.h[0] = h
        arg.tol[0] = 1e-9


def test_every_compiled_guard_vector_has_the_length_of_its_table(functions, amber):
    state = np.zeros(2 * amber.n + len(ACCOUNTS))
    for (_, kind), domain_functions in functions.items():
        guards = domain_functions.observe.res.guards
        assert guards.size == len(GUARDS[kind]) == len(domain_functions.guards), kind
        assert len(ENTRY_STRICT[kind]) == len(GUARDS[kind])
        if kind != "double":
            _loader(domain_functions.observe, state, 0.0)
            domain_functions.observe.evaluate()  # (double support needs its per-foot inputs)


def test_guard_slots_are_unique_and_named_by_guard_and_foot():
    for kind, slots in GUARDS.items():
        assert len(set(slots)) == len(slots), kind
        assert len({slot.name for slot in slots}) == len(slots), kind
    assert GUARDS["double"][guard_index("double", Guard.LIFTOFF, 1)].name == "liftoff_other"
    assert GuardSlot(Guard.STANCE_TOUCHDOWN).is_touchdown
    assert not GuardSlot(Guard.PATCH, 0).is_touchdown


def test_a_free_fall_touches_down_at_the_closed_form_time(functions, amber):
    """Motors off and at rest in the air, every point of the robot falls at g together (gravity
    is uniform, so no internal force acts): the lower foot lands at t = sqrt(2 h / g)."""
    q, qd = stance_state(amber, POSTURE)
    drop_m = 0.05
    q[1] += drop_m
    feet = amber.evaluate(q, qd).feet
    lowest_m = min(float(feet[leg].position[1]) for leg in amber.leg_names)
    assert lowest_m == pytest.approx(drop_m, abs=1e-12)
    g = -amber.tree.gravity[1]
    expected_s = math.sqrt(2 * lowest_m / g)

    flight = functions[("left", "flight")]
    stepper = EventStepper(max_substep=1e-3, min_substep=1e-9, substeps_per_call=SUBSTEPS)
    state = np.concatenate([q, qd, np.zeros(len(ACCOUNTS))])
    _loader(flight.observe, state, 0.0)
    flight.observe.evaluate()
    stepper.guards = flight.observe.res.guards.copy()
    time, recorded = 0.0, 0
    for _ in range(1000):
        outcome = stepper.advance(flight, _loader, state, time, end_time=1.0)
        assert outcome.fault is None
        recorded += outcome.substeps.shape[1]
        state, time = outcome.state, outcome.time
        if outcome.guard is not None:
            break
    assert outcome.located
    assert outcome.guard.is_touchdown
    assert time == pytest.approx(expected_s, abs=1e-9)
    assert recorded >= expected_s / 1e-3 - 1  # the accepted steps come back for recording
    assert stepper.guards.min() == pytest.approx(0.0, abs=1e-9)  # the landing foot's height


def test_a_step_that_cannot_meet_the_tolerance_is_a_named_fault(functions, amber):
    q, qd = stance_state(amber, POSTURE)
    q[1] += 0.05
    flight = functions[("left", "flight")]
    state = np.concatenate([q, qd, np.zeros(len(ACCOUNTS))])
    state[amber.n] = math.nan  # a NaN velocity: no step length can meet any tolerance
    stepper = EventStepper(max_substep=1e-3, min_substep=1e-6, substeps_per_call=SUBSTEPS)
    stepper.guards = np.ones(len(flight.guards))
    outcome = stepper.advance(flight, _loader, state, 0.0, end_time=1.0)
    assert outcome.fault is not None and outcome.fault.reason == "non_finite"
    assert outcome.time == 0.0 and outcome.substeps.shape[1] == 0


class _Arrays:
    """Named buffers, as a compiled function's ``arg`` and ``res`` are."""

    def __init__(self, **arrays):
        self.__dict__.update(arrays)


class _RiseAndReturn:
    """A one-guard domain in closed form: the state is time, the guard g(t) = a t - b t^2 / 2 is
    zero on entry, rises, and returns to zero at t* = 2 a / b (a slide that starts from rest
    with a tiny acceleration and stops again microseconds later)."""

    def __init__(self, a: float, b: float, substeps: int):
        self.a, self.b = a, b
        self.guards = (GuardSlot(Guard.STOP),)
        self.entry_strict = np.array([True])
        self.integrate = _Function(self, substeps)
        self.step = _Function(self, 1)

    def guard(self, t):
        return self.a * t - 0.5 * self.b * t**2


class _Function:
    def __init__(self, domain, substeps):
        self.domain, self.substeps = domain, substeps
        self.arg = _Arrays(x=np.zeros(1), h=np.zeros(1))
        self.res = _Arrays()

    def evaluate(self):
        """``integrate``: every substep's state, guard and error; ``step``: the last only."""
        t0, h = float(self.arg.x[0]), float(self.arg.h[0])
        times = t0 + h * np.arange(1, self.substeps + 1)
        guards = self.domain.guard(times)[None, :]
        if self.substeps == 1:
            self.res.x_next, self.res.guards = times, guards[:, -1]
        else:
            self.res.states, self.res.guards = times[None, :], guards
            self.res.errors = np.zeros((1, self.substeps))


def _time_loader(function, state, h):
    function.arg.x[:] = state
    function.arg.h[0] = h


def test_a_guard_that_enters_at_zero_and_returns_within_a_step_is_located_where_it_returns():
    """g rises from zero and returns at t* = 2 a / b = 20 us, inside the first 1 ms step: the
    stepper shortens the step until g is seen positive, then locates t*, rather than firing at
    the entry instant again and again (which the simulator would call a stall)."""
    domain = _RiseAndReturn(a=6.7e-4, b=67.0, substeps=SUBSTEPS)
    stepper = EventStepper(max_substep=1e-3, min_substep=1e-9, substeps_per_call=SUBSTEPS)
    stepper.guards = np.zeros(1)  # entered at zero
    state, time = np.zeros(1), 0.0
    for _ in range(100):
        outcome = stepper.advance(domain, _time_loader, state, time, end_time=1.0)
        state, time = outcome.state, outcome.time
        if outcome.guard is not None:
            break
    assert outcome.guard == GuardSlot(Guard.STOP) and outcome.located
    assert time == pytest.approx(2 * 6.7e-4 / 67.0, rel=1e-9)


def test_a_guard_that_cannot_rise_from_zero_fires_at_the_entry_instant():
    domain = _RiseAndReturn(a=-1.0, b=0.0, substeps=SUBSTEPS)  # g = -t: the entry cannot last
    stepper = EventStepper(max_substep=1e-3, min_substep=1e-9, substeps_per_call=SUBSTEPS)
    stepper.guards = np.zeros(1)
    outcome = stepper.advance(domain, _time_loader, np.zeros(1), 0.0, end_time=1.0)
    assert outcome.guard == GuardSlot(Guard.STOP) and outcome.time == 0.0
