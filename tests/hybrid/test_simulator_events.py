"""Every kind of event in constructed scenarios, the faults, and bad input."""

from __future__ import annotations

import itertools
import re

import casadi as ca
import numpy as np
import pytest

from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.hybrid import (
    FAULT_REASONS,
    PAPER_EDGES,
    Domain,
    FrictionField,
    HybridSimulator,
    JointPD,
    SimulationFault,
    domain_dynamics,
)
from tests.conftest import TEST_MODELS
from tests.hybrid.scenarios import (
    POSTURE,
    REACHING_POSTURE,
    energy_balance_error,
    run,
    stance_state,
)

FLIGHT_EDGES = {"0->f", "s->f", "I:f->0", "I:f->s"}
#: A spread-legs posture whose forward slip turns Painleve-inconsistent near mu = 0.40.
SPREAD_POSTURE = np.array([0.1, -0.3, 0.3, 0.2])


@pytest.fixture(scope="module")
def rod() -> BipedDynamics:
    return BipedDynamics.from_robot(
        TEST_MODELS / "painleve_rod.xml", foot_sites=("tip", "tail"), leg_names=("tip", "tail")
    )


def _rod_state(rod: BipedDynamics, angle: float, spin: float = 0.0):
    """The rod at ``angle`` from horizontal on its tip, turning about the tip at ``spin`` rad/s."""
    q = np.array([0.0, 0.0, angle])
    tip = rod.evaluate(q, np.zeros(3)).feet["tip"]
    q[:2] -= tip.position
    jacobian = rod.evaluate(q, np.zeros(3)).feet["tip"].jacobian
    centre_velocity = -np.linalg.solve(jacobian[:, :2], jacobian[:, 2] * spin)
    return q, np.array([*centre_velocity, spin])


def test_slip_reversal_is_taken_when_the_stick_forces_leave_the_cone(amber, make_pd_simulator):
    """Sliding back on a leg that pushes the foot forward: the foot stops, then slides forward."""
    sim = make_pd_simulator(targets=REACHING_POSTURE, friction=0.3)
    q, qd = stance_state(amber, REACHING_POSTURE, velocity=[-0.3, 0, 0, 0, 0, 0, 0])
    sim.reset(q, qd, "left")
    assert sim.domain is Domain.SLIP_BACKWARD
    events = run(sim, 0.02)
    reversal = events[0]
    assert reversal.edge == "s->s"
    assert (reversal.domain_before, reversal.domain_after) == (
        Domain.SLIP_BACKWARD,
        Domain.SLIP_FORWARD,
    )
    foot = amber.evaluate(reversal.q_after, reversal.qd_after).feet["left"]
    np.testing.assert_allclose(foot.velocity, 0.0, atol=1e-12)
    assert (
        abs(amber.evaluate(reversal.q_before, reversal.qd_before).feet["left"].velocity[0]) < 1e-9
    )


def test_slip_ends_in_stick_when_the_stick_forces_are_inside_the_cone(amber, make_pd_simulator):
    sim = make_pd_simulator(friction=0.6)
    q, qd = stance_state(amber, POSTURE, velocity=[0.5, 0, 0, 0, 0, 0, 0])
    sim.reset(q, qd, "left")
    (stop,) = run(sim, 0.05)
    assert (stop.edge, stop.domain_before, stop.domain_after) == (
        "s->0",
        Domain.SLIP_FORWARD,
        Domain.STICK,
    )
    assert 0.001 < stop.time < 0.05
    force_x, force_z = sim.observe().contact_force
    assert abs(force_x) < 0.6 * force_z


@pytest.mark.parametrize("mu_offset", [-1e-6, 1e-6])
def test_painleve_rod_is_flagged_exactly_above_four_thirds(rod, mu_offset):
    mu = 4 / 3 + mu_offset
    sim = HybridSimulator(rod, friction=mu)
    q, _ = _rod_state(rod, (np.pi - np.arctan(4 / 3)) / 2)
    sim.reset(q, np.array([0.5, 0.0, 0.0]), "tip")  # tip sliding away from the centre
    if mu_offset > 0:
        assert sim.fault is not None and sim.fault.reason == "painleve"
        assert sim.events[-1].edge == "fault:painleve"
        with pytest.raises(SimulationFault, match="painleve"):
            sim.advance(0.01)
    else:
        assert sim.fault is None and sim.domain is Domain.SLIP_FORWARD


