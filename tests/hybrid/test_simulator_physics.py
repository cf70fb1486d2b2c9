"""The hybrid simulator against physics: energy, constraints, the friction law, impacts, timing."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from slippery_biped_env.hybrid import Domain, JointPD
from tests.hybrid.scenarios import POSTURE, energy_balance_error, run, stance_state


def _spring_energy(sim, kp: float) -> float:
    """Potential energy of the PD controller's springs (kd = 0 makes it conservative)."""
    q_stance, _ = sim.stance_coordinates()
    return 0.5 * kp * float(np.sum((q_stance[3:] - POSTURE) ** 2))


def _balanced_pitch(amber) -> float:
    """Torso pitch that puts the centre of mass right above the stance foot."""

    def offset(pitch: float) -> float:
        q, qd = stance_state(amber, POSTURE, pitch=pitch)
        terms = amber.evaluate(q, qd)
        return terms.com[0] - terms.feet["left"].position[0]

    return brentq(offset, -0.3, 0.3)


@pytest.mark.parametrize(
    ("mu", "min_duration"), [(0.0, 0.9), (5.0, 3.0)], ids=["frictionless", "sticking"]
)
def test_conservative_motion_on_the_stance_foot_conserves_energy(
    amber, make_pd_simulator, mu, min_duration
):
    """Joint springs and no damping: T + V + spring energy stays constant for seconds.

    Frictionless, the foot slides back and forth (slip reversals, even a hop) until the swing
    foot lands; sticking, the robot balances for seconds before it starts to slide.
    """
    kp = 300.0
    sim = make_pd_simulator(kp=kp, kd=0.0, friction=mu)
    q, qd = stance_state(amber, POSTURE, pitch=_balanced_pitch(amber))
    sim.reset(q, qd, "left")
    initial = sum(sim.energy()) + _spring_energy(sim, kp)
    worst = 0.0
    while sim.time < 5.0:
        events = sim.advance(0.01).events
        if any(e.is_impact for e in events) or (mu > 0 and events):
            break  # from here on impacts and friction dissipate
        assert np.max(np.abs(sim.observe().torque)) < 40.0  # unsaturated: the springs are exact
        worst = max(worst, abs(sum(sim.energy()) + _spring_energy(sim, kp) - initial))
    assert sim.time > min_duration
    assert worst / abs(initial) < 1e-8


def test_energy_lost_equals_friction_work_plus_impact_losses(amber, make_pd_simulator):
    """Through slips, slipping and sticking impacts and flight, energy is fully accounted for."""
    sim = make_pd_simulator(kd=0.0, friction=1.0)
    q, qd = stance_state(amber, POSTURE)
    sim.reset(q, qd, "left")
    initial = sum(sim.energy())
    edges = set()
    while sim.time < 1.5 and sim.fault is None:
        edges |= {e.edge for e in sim.advance(0.01).events}
        assert abs(energy_balance_error(sim, initial)) < 1e-7 * abs(initial)
    assert {"0->s", "I:s->0", "I:s->s"} <= edges
    assert sim.totals["friction_work"] > 0.1 and sim.totals["impact_loss"] > 0.05


def test_sticking_foot_stays_put_and_its_acceleration_is_zero(amber, make_pd_simulator):
    sim = make_pd_simulator(friction=1.0, record=True)
    q, qd = stance_state(amber, POSTURE, pitch=-0.05)
    sim.reset(q, qd, "left")
    anchor = sim.foot_position("left")
    while sim.time < 0.5:
        assert not sim.advance(0.01).events
        observation = sim.observe()
        foot = amber.evaluate(sim.q, sim.qd).feet["left"]
        np.testing.assert_allclose(
            foot.jacobian @ observation.qdd + foot.jacobian_dot_qd, 0, atol=1e-9
        )
        assert abs(observation.contact_force[0]) < observation.contact_force[1]
    trajectory = sim.trajectory()
    drift = [
        np.linalg.norm(amber.evaluate(q, qd).feet["left"].position - anchor)
        for q, qd in zip(trajectory.q, trajectory.qd, strict=True)
    ]
    assert len(drift) > 100 and max(drift) < 1e-10


