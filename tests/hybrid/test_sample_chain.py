"""The compiled sample chain against the Python loop it stands in for.

A chain takes the event-free sample intervals of a control period in one compiled call and leaves
every event to the Python loop (see :mod:`slippery_biped_env.hybrid.sample_chain`). With and
without it, a simulation must have the same events at the same times (1e-9 s) and the same states
(1e-9), and report the same fastest slide of each period (the sample the friction estimate
reads); it is built to agree bit for bit. Each case also checks that the chain did take a share of
the intervals, so that a chain that never runs cannot pass.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import slippery_biped_env  # noqa: F401  (registers the envs)
from slippery_biped_env.envs import LATEST_ENV_ID
from slippery_biped_env.gait import load_gait
from slippery_biped_env.hybrid import FAULT_REASONS, FrictionField, HybridSimulator
from slippery_biped_env.hybrid.domains import Domain
from slippery_biped_env.hybrid.sampling import SampleClock

PERIOD_S = 0.01


def _twins(amber, gait_name: str, friction, controller: str) -> list[HybridSimulator]:
    """The same sampled simulation with the chain (first) and with the Python loop alone."""
    gait = load_gait(gait_name)
    sims = []
    for samples_per_call in (11, None):
        sim = HybridSimulator(
            amber,
            gait.reference_controller(controller),
            friction=friction,
            max_substep=2.5e-3,
            substeps_per_call=4,
            tolerance=1e-8,
            sample_clock=SampleClock.from_rate(1000),
            samples_per_call=samples_per_call,
            track_slides=True,
        )
        sim.reset_at_touchdown(*gait.pre_impact, gait.stance_leg)
        sims.append(sim)
    return sims


def _run_both(sims: list[HybridSimulator], periods: int, amplitude: float, seed: int = 0):
    """Advance both under the same random held inputs; the domains each period started in, how
    many intervals the chain took in each, and each period's fastest slide."""
    rng = np.random.default_rng(seed)
    chained, domains, slides = [], [], []
    for _ in range(periods):
        held = amplitude * rng.uniform(-1.0, 1.0, 4)
        before = sims[0].sample_interval_counts["chain"]
        domains.append(sims[0].domain)
        results = [sim.advance(PERIOD_S, held) for sim in sims]
        chained.append(sims[0].sample_interval_counts["chain"] - before)
        assert np.abs(sims[0].q - sims[1].q).max() <= 1e-9
        assert np.abs(sims[0].qd - sims[1].qd).max() <= 1e-9
        assert sims[0].totals == pytest.approx(sims[1].totals, abs=1e-9)
        _same_observation(sims)
        _same_slide(results)
        slides.append(results[0].fastest_slide)
        assert (results[0].fault is None) == (results[1].fault is None)
        if results[0].fault is not None:
            assert results[0].fault.reason == results[1].fault.reason
            break
    _same_events(sims)
    assert sims[1].sample_interval_counts["chain"] == 0
    return domains, chained, slides


def _same_slide(results) -> None:
    """The period's fastest slide: the same sample, whichever took its interval."""
    chained, looped = (result.fastest_slide for result in results)
    assert (chained is None) == (looped is None)
    if chained is None:
        return
    assert abs(chained.time - looped.time) <= 1e-9
    assert chained.speed == pytest.approx(looped.speed, rel=1e-9, abs=1e-12)
    assert np.abs(chained.q - looped.q).max() <= 1e-9
    assert np.abs(chained.qd - looped.qd).max() <= 1e-9
    assert np.allclose(chained.qdd, looped.qdd, rtol=1e-9, atol=1e-9)
    assert np.allclose(chained.torque, looped.torque, rtol=1e-9, atol=1e-9)
    assert chained.stance_leg == looped.stance_leg and chained.modes == looped.modes


#: What an observation holds (:class:`slippery_biped_env.hybrid.Observation`).
_OBSERVED = ("torque", "reference_torque", "contact_forces", "guards", "qdd", "feet_acceleration")


def _same_observation(sims: list[HybridSimulator]) -> None:
    """The observation after the period: the chain's own outputs where a chain ended it, the
    domain's ``observe`` evaluated again in the Python loop."""
    chained, looped = (sim.observe() for sim in sims)
    for name in _OBSERVED:
        assert np.allclose(getattr(chained, name), getattr(looped, name), rtol=1e-9, atol=1e-9)


def _same_events(sims: list[HybridSimulator]) -> None:
    chained, looped = sims[0].events, sims[1].events
    assert [event.edge for event in chained] == [event.edge for event in looped]
    for a, b in zip(chained, looped, strict=True):
        assert abs(a.time - b.time) <= 1e-9
        assert a.stance_after == b.stance_after and a.domain_after is b.domain_after


@pytest.mark.parametrize(
    ("gait", "mu", "controller"),
    [("sticky-0.30", 1.0, "pd"), ("slippery-0.30", 0.1, "io"), ("slippery-0.30", 1.0, "pd")],
)
def test_the_chain_reproduces_the_loop_on_the_stored_gaits(amber, gait, mu, controller):
    """1.5 s of each gait (several steps, each with its impact, and slips where the gait slips)
    under small random residuals: most intervals go through the chain, with the same result."""
    sims = _twins(amber, gait, mu, controller)
    _, _, slides = _run_both(sims, 150, amplitude=2.0)
    if gait.startswith("slippery") and mu < 0.2:  # (the slippery gait slips on purpose)
        assert any(slide is not None and slide.speed > 1e-3 for slide in slides)
    counts = sims[0].sample_interval_counts
    assert sum(1 for e in sims[0].events if e.is_impact) >= 2
    assert counts["chain"] > 4 * counts["loop"]


