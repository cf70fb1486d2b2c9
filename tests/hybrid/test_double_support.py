"""Double support: both feet on the ground, two-contact impacts, grazing touchdowns."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.optimize import brentq, minimize

from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.hybrid import Domain, FootMode, HybridSimulator, JointPD, PassiveController
from slippery_biped_env.hybrid.decisions import choose_impact, is_grazing
from slippery_biped_env.hybrid.foot_contacts import FAR
from tests.hybrid.scenarios import energy_balance_error, run


def _double_stance(amber: BipedDynamics, sk: float = 0.15, sh: float = -0.25, pitch: float = 0.0):
    """(q, stance-order joints) with both feet at the same height, the left foot at x = 0."""
    labelling = amber.labellings["left"]

    def state(nsh: float) -> np.ndarray:
        return labelling.to_mujoco(np.array([0.0, 0.0, pitch, sk, sh, nsh, sk]))

    def height_gap(nsh: float) -> float:
        feet = amber.evaluate(state(nsh), np.zeros(amber.n)).feet
        return float(feet["right"].position[1] - feet["left"].position[1])

    nsh = brentq(height_gap, 0.0, 1.0)
    q = state(nsh)
    q[:2] -= amber.evaluate(q, np.zeros(amber.n)).feet["left"].position
    return q, np.array([sk, sh, nsh, sk])


def test_a_symmetric_double_stance_at_rest_on_dry_ground_stays_at_rest(amber):
    """Torques that balance gravity with both feet down: the robot must not move at all."""
    q, _ = _double_stance(amber)
    terms = amber.evaluate(q, np.zeros(amber.n))
    stack = np.vstack([terms.feet["left"].jacobian, terms.feet["right"].jacobian])
    actuation = amber.tree.actuation
    unknowns = np.linalg.lstsq(np.hstack([actuation, stack.T]), terms.bias, rcond=None)[0]
    torque_mujoco, forces = unknowns[:4], unknowns[4:].reshape(2, 2)
    assert np.all(forces[:, 1] > 0) and np.all(np.abs(forces[:, 0]) < forces[:, 1])
    labelling = amber.labellings["left"]
    held = np.zeros(4)
    held[:] = torque_mujoco[labelling.actuator_order]
    sim = HybridSimulator(amber, PassiveController(), friction=1.0)
    sim.reset(q, np.zeros(amber.n), "left")
    assert sim.domain is Domain.DOUBLE
    assert sim.foot_modes == (FootMode.STICK, FootMode.STICK)
    np.testing.assert_allclose(sim.observe(held).contact_forces, forces, rtol=1e-8, atol=1e-8)
    events = run(sim, 1.0, held_input=held)
    assert events == [] and sim.fault is None
    np.testing.assert_allclose(sim.qd, 0.0, atol=1e-9)
    np.testing.assert_allclose(sim.q, q, atol=1e-9)


def test_one_foot_sticks_while_the_other_slips_and_then_stops(amber):
    """Double stance, the right foot sliding forward: it slips until friction stops it."""
    q, joints = _double_stance(amber)
    terms = amber.evaluate(q, np.zeros(amber.n))
    left, right = terms.feet["left"].jacobian, terms.feet["right"].jacobian
    constraints = np.vstack([left, right[1:], right[:1]])
    qd = np.linalg.lstsq(constraints, np.array([0, 0, 0, 0.15]), rcond=None)[0]
    sim = HybridSimulator(amber, JointPD(joints, kp=300, kd=30), friction=0.6)
    sim.reset(q, qd, "left")
    assert sim.domain is Domain.DOUBLE
    assert sim.foot_modes == (FootMode.STICK, FootMode.SLIP_FORWARD)
    force_x, force_z = sim.observe().contact_forces[1]
    assert force_x == pytest.approx(-0.6 * force_z, rel=1e-9)  # on the cone while slipping
    initial = sum(sim.energy())
    events = run(sim, 0.3)
    assert sim.fault is None
    edges = [e.edge for e in events]
    assert "d0s->d00" in edges
    stop = events[edges.index("d0s->d00")]
    velocity = amber.evaluate(stop.q_after, stop.qd_after).feet["right"].velocity
    np.testing.assert_allclose(velocity, 0.0, atol=1e-12)
    assert abs(energy_balance_error(sim, initial)) < 1e-6
    assert sim.totals["friction_work"] > 0


def test_amber_dropped_onto_both_feet_on_ice_slides_without_a_fault(amber):
    """Falling 1 cm onto ice, motors off: both feet land at once (a two-contact impact), then
    skate apart. (Motors off, because a posture held in stance order changes its torques when
    the legs are relabelled at a lift-off, which can chatter in a way no contact law removes.)"""
    q, _ = _double_stance(amber)
    q[1] += 0.01
    sim = HybridSimulator(amber, PassiveController(), friction=0.05, record=True)
    sim.reset(q, np.zeros(amber.n), "left", flight=True)
    initial = sum(sim.energy())
    events = []
    max_cone_gap = 0.0
    while sim.time < 0.3 - 1e-12 and sim.fault is None:
        events += sim.advance(0.01).events
        if sim.domain is Domain.DOUBLE:
            for mode, (force_x, force_z) in zip(
                sim.foot_modes, sim.observe().contact_forces, strict=True
            ):
                assert force_z > 0
                if mode is FootMode.STICK:
                    assert abs(force_x) <= 0.05 * force_z
                else:  # Coulomb's law with equality while slipping
                    max_cone_gap = max(
                        max_cone_gap, abs(force_x + mode.slip_direction * 0.05 * force_z)
                    )
    assert sim.fault is None, sim.fault
    edges = [e.edge for e in events]
    assert any(e.startswith("I:") and "->d" in e for e in edges), edges
    assert Domain.DOUBLE in sim.trajectory().domain
    assert max_cone_gap < 1e-9
    assert abs(energy_balance_error(sim, initial)) < 1e-6
    for event in events:
        if event.is_impact:
            assert event.kinetic_energy_after <= event.kinetic_energy_before + 1e-12


def _random_touchdown(amber: BipedDynamics, rng: np.random.Generator):
    """A state with the left foot on the ground at rest and the right foot landing."""
    q, _ = _double_stance(amber, sk=rng.uniform(0.1, 0.2), sh=rng.uniform(-0.3, -0.2))
    terms = amber.evaluate(q, np.zeros(amber.n))
    left, right = terms.feet["left"].jacobian, terms.feet["right"].jacobian
    velocity = rng.normal(size=amber.n)
    null = np.linalg.svd(left)[2][2:].T  # the left foot stays at rest
    qd = null @ np.linalg.lstsq(right @ null, [rng.uniform(-0.3, 0.3), -0.3], rcond=None)[0]
    qd += (
        null
        @ (np.eye(null.shape[1]) - np.linalg.pinv(right @ null) @ (right @ null))
        @ (null.T @ velocity * 0.2)
    )
    return terms, left, right, qd


@pytest.mark.parametrize("seed", range(6))
def test_two_contact_impact_satisfies_complementarity_and_loses_energy(amber, seed):
    """The chosen impact satisfies the impact KKT conditions foot by foot."""
    rng = np.random.default_rng(seed)
    terms, left, right, qd = _random_touchdown(amber, rng)
    mu = (0.3, 0.3)
    outcome = choose_impact(terms.mass_matrix, (right, left), qd, mu, other_on_ground=True)
    assert not hasattr(outcome, "reason"), outcome
    impulses, qd_plus = outcome.impulses, outcome.qd_plus
    mass = terms.mass_matrix
    # Momentum: D (qd+ - qd-) = J_landing^T Lambda_landing + J_other^T Lambda_other
    np.testing.assert_allclose(
        mass @ (qd_plus - qd), right.T @ impulses[0] + left.T @ impulses[1], atol=1e-10
    )
    for jacobian, (impulse_x, impulse_z), mode in zip(
        (right, left), impulses, outcome.modes, strict=True
    ):
        velocity_x, velocity_z = jacobian @ qd_plus
        assert impulse_z >= -1e-12 and velocity_z >= -1e-10
        assert abs(impulse_z * velocity_z) < 1e-10  # complementarity
        assert abs(impulse_x) <= mu[0] * impulse_z + 1e-12
        if mode is FootMode.STICK:
            assert abs(velocity_x) < 1e-10
        elif mode is not FootMode.FLIGHT:
            assert impulse_x == pytest.approx(-mode.slip_direction * mu[0] * impulse_z)
            assert mode.slip_direction * velocity_x > 0
    assert qd_plus @ mass @ qd_plus <= qd @ mass @ qd + 1e-12


@pytest.mark.parametrize("seed", range(4))
def test_nearly_frictionless_two_contact_impact_matches_the_least_action_solve(amber, seed):
    """With mu -> 0 the impact is Moreau's: qd+ minimises the kinetic metric distance to qd-
    subject to no foot moving into the ground, a problem solved here by SLSQP."""
    rng = np.random.default_rng(100 + seed)
    terms, left, right, qd = _random_touchdown(amber, rng)
    mu = (1e-9, 1e-9)
    outcome = choose_impact(terms.mass_matrix, (right, left), qd, mu, other_on_ground=True)
    mass = terms.mass_matrix
    normals = np.vstack([right[1], left[1]])
    solved = minimize(
        lambda v: 0.5 * (v - qd) @ mass @ (v - qd),
        qd,
        jac=lambda v: mass @ (v - qd),
        constraints=[{"type": "ineq", "fun": lambda v: normals @ v, "jac": lambda v: normals}],
        method="SLSQP",
        options={"ftol": 1e-15, "maxiter": 500},
    )
    assert solved.success
    np.testing.assert_allclose(outcome.qd_plus, solved.x, atol=1e-6)


def test_a_grazing_foot_is_not_an_impact():
    assert is_grazing(0.0) and is_grazing(9e-4)
    assert not is_grazing(-1e-3)


def test_a_state_saved_with_domains_for_modes_restores_as_foot_modes(amber):
    """States pickled before the feet's modes had a type of their own hold Domains of the same
    names: restored, the simulator goes on with FootModes, the same simulation (here in double
    support, where the modes are the simulator's state: one foot slides until it stops)."""
    q, joints = _double_stance(amber)
    terms = amber.evaluate(q, np.zeros(amber.n))
    left, right = terms.feet["left"].jacobian, terms.feet["right"].jacobian
    qd = np.linalg.lstsq(
        np.vstack([left, right[1:], right[:1]]), np.array([0, 0, 0, 0.15]), rcond=None
    )[0]
    sim = HybridSimulator(amber, JointPD(joints, kp=300, kd=30), friction=0.6)
    sim.reset(q, qd, "left")
    state = sim.get_state()
    old = dataclasses.replace(state, modes=tuple(Domain(m.value) for m in state.modes))
    ahead = [event.edge for event in run(sim, 0.3)]
    q_ahead = sim.q
    sim.set_state(old)
    assert sim.foot_modes == (FootMode.STICK, FootMode.SLIP_FORWARD)
    assert [event.edge for event in run(sim, 0.3)] == ahead and "d0s->d00" in ahead
    assert (sim.q == q_ahead).all()


def test_a_contact_decision_that_loads_only_the_modes_solves_each_candidate_afresh(amber):
    """A contact decision loads the state, the held input and mu once, then each candidate's
    modes (``CompiledBindings.load_modes``): every pair of modes, in any order, gives what the
    double-support function gives with all its inputs written out for that pair, to the last
    bit (which feet touch, which stick, their slip directions, their boundaries)."""
    q, _ = _double_stance(amber)
    sim = HybridSimulator(amber, PassiveController(), friction=0.3)
    sim.reset(q, np.zeros(amber.n), "left")
    assert sim.domain is Domain.DOUBLE
    motion, bindings = sim._motion, sim._bindings
    rng = np.random.default_rng(2)
    motion.x[amber.n : 2 * amber.n] = rng.normal(0.0, 0.3, amber.n)
    motion.held = rng.uniform(-5.0, 5.0, 4)
    observe = bindings.of(motion, Domain.DOUBLE).observe

    def written_out(modes) -> dict[str, np.ndarray]:
        current = modes == motion.contacts.modes
        return {
            "x": motion.x,
            "v": motion.held,
            "mu": motion.contacts.mu,
            "contact": np.array([mode is not FootMode.FLIGHT for mode in modes], dtype=float),
            "stick": np.array([mode is FootMode.STICK for mode in modes], dtype=float),
            "sigma": np.array([mode.slip_direction for mode in modes], dtype=float),
            "p": np.zeros(0),
            "x_b": motion.contacts.boundaries.copy()
            if current
            else np.array([mode.slip_direction * FAR for mode in modes]),
        }

    pairs = [(first, second) for first in FootMode for second in FootMode]
    rng.shuffle(pairs)
    bindings.load(observe, motion, motion.x, 0.0, Domain.DOUBLE, motion.held)
    reference = observe.function
    for modes in pairs:
        bindings.load_modes(observe, motion, modes)
        observe.evaluate()
        inputs = written_out(modes)
        want = reference.call([inputs[name] for name in reference.name_in()])
        for got, expected in zip(observe.outputs, want, strict=True):
            np.testing.assert_array_equal(got, np.asarray(expected).ravel(order="F"))
