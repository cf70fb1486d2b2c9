"""The friction estimate: Coulomb's law read off contact forces inferred from the model.

The simulator's exact state, accelerations and torques stand in for the robot's measurements, so
the inferred contact force must be the simulator's own (the equation of motion is the same), a
slide must give mu exactly, and a stick a lower bound.
"""

from __future__ import annotations

import numpy as np
import pytest

from slippery_biped_env.control.friction_estimate import FrictionEstimator
from slippery_biped_env.gait import load_gait
from slippery_biped_env.hybrid import HybridSimulator
from slippery_biped_env.hybrid.sampling import SampleClock

MU = 0.1


@pytest.fixture(scope="module")
def phases(amber):
    """A sliding and a sticking instant of the slippery gait at its design mu: for each, the
    measurements (q, qd, qdd, torque per motor, grounded feet) and the simulator's own force."""
    gait = load_gait("slippery-0.30")
    sim = HybridSimulator(
        amber,
        gait.reference_controller("io"),
        friction=MU,
        sample_clock=SampleClock.from_rate(1000),
    )
    sim.reset_at_touchdown(*gait.pre_impact, gait.stance_leg)
    found = {}
    for _ in range(150):
        sim.advance(0.005)
        kind = sim.domain.kind
        if kind in ("slip", "stick") and kind not in found:
            observation = sim.observe()
            torque = amber.labellings[sim.stance_leg].torques_to_mujoco(observation.torque)
            grounded = {leg: leg == sim.stance_leg for leg in amber.leg_names}
            measured = (sim.q, sim.qd, observation.qdd, torque, grounded)
            found[kind] = (measured, sim.stance_leg, observation.contact_forces[0])
        if len(found) == 2:
            return found
    raise AssertionError(f"the gait did not both slide and stick: {sorted(found)}")


def test_the_inferred_contact_force_is_the_simulator_s(amber, phases):
    estimator = FrictionEstimator(amber)
    for measured, stance_leg, force in phases.values():
        inferred = estimator.contact_forces(*measured)
        assert set(inferred) == {stance_leg}
        assert np.abs(inferred[stance_leg] - force).max() <= 1e-8 * np.abs(force).max()


def test_a_slide_measures_mu_exactly(amber, phases):
    estimator = FrictionEstimator(amber, prior=1.0)
    assert estimator.update(*phases["slip"][0]) == pytest.approx(MU, rel=1e-9)
    assert estimator.last_measurement == pytest.approx(MU, rel=1e-9)


def test_a_stick_gives_a_lower_bound_and_only_raises_the_estimate(amber, phases):
    measured, _, force = phases["stick"]
    ratio = abs(force[0]) / force[1]
    assert ratio < MU  # (inside the cone: a bound, not the value)
    low = FrictionEstimator(amber, prior=0.01)
    assert low.update(*measured) == pytest.approx(ratio, rel=1e-9)
    assert low.last_measurement is None
    high = FrictionEstimator(amber, prior=0.5)
    assert high.update(*measured) == 0.5


def test_a_slide_replaces_what_sticking_had_raised(amber, phases):
    """The forgetting rule: slide (mu), stick (bound below mu: unchanged), then an estimate
    raised too high is brought back by the next slide."""
    estimator = FrictionEstimator(amber, prior=0.01)
    estimator.update(*phases["slip"][0])
    assert estimator.update(*phases["stick"][0]) == pytest.approx(MU, rel=1e-9)
    high = FrictionEstimator(amber, prior=0.8)
    assert high.update(*phases["stick"][0]) == 0.8  # a bound below: still too high
    assert high.update(*phases["slip"][0]) == pytest.approx(MU, rel=1e-9)


def test_each_foot_keeps_its_own_ground_and_the_estimate_is_the_lowest(amber, phases):
    """On a patch boundary: a slide of one foot on low friction is not undone by the other
    foot's higher ratio (a trailing foot on dry ground)."""
    estimator = FrictionEstimator(amber, prior=1.0)
    (q, qd, qdd, torque, grounded), stance_leg, _ = phases["slip"]
    estimator.update(q, qd, qdd, torque, grounded)
    other = next(leg for leg in amber.leg_names if leg != stance_leg)
    estimator._by_leg[other] = 0.9  # what the other foot had said: dry ground
    assert estimator.estimate == pytest.approx(MU, rel=1e-9)
    assert set(estimator.by_leg) == {stance_leg, other}
    state = estimator.get_state()
    estimator.reset()
    assert estimator.estimate == 1.0 and estimator.last_measurement is None
    estimator.set_state(state)
    assert estimator.estimate == pytest.approx(MU, rel=1e-9)


def test_no_grounded_foot_leaves_the_estimate_and_bad_settings_are_named(amber, phases):
    q, qd, qdd, torque, _ = phases["slip"][0]
    estimator = FrictionEstimator(amber, prior=0.3)
    assert estimator.update(q, qd, qdd, torque, dict.fromkeys(amber.leg_names, False)) == 0.3
    with pytest.raises(ValueError, match="prior"):
        FrictionEstimator(amber, prior=0.0)
    with pytest.raises(ValueError, match="slip_speed_mps"):
        FrictionEstimator(amber, slip_speed_mps=-1.0)


@pytest.mark.parametrize(("mu", "slides"), [(MU, True), (1.0, False)])
def test_an_impact_is_read_from_its_velocity_jump(amber, mu, slides):
    """The slippery gait's touchdown: on its design mu a slipping impact, whose impulse ratio is
    mu exactly; on dry ground a sticking one, whose ratio only bounds mu from below."""
    gait = load_gait("slippery-0.30")
    sim = HybridSimulator(amber, gait.reference_controller("pd"), friction=mu)
    events = sim.reset_at_touchdown(*gait.pre_impact, gait.stance_leg)
    (impact,) = [event for event in events if event.is_impact]
    assert (impact.domain_after.kind == "slip") == slides
    grounded = {leg: leg == impact.stance_after for leg in amber.leg_names}
    estimator = FrictionEstimator(amber, prior=0.01)
    estimate = estimator.update_impact(impact.q_after, impact.qd_before, impact.qd_after, grounded)
    ratio = abs(impact.impulse[0]) / impact.impulse[1]
    assert estimate == pytest.approx(ratio, rel=1e-8)
    if slides:
        assert estimate == pytest.approx(MU, rel=1e-9)
        assert estimator.last_measurement == estimate
    else:
        assert estimate < mu and estimator.last_measurement is None


def test_an_impact_that_leaves_both_feet_down_is_not_read(amber):
    gait = load_gait("slippery-0.30")
    sim = HybridSimulator(amber, gait.reference_controller("pd"), friction=MU)
    (impact,) = [
        e for e in sim.reset_at_touchdown(*gait.pre_impact, gait.stance_leg) if e.is_impact
    ]
    estimator = FrictionEstimator(amber, prior=0.5)
    both = dict.fromkeys(amber.leg_names, True)
    assert estimator.update_impact(impact.q_after, impact.qd_before, impact.qd_after, both) == 0.5
    assert estimator.last_measurement is None
