"""Sampled-data reference control: torques computed at sample instants and held per motor."""

from __future__ import annotations

import itertools
import warnings

import gymnasium as gym
import numpy as np
import pytest

import slippery_biped_env  # noqa: F401  (registers the envs)
from slippery_biped_env.gait import load_gait
from slippery_biped_env.hybrid import HybridSimulator
from slippery_biped_env.hybrid.sampling import SampleClock


@pytest.fixture(scope="module")
def slippery():
    return load_gait("slippery-0.30")


def _walking(amber, gait, clock: SampleClock | None, mu: float, controller: str = "pd", **kw):
    sim = HybridSimulator(
        amber, gait.reference_controller(controller), friction=mu, sample_clock=clock, **kw
    )
    sim.reset_at_touchdown(*gait.pre_impact, gait.stance_leg)
    return sim


def test_a_held_input_is_held_per_motor_across_a_touchdown_inside_a_sample(amber, slippery):
    """A free-running 100 Hz clock puts touchdowns inside samples: each motor keeps its torque
    (to 1e-12) although the legs are relabelled, and the motor work of the sample is exactly that
    torque times each motor's joint travel (the integrator applied it, not another)."""
    clock = SampleClock(0.01, resample_at_impact=False)
    sim = _walking(amber, slippery, clock, mu=1.0, record=True)
    actuated = amber.mjmodel.actuator_trnid[:, 0]
    dofs = amber.mjmodel.jnt_dofadr[actuated]
    limits = amber.torque_limits
    relabelled_inside = 0
    for _ in range(110):  # 1.1 s: a touchdown at least
        start = len(sim.trajectory().time)
        q0, work0 = sim.q, sim.totals["motor_work"]
        result = sim.advance(0.01, np.array([1.0, -2.0, 3.0, -4.0]))
        assert result.fault is None
        rows = sim.trajectory()
        held = rows.held_input[start:]
        assert np.abs(held - held[0]).max() <= 1e-12
        legs = set(rows.stance_leg[start:])
        relabelled_inside += len(legs) > 1
        torque = np.clip(held[0], limits[:, 0], limits[:, 1])
        expected_work = float(torque @ (sim.q[dofs] - q0[dofs]))
        assert sim.totals["motor_work"] - work0 == pytest.approx(expected_work, abs=1e-7)
    assert relabelled_inside >= 1  # a touchdown did fall inside a sample


def test_an_impact_takes_a_sample_under_the_default_clock(amber, slippery):
    """Resampled at impacts: the held input changes at the touchdown instant, on the new
    stance leg, and stays constant from there to the next sample one period later (the clock
    runs across the control periods: their boundaries take no sample of their own)."""
    sim = _walking(amber, slippery, SampleClock(0.005), mu=1.0, record=True)
    for _ in range(110):
        sim.advance(0.01)
    rows = sim.trajectory()
    impacts = [e.time for e in sim.events if e.is_impact and e.time > 0]  # not the start's
    assert impacts
    t = impacts[0]
    before = rows.held_input[rows.time < t - 1e-12][-1]
    end = t + 0.005  # the sample lasts one period from the impact, across control periods
    after = rows.held_input[(rows.time > t + 1e-12) & (rows.time < end - 1e-9)]
    assert after.size and np.abs(after - after[0]).max() <= 1e-12
    assert np.abs(after[0] - before).max() > 1e-3  # a new sample, not the old one carried on


@pytest.mark.parametrize("controller", ["pd", "io"])
def test_the_sampled_controller_converges_to_the_continuous_one(amber, slippery, controller):
    """One step of the slippery gait at mu = 0.1 (its slipping impact, slip, stick) up to just
    before the next impact: the state there under 4 rates, against the continuous controller.
    The errors shrink with the period, about halving as the rate doubles (a zero-order hold is
    first order)."""
    duration = 0.8  # s, of a 0.86 s step
    reference = _walking(amber, slippery, None, mu=0.1, controller=controller)
    reference.advance(duration)
    errors = []
    for rate in (250.0, 500.0, 1000.0, 2000.0):
        sim = _walking(amber, slippery, SampleClock.from_rate(rate), mu=0.1, controller=controller)
        sim.advance(duration)
        assert sim.fault is None
        gap = np.concatenate([sim.q - reference.q, sim.qd - reference.qd])
        errors.append(float(np.abs(gap).max()))
    assert all(later < 0.7 * earlier for earlier, later in itertools.pairwise(errors))
    assert errors[-1] < 0.01