def test_amber_forward_slip_turns_painleve_inconsistent_at_its_threshold(amber, make_pd_simulator):
    """SPEC: with AMBER's rotor inertia, forward slip in a spread stance fails near mu = 0.4."""
    s = amber.symbolic
    foot = s.feet["left"]
    mu = ca.SX.sym("mu")
    slip = domain_dynamics(
        s.D, s.H, ca.DM(s.B), foot.jacobian, foot.jacobian_dot_qd, Domain.SLIP_FORWARD, mu
    )
    painleve = ca.Function("painleve", [s.q, mu], [slip.painleve])
    q, qd = stance_state(amber, SPREAD_POSTURE, velocity=[0.3, 0, 0, 0, 0, 0, 0])
    at_zero, at_one = float(painleve(q, 0.0)), float(painleve(q, 1.0))
    threshold = at_zero / (at_zero - at_one)  # J_z D^-1 Jt^T is affine in mu
    assert 0.3 < threshold < 0.5
    below = make_pd_simulator(targets=SPREAD_POSTURE, friction=threshold * (1 - 1e-6))
    below.reset(q, qd, "left")
    assert below.fault is None and below.domain is Domain.SLIP_FORWARD
    above = make_pd_simulator(targets=SPREAD_POSTURE, friction=threshold * (1 + 1e-6))
    above.reset(q, qd, "left")
    assert above.fault is not None and above.fault.reason == "painleve"
    assert above.domain is Domain.STICK  # the slip that was not entered is not reported
    assert above.mu == threshold * (1 + 1e-6)


def test_a_slipping_foot_crossing_a_patch_takes_its_friction(amber, make_pd_simulator):
    patches = FrictionField(0.6, ((0.001, 1.0, 0.1),))
    sim = make_pd_simulator(friction=patches)
    q, qd = stance_state(amber, POSTURE, velocity=[0.5, 0, 0, 0, 0, 0, 0])
    sim.reset(q, qd, "left")
    initial = sum(sim.energy())
    events = run(sim, 0.05)
    patch = next(e for e in events if e.edge == "patch")
    foot_x = amber.evaluate(patch.q_after, patch.qd_after).feet["left"].position[0]
    assert foot_x == pytest.approx(0.001, abs=1e-9)
    assert patch.mu == 0.1 and sim.mu == 0.1
    assert abs(energy_balance_error(sim, initial)) < 1e-9 * abs(initial)
    assert patches.mu_at(0.0) == 0.6 and patches.mu_at(0.5) == 0.1


def test_flight_after_liftoff_and_touchdown_from_flight():
    """RABBIT pushes off hard enough to leave the ground, flies, and lands."""
    rabbit = BipedDynamics.from_robot(TEST_MODELS / "rabbit.xml")
    posture = np.array([-0.6, 0.3, 0.6, -1.2])
    push = np.array([150.0, -75.0, 0.0, 0.0])
    q, qd = stance_state(rabbit, posture)
    sim = HybridSimulator(rabbit, JointPD(posture, kp=2000, kd=100), friction=1.0)
    sim.reset(q, qd, "left")
    initial = sum(sim.energy())
    events = run(sim, 0.1, held_input=push)
    edges = [e.edge for e in events]
    assert "s->f" in edges or "0->f" in edges
    landing = next(e for e in events if e.edge.startswith("I:f->"))
    assert landing.domain_before is Domain.FLIGHT
    assert abs(energy_balance_error(sim, initial)) < 1e-8 * abs(initial)

    grounded = HybridSimulator(
        rabbit, JointPD(posture, kp=2000, kd=100), friction=1.0, simulate_flight=False
    )
    grounded.reset(q, qd, "left")
    run(grounded, 0.1, held_input=push)
    assert grounded.fault is not None and grounded.fault.reason == "liftoff"


def test_a_rod_landing_flat_is_named_as_redundant_contact(rod):
    """A rod falling flat lands on its second end while the first is still on the ground: two
    point contacts on a three-dof body are dependent constraints, a fault of its own name."""
    sim = HybridSimulator(rod, friction=0.5)
    q, qd = _rod_state(rod, 0.9, spin=-2.0)
    sim.reset(q, qd, "tip")
    run(sim, 1.0)
    assert sim.fault is not None and sim.fault.reason == "contact_redundant"
    assert sim.fault.reason in FAULT_REASONS
    last = sim.events[-1]
    assert last.edge == "fault:contact_redundant"
    np.testing.assert_array_equal(last.qd_after, last.qd_before)  # the impact is not applied


def test_zeno_chattering_is_detected(amber, make_pd_simulator):
    sim = make_pd_simulator(kd=0.0, friction=1.0, zeno_window=0.05, zeno_max_events=2)
    q, qd = stance_state(amber, POSTURE)
    sim.reset(q, qd, "left")
    run(sim, 2.0)
    assert sim.fault is not None and sim.fault.reason == "zeno"
    assert sim.events[-1].edge == "fault:zeno"  # the transition in progress stopped there
    assert sim.domain is sim.events[-1].domain_after