def test_the_chain_reproduces_the_loop_in_double_support(amber):
    """On ice (mu = 0.05) the slippery gait ends in double support, both feet sliding: the chain
    takes double-support intervals too, with the same events and states."""
    sims = _twins(amber, "slippery-0.30", 0.05, "pd")
    domains, chained, slides = _run_both(sims, 150, amplitude=1.0)
    in_double = [n for domain, n in zip(domains, chained, strict=True) if domain is Domain.DOUBLE]
    assert in_double and sum(in_double) > 0
    both_down = [s for s in slides if s is not None and all(m.kind != "flight" for m in s.modes)]
    assert both_down, "no slide of double support was reported"


def test_the_chain_reproduces_the_loop_across_friction_patches(amber):
    """Narrow patches under a sliding foot: the patch crossings are events (left to the loop),
    and the intervals between them go through the chain."""
    patches = tuple((x, x + 0.02, 0.14) for x in np.arange(-1.0, 3.0, 0.04))
    field = FrictionField(0.1, patches=patches)
    sims = _twins(amber, "slippery-0.30", field, "io")
    _run_both(sims, 120, amplitude=1.0)
    assert any(event.edge == "patch" for event in sims[0].events)
    assert sims[0].sample_interval_counts["chain"] > 0


def test_the_chain_reproduces_the_loop_up_to_a_fault(monkeypatch):
    """An episode that ends in a physics fault (dry ground onto an ice patch under random
    residuals; seed 60 ends in a ``painleve`` fault, found by search): the same observations
    every step, and the same fault, with and without the chain."""
    kwargs = {
        "gait": "slippery-0.42",
        "friction": (1.3, 2.0),
        "friction_patches": ((0.3, 0.8, 0.03),),
        "reset_noise_scale": 0.06,
        "disable_env_checker": True,
    }
    runs = []
    for chains in ("1", "0"):
        monkeypatch.setenv("SLIPPERY_BIPED_SAMPLE_CHAINS", chains)
        env = gym.make(LATEST_ENV_ID, **kwargs)
        rng = np.random.default_rng(60)
        observation, info = env.reset(seed=60)
        observations = [observation]
        for _ in range(400):
            observation, _, terminated, truncated, info = env.step(0.8 * rng.uniform(-1, 1, 4))
            observations.append(observation)
            if terminated or truncated:
                break
        counts = env.unwrapped._backend.simulator.sample_interval_counts
        runs.append((np.array(observations), info["termination_reason"], counts["chain"]))
        env.close()
    (chained, reason, taken), (looped, looped_reason, not_taken) = runs
    assert reason in FAULT_REASONS and reason == looped_reason
    assert chained.shape == looped.shape
    assert np.abs(chained - looped).max() <= 1e-9
    assert taken > 0 and not_taken == 0


def test_a_period_that_a_chain_ends_is_observed_from_the_chain_as_observe_would_see_it(amber):
    """The env reads the observation after every period. Where a chain ended the period, its
    outputs are that observation (no further call); they equal, bit for bit, what the domain's
    ``observe`` gives at that state under the input held there. (Until the first impact the
    periods end at sample instants, and the sample taken there is observed by ``observe``.)"""
    (sim,) = _twins(amber, "sticky-0.30", 1.0, "pd")[:1]
    from_chain = 0
    for _ in range(150):
        sim.advance(PERIOD_S, np.full(4, 0.5))
        motion = sim._motion
        if motion.observed is None or "chain" not in motion.observed.name:
            continue
        from_chain += 1
        read = sim.observe()
        motion.observed = None  # (now evaluated afresh)
        evaluated = sim.observe()
        for name in _OBSERVED:
            assert np.array_equal(getattr(read, name), getattr(evaluated, name)), name
    assert sum(1 for e in sim.events if e.is_impact) >= 2 and from_chain > 50


def test_the_readings_an_env_reports_are_the_observations_as_copies(amber):
    """``readings()`` (what the env's snapshot reads after every period) gives ``observe()``'s
    torque, reference torque, contact forces and accelerations, bit for bit, whether a chain's
    outputs hold the observation or the domain's ``observe`` is evaluated afresh; and copies,
    which the next period does not overwrite."""
    (sim,) = _twins(amber, "sticky-0.30", 1.0, "pd")[:1]
    fields = ("torque", "reference_torque", "contact_forces", "qdd")
    read_from = set()
    for _ in range(150):  # (chains end periods once an impact has moved the sample instants)
        sim.advance(PERIOD_S, np.full(4, 0.5))
        for fresh in (False, True):
            if fresh:
                sim._motion.observed = None
            read_from.add(None if sim._motion.observed is None else sim._motion.observed.name)
            readings, observation = sim.readings(), sim.observe()
            for name, reading in zip(fields, readings, strict=True):
                assert np.array_equal(reading, getattr(observation, name)), name
    kept = [reading.copy() for reading in readings]
    sim.advance(PERIOD_S, np.full(4, -0.5))
    assert all(np.array_equal(a, b) for a, b in zip(readings, kept, strict=True))
    assert None in read_from and any(name and "chain" in name for name in read_from)
