"""The shipped gaits: they load by name, walk, and their stored stability is true."""

from __future__ import annotations

import numpy as np
import pytest

from slippery_biped_env.control import InputOutputLinearizing, OutputPD
from slippery_biped_env.gait import (
    PAPER_SPEEDS_MPS,
    PoincareMap,
    available_gaits,
    load_gait,
    shipped_gaits,
)
from slippery_biped_env.hybrid import HybridSimulator, SampleClock

STICKY = [f"sticky-{speed:.2f}" for speed in PAPER_SPEEDS_MPS]


def test_the_four_sticky_gaits_ship():
    assert set(STICKY) <= set(available_gaits())


def _controllers(gait):
    alpha, p0, p1 = gait.controller_gait()
    gains = gait.analysis["stability"]["pd_gains"]
    return {
        "io": InputOutputLinearizing(alpha, p0, p1, epsilon=gait.epsilon),
        "pd": OutputPD(alpha, p0, p1, *gains),
    }


@pytest.fixture(scope="module")
def simulators(amber):
    """One compiled simulator per controller kind; gaits swap in as parameters."""
    gait = load_gait(STICKY[0])
    return {
        name: HybridSimulator(amber, controller, friction=1.0, tolerance=1e-11)
        for name, controller in _controllers(gait).items()
    }


@pytest.mark.parametrize("name", STICKY)
@pytest.mark.parametrize("kind", ["io", "pd"])
def test_walks_fifty_steps_on_dry_ground(amber, simulators, name, kind):
    gait = load_gait(name)
    sim = simulators[kind]
    sim.controller_parameters = _controllers(gait)[kind].default_parameters()
    sim.reset_at_touchdown(*gait.pre_impact, gait.stance_leg)
    steps = 0
    while steps < 50:
        result = sim.advance(0.01)
        assert result.fault is None, result.fault
        for event in result.events:
            assert event.edge == "I:0->0"
            centre_of_mass = amber.evaluate(event.q_before, event.qd_before).com
            assert centre_of_mass[1] > 0.7  # upright, not fallen
            steps += 1
    assert sim.time == pytest.approx(
        50 * gait.analysis["stability"][kind]["step_duration_s"], rel=0.05
    )


@pytest.mark.parametrize("name", STICKY)
def test_stored_multipliers_are_stable_and_recomputed(amber, simulators, name):
    gait = load_gait(name)
    stability = gait.analysis["stability"]
    assert stability["mu"] == 1.0
    for kind in ("io", "pd"):
        stored = stability[kind]
        assert stored["max_multiplier"] < 1.0
        sim = simulators[kind]
        sim.controller_parameters = _controllers(gait)[kind].default_parameters()
        result = PoincareMap(sim).analyse(*gait.pre_impact)
        assert result.max_multiplier == pytest.approx(stored["max_multiplier"], abs=1e-4)
        np.testing.assert_allclose(result.fixed_point, stored["fixed_point"], atol=1e-7)
    assert 0 < stability["orbit_peak_cone_usage"] < gait.design_mu


def _sampled():
    for name in shipped_gaits():
        if "sampled_stability" in load_gait(name).analysis:
            yield name


@pytest.mark.slow
@pytest.mark.parametrize("name", list(_sampled()))
def test_stored_sampled_multipliers_are_recomputed_and_stable_where_the_gait_walks(amber, name):
    """The low-friction gaits' stability under the sampled reference of SlipperyBiped-v2, at a
    friction where they walk: the stored fixed point and multipliers are what the map gives
    now, and the map is stable under every controller that walks there."""
    gait = load_gait(name)
    stored = gait.analysis["sampled_stability"]
    walkable = gait.analysis["walkable_mu"]
    clock = SampleClock.from_rate(stored["reference_rate_hz"])
    for kind in ("io", "pd"):
        if not stored[kind].get("converged", True):
            assert walkable[kind] is None or walkable[kind] > stored["mu"], (kind, stored[kind])
            continue
        controller = gait.reference_controller(kind, pd_gains=tuple(stored["pd_gains"]))
        sim = HybridSimulator(
            amber, controller, friction=stored["mu"], tolerance=1e-11, sample_clock=clock
        )
        result = PoincareMap(sim).analyse(*gait.pre_impact)
        assert result.max_multiplier == pytest.approx(stored[kind]["max_multiplier"], abs=1e-4)
        np.testing.assert_allclose(result.fixed_point, stored[kind]["fixed_point"], atol=1e-7)
        if walkable[kind] is not None and walkable[kind] <= stored["mu"]:
            assert result.max_multiplier < 1.0, (kind, result.max_multiplier)