def test_a_foot_that_barely_lifts_off_cannot_sink_into_the_ground(amber, make_pd_simulator):
    """After an impact the trailing foot may rise at mm/s and come back within one step; its
    landing must still be found (here it once sank 4 cm unnoticed)."""
    sim = make_pd_simulator(kd=0.0, friction=0.2, targets=REACHING_POSTURE, record=True)
    q, qd = stance_state(amber, REACHING_POSTURE)
    sim.reset(q, qd, "left")
    run(sim, 1.0)
    trajectory = sim.trajectory()
    heights = [
        amber.evaluate(q, q * 0).feet["right" if stance == "left" else "left"].position[1]
        for q, stance in zip(trajectory.q, trajectory.stance_leg, strict=True)
    ]
    assert min(heights) > -1e-6


class _NaNController:
    """Torque sqrt(p) on every joint: a negative parameter makes it NaN."""

    parameter_count = 1

    def default_parameters(self) -> np.ndarray:
        return np.array([1.0])

    def torque(self, context, parameters):
        return ca.sqrt(parameters[0]) * ca.SX.ones(context.input_matrix.shape[1])


def test_non_finite_state_is_a_fault_not_a_nan(amber):
    sim = HybridSimulator(amber, _NaNController(), friction=1.0, compile=False)
    q, qd = stance_state(amber, POSTURE)
    sim.reset(q, qd, "left")
    sim.controller_parameters = np.array([-1.0])  # NaN torque from now on
    result = sim.advance(0.01)
    assert result.fault is not None and result.fault.reason == "non_finite"
    assert np.all(np.isfinite(sim.q)) and np.all(np.isfinite(sim.qd))
    sim.reset(q, qd, "left")  # and at a start, where the contact mode is decided
    assert sim.fault is not None and sim.fault.reason == "non_finite"


def test_start_at_touchdown_applies_the_impact_under_the_new_friction(amber, make_pd_simulator):
    sim = make_pd_simulator(kd=0.0, friction=1.0)
    q, qd = stance_state(amber, POSTURE)
    sim.reset(q, qd, "left")
    impact = next(e for e in run(sim, 1.1) if e.is_impact)
    again = make_pd_simulator(kd=0.0, friction=impact.mu)
    again.reset_at_touchdown(impact.q_before, impact.qd_before, impact.stance_before)
    first = again.events[0]
    assert first.edge == impact.edge.replace("I:s", "I:0")
    np.testing.assert_allclose(first.qd_after, impact.qd_after, atol=1e-12)
    slippery = make_pd_simulator(kd=0.0, friction=0.05)
    slippery.reset_at_touchdown(impact.q_before, impact.qd_before, impact.stance_before)
    assert slippery.events[0].edge == "I:0->s"
    assert slippery.stance_leg == impact.stance_after


def test_event_log_uses_only_the_graph_edges(amber, make_pd_simulator):
    edges = set()
    starts = [(POSTURE, None), (REACHING_POSTURE, [-0.3, 0, 0, 0, 0, 0, 0])]
    for (posture, velocity), mu in itertools.product(starts, (0.2, 0.5, 1.0)):
        sim = make_pd_simulator(kd=0.0, friction=mu, targets=posture)
        q, qd = stance_state(amber, posture, velocity=velocity)
        sim.reset(q, qd, "left")
        events = run(sim, 1.5)
        assert all(a.time <= b.time for a, b in itertools.pairwise(events))
        edges |= {e.edge for e in events}
    allowed = set(PAPER_EDGES) | FLIGHT_EDGES | {"patch"} | {f"fault:{r}" for r in FAULT_REASONS}
    double_support = re.compile(r"(I:)?([0sf]|d[0s]{2})->([0sf]|d[0s]{2})")
    assert {edge for edge in edges if not double_support.fullmatch(edge)} <= allowed
    assert len(edges & set(PAPER_EDGES)) >= 4