def test_a_contact_inconsistent_state_of_the_continuous_io_law_is_resolved(amber):
    """sticky-0.30 under continuous IO at mu = 0.1 stops at its second step with
    ``contact_inconsistent`` (the IO torque differs between the candidate modes). Started at
    that very state, the sampled controller decides the modes with its held torque and goes on."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*out of date.*")
        env = gym.make(
            "SlipperyBiped-v1", gait="sticky-0.30", reference_controller="io", friction=0.1
        )
    env.reset(seed=1)
    continuous = env.unwrapped._backend.simulator
    for _ in range(10):
        before = continuous.get_state()  # the start of the control period that faults
        if env.step(np.zeros(4, np.float32))[2]:
            break
    assert continuous.fault is not None and continuous.fault.reason == "contact_inconsistent"
    continuous.set_state(before)  # (deterministic: the same period faults again)
    assert continuous.advance(0.01).fault.reason == "contact_inconsistent"

    sampled = HybridSimulator(
        amber, continuous.controller, friction=0.1, sample_clock=SampleClock(1e-3)
    )
    sampled.set_state(before)  # the same state, gait and mu: only the controller samples
    result = sampled.advance(0.01)
    assert result.fault is None
    assert any(event.time > before.time for event in result.events)  # it passed the events
    assert sampled.advance(0.04).fault is None
    env.close()


def test_sampled_state_restores_bit_for_bit(amber, slippery):
    sim = _walking(amber, slippery, SampleClock(0.002), mu=0.1)
    sim.advance(0.13, np.array([2.0, 0.0, -1.0, 0.5]))
    saved = sim.get_state()
    first = sim.advance(0.2)
    q, qd = sim.q, sim.qd
    sim.set_state(saved)
    again = sim.advance(0.2)
    np.testing.assert_array_equal(sim.q, q)
    np.testing.assert_array_equal(sim.qd, qd)
    assert [e.edge for e in first.events] == [e.edge for e in again.events]


@pytest.mark.parametrize("period", [0.0, -1e-3, float("nan"), "1 ms"])
def test_a_bad_sample_period_is_named(period):
    with pytest.raises(ValueError, match="sample period"):
        SampleClock(period)  # type: ignore[arg-type]


def _slide_on_the_cone_boundary():
    """slippery-0.30 under sampled PD at mu = 0.2 (seed 1): at t = 4.6887 s a sample leaves the
    stance foot at rest with its stick forces on the cone boundary to round-off, so the slide
    it starts has zero acceleration and cannot be seen within the shortest step. (Found by
    search, as any such instant is: it depends on the trajectory's last bits, and moves when
    the arithmetic of the dynamics changes.)"""
    env = gym.make("SlipperyBiped-v2", gait="slippery-0.30", reference_controller="pd")
    env.reset(seed=1, options={"friction": 0.2})
    for _ in range(468):
        assert not env.step(np.zeros(4))[2]
    return env


def test_a_slide_that_cannot_be_seen_to_start_is_settled_not_a_zeno_fault(monkeypatch):
    """Left alone, the slide stops at once and starts again at one instant, and the events
    accumulate (``zeno``). The limit is taken instead: the foot slides on (the mode that holds
    over the probe), is seen to move, and stops half a millisecond later like any slide."""
    import slippery_biped_env.hybrid.advancing as advancing_module

    env = _slide_on_the_cone_boundary()
    _, _, terminated, _, info = env.step(np.zeros(4))
    assert not terminated
    edges = [(e["time"], e["edge"]) for e in info["events"]]
    start = next(t for t, edge in edges if edge == "0->s" and abs(t - 4.68874) < 1e-5)
    stop = next(t for t, edge in edges if edge == "s->0" and t > start)
    assert 1e-5 < stop - start < 1e-3  # a real slide, seen and located
    env.close()

    monkeypatch.setattr(advancing_module, "SLIDE_PROBE_S", 0.0)  # no limit taken: the fault
    env = _slide_on_the_cone_boundary()
    _, _, terminated, _, info = env.step(np.zeros(4))
    assert terminated and info["termination_reason"] == "zeno"
    env.close()


def test_an_advance_reports_each_account_as_the_change_of_its_total(amber, slippery):
    """Each running integral an advance reports is its own total's change over the advance,
    bit for bit (the result is built positionally from the state's accounts: a misordering
    would hand one account's change to another), across slides and touchdowns on ice."""
    sim = _walking(amber, slippery, SampleClock(1e-3), mu=0.12)
    rng = np.random.default_rng(5)
    accounts = ("motor_work", "positive_work", "friction_work", "slip_distance", "torque_squared")
    differing = set()
    for _ in range(60):
        before = sim.totals
        result = sim.advance(0.01, rng.uniform(-3.0, 3.0, 4))
        after = sim.totals
        for name in accounts:
            assert getattr(result, name) == after[name] - before[name], name
        assert result.impact_loss == after["impact_loss"] - before["impact_loss"]
        differing.add(len({getattr(result, name) for name in accounts}))
        if result.fault is not None:
            break
    assert max(differing) == len(accounts)  # (the accounts told apart: all five differ)