def test_slipping_foot_feels_the_full_friction_opposing_its_motion(amber, make_pd_simulator):
    sim = make_pd_simulator(friction=0.6)
    q, qd = stance_state(amber, POSTURE, velocity=[0.5, 0, 0, 0, 0, 0, 0])
    sim.reset(q, qd, "left")
    initial = sum(sim.energy())
    assert sim.domain is Domain.SLIP_FORWARD
    samples = 0
    while sim.domain.kind == "slip":
        observation = sim.observe()
        force_x, force_z = observation.contact_force
        slip_velocity = amber.evaluate(sim.q, sim.qd).feet["left"].velocity[0]
        assert force_z > 0 and slip_velocity > 0
        assert force_x == pytest.approx(-0.6 * force_z, rel=1e-12)
        sim.advance(0.0005)
        samples += 1
    assert samples > 5 and sim.events[-1].edge == "s->0"
    totals = sim.totals
    assert totals["slip_distance"] > 0 and totals["friction_work"] > 0
    assert abs(energy_balance_error(sim, initial)) < 1e-9 * abs(initial)


def test_impacts_obey_their_laws_and_never_add_kinetic_energy(amber, make_pd_simulator):
    impacts = []
    for mu, pitch in [(1.0, 0.0), (0.3, 0.0), (1.0, -0.1), (0.5, 0.1)]:
        sim = make_pd_simulator(kd=0.0, friction=mu)
        q, qd = stance_state(amber, POSTURE, pitch=pitch)
        sim.reset(q, qd, "left")
        impacts += [e for e in run(sim, 1.5) if e.is_impact]
    kinds = {e.domain_after.kind for e in impacts}
    assert {"stick", "slip"} <= kinds <= {"stick", "slip", "double"}
    for event in impacts:
        if (
            event.domain_after is Domain.DOUBLE
        ):  # two-contact impacts: tests/hybrid/test_double_support.py
            assert event.kinetic_energy_after <= event.kinetic_energy_before + 1e-12
            continue
        assert event.kinetic_energy_after <= event.kinetic_energy_before + 1e-12
        foot = amber.evaluate(event.q_after, event.qd_after).feet[event.stance_after]
        impulse_x, impulse_z = event.impulse
        assert impulse_z >= 0
        if event.domain_after is Domain.STICK:
            np.testing.assert_allclose(foot.velocity, 0, atol=1e-12)
            assert abs(impulse_x) <= event.mu * impulse_z
        else:
            sigma = event.domain_after.slip_direction
            assert foot.velocity[1] == pytest.approx(0, abs=1e-12)
            assert sigma * foot.velocity[0] > 0
            assert impulse_x == pytest.approx(-sigma * event.mu * impulse_z, rel=1e-12)
        np.testing.assert_array_equal(event.q_before, event.q_after)


def test_event_times_converge_as_the_tolerance_tightens(amber, make_pd_simulator):
    q, qd = stance_state(amber, POSTURE)

    def first_events(**kwargs):
        sim = make_pd_simulator(kd=0.0, friction=1.0, **kwargs)
        sim.reset(q, qd, "left")
        return [(e.time, e.edge) for e in run(sim, 1.1)][:4]

    reference = first_events(tolerance=1e-13, max_substep=1e-4)
    default = first_events()
    assert [edge for _, edge in default] == [edge for _, edge in reference]
    assert len(reference) >= 3
    errors = [abs(a - b) for (a, _), (b, _) in zip(default, reference, strict=True)]
    assert max(errors) < 1e-9


def test_same_inputs_give_bit_identical_trajectories(amber, make_pd_simulator):
    def trajectory():
        sim = make_pd_simulator(kd=0.0, friction=0.5, record=True)
        q, qd = stance_state(amber, POSTURE)
        sim.reset(q, qd, "left")
        run(sim, 1.2, held_input=np.array([1.0, -2.0, 0.5, 0.0]))
        return sim.trajectory(), [(e.time, e.edge) for e in sim.events]

    (first, first_events), (second, second_events) = trajectory(), trajectory()
    assert first_events == second_events and len(first_events) > 2
    np.testing.assert_array_equal(first.time, second.time)
    np.testing.assert_array_equal(first.q, second.q)
    np.testing.assert_array_equal(first.qd, second.qd)


def test_held_input_adds_to_the_controller_and_saturates(amber, make_pd_simulator):
    sim = make_pd_simulator(friction=1.0)
    q, qd = stance_state(amber, POSTURE + np.array([0.0, 0.0, 0.1, 0.0]))
    sim.reset(q, qd, "left")
    reference = sim.observe().reference_torque
    held = np.array([5.0, -5.0, 100.0, 0.0])
    torque = sim.observe(held).torque
    np.testing.assert_allclose(torque[[0, 1, 3]], (reference + held)[[0, 1, 3]])
    assert torque[2] == pytest.approx(40.0, abs=1e-12)
    pd = JointPD(POSTURE)
    assert pd.parameter_count == 12