def test_bad_input_is_named(amber, make_pd_simulator):
    sim = make_pd_simulator(friction=1.0)
    q, qd = stance_state(amber, POSTURE)
    with pytest.raises(RuntimeError, match="reset"):
        sim.advance(0.01)
    with pytest.raises(ValueError, match=r"q must have shape \(7,\)"):
        sim.reset(q[:6], qd, "left")
    with pytest.raises(ValueError, match="qd must be finite"):
        sim.reset(q, np.full(7, np.nan), "left")
    with pytest.raises(ValueError, match="unknown stance leg 'middle'"):
        sim.reset(q, qd, "middle")
    lifted = q.copy()
    lifted[1] += 0.01
    with pytest.raises(ValueError, match="stance foot must be on the ground"):
        sim.reset(lifted, qd, "left")
    sim.reset(q, qd, "left")
    with pytest.raises(ValueError, match=r"held input must have shape \(4,\)"):
        sim.advance(0.01, held_input=np.zeros(3))
    with pytest.raises(ValueError, match="held input must be finite"):
        sim.advance(0.01, held_input=np.array([0.0, np.inf, 0.0, 0.0]))
    with pytest.raises(ValueError, match="duration"):
        sim.advance(-0.01)
    with pytest.raises(ValueError, match="takes 12 parameters"):
        sim.controller_parameters = np.zeros(3)
    with pytest.raises(ValueError, match="non-negative finite"):
        FrictionField(-0.1)
    with pytest.raises(ValueError, match="overlap"):
        FrictionField(0.5, ((0.0, 1.0, 0.1), (0.5, 2.0, 0.2)))
    with pytest.raises(ValueError, match="x_start < x_end"):
        FrictionField(0.5, ((1.0, 0.0, 0.1),))


def test_an_advance_that_cannot_finish_within_its_budget_is_a_named_fault(amber):
    """Stiff gains make the step size collapse; the budget ends the advance with a reason."""
    sim = HybridSimulator(amber, JointPD(POSTURE, kp=1e8, kd=1e6), max_calls_per_advance=50)
    q, qd = stance_state(amber, POSTURE)
    sim.reset(q, qd, "left")
    sim.advance(0.01)
    assert sim.fault is not None and sim.fault.reason == "substep_budget"
    assert sim.fault.reason in FAULT_REASONS


@pytest.mark.parametrize("round_off", [-1e-16, 0.0, 1e-16])
def test_a_foot_sliding_onto_a_patch_boundary_counts_as_past_it(round_off):
    """A foot that has reached a boundary to round-off, on either side, has crossed it: it meets
    the friction beyond and the next boundary ahead, so the crossing cannot fire again at the same
    instant (it did, as a zeno of 'patch' events, when a contact decision re-read the boundary)."""
    field = FrictionField(1.0, ((0.5, 1.5, 0.05),))
    at = 0.5 + round_off
    assert field.mu_at(field.just_ahead(at, +1)) == 0.05
    assert field.next_boundary(field.just_ahead(at, +1), +1) == 1.5
    back = 1.5 + round_off
    assert field.mu_at(field.just_ahead(back, -1)) == 0.05
    assert field.next_boundary(field.just_ahead(back, -1), -1) == 0.5
    assert field.just_ahead(at, 0) == at  # a foot at rest is where it is


def _rod_cone_ratio(angle: float) -> float:
    """|lambda_x| / lambda_z of a uniform rod pivoting from rest about its end at ``angle`` from
    horizontal: lambda_x = (3/4) m g sin cos, lambda_z = m g (1 - (3/4) cos^2)."""
    return 3 * np.sin(angle) * np.cos(angle) / (1 + 3 * np.sin(angle) ** 2)


@pytest.mark.parametrize(
    ("degrees", "sticks"),
    [(10.0, True), (45.0, False)],
)
def test_a_rod_at_rest_exactly_on_the_cone_boundary_takes_the_filippov_solution(
    rod, degrees, sticks
):
    """mu equal to the closed-form force ratio puts the resting tip on the cone boundary with
    zero slip acceleration: strictly, neither stick (inside the cone) nor slip (moving off)
    holds, and this was ``contact_inconsistent``. The two are the same motion there, and the
    limit is the one that stays consistent as the rod falls: at 10 deg the ratio falls with the
    angle (d ratio / d angle > 0), so the tip sticks; at 45 deg it rises, so the tip slides."""
    angle = np.radians(degrees)
    sim = HybridSimulator(rod, friction=_rod_cone_ratio(angle))
    q, _ = _rod_state(rod, angle)
    sim.reset(q, np.zeros(3), "tip")
    assert sim.fault is None
    sim.advance(0.05)
    assert sim.fault is None
    tip_speed = rod.evaluate(sim.q, sim.qd).feet["tip"].velocity[0]
    if sticks:
        assert sim.domain is Domain.STICK and abs(tip_speed) < 1e-9
        force_x, force_z = sim.observe().contact_force
        assert abs(force_x) < _rod_cone_ratio(angle) * force_z  # inside the cone once moving
    else:
        assert sim.domain.kind == "slip" and abs(tip_speed) > 1e-4  # (from zero acceleration)
