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
    assert outcome.fault is not None and outcome.fault[0] == "non_finite"
    assert outcome.time == 0.0 and outcome.substeps.shape[1] == 0
