"""One cold-start gait optimisation, checked against the hybrid simulator and its own bounds."""

from __future__ import annotations

import numpy as np
import pytest

from slippery_biped_env.control import InputOutputLinearizing
from slippery_biped_env.gait import GaitProblem, load_gait, solve_gait
from slippery_biped_env.gait.library import shipped_problem
from slippery_biped_env.hybrid import HybridSimulator

TOLERANCE = 1e-6  # on the collocation nodes, IPOPT's feasibility


@pytest.fixture(scope="module")
def problem(sticky_problem) -> GaitProblem:
    return sticky_problem


@pytest.fixture(scope="module")
def gait(cold_sticky_gait):
    return cold_sticky_gait


def test_converges_from_a_cold_start(gait, problem):
    assert gait.solver["return_status"] == "Solve_Succeeded"
    assert gait.step_length_m / gait.step_duration_s == pytest.approx(problem.speed_mps, rel=1e-6)
    # Impact invariance: the first alpha column is the last with the legs swapped (to the
    # accuracy with which the collocated orbit keeps y = 0 up to its last node).
    np.testing.assert_allclose(gait.alpha[:, 0], gait.alpha[::-1, 4], atol=1e-5)


def test_resimulated_orbit_closes_after_one_step(amber, gait):
    alpha, p0, p1 = gait.controller_gait()
    controller = InputOutputLinearizing(alpha, p0, p1, epsilon=gait.epsilon)
    sim = HybridSimulator(amber, controller, friction=gait.design_mu, tolerance=1e-11)
    q0, qd0 = gait.post_impact
    sim.reset(q0, qd0, "left")
    impact = None
    while impact is None and sim.time < 2 * gait.step_duration_s:
        impact = next((e for e in sim.advance(0.01).events if e.is_impact), None)
    assert impact is not None and impact.edge == "I:0->0"
    assert impact.time == pytest.approx(gait.step_duration_s, abs=1e-3)
    right, left = amber.labellings["right"], amber.labellings["left"]
    after = np.concatenate([right.to_stance(impact.q_after)[1:], right.to_stance(impact.qd_after)])
    start = np.concatenate([left.to_stance(q0)[1:], left.to_stance(qd0)])
    assert np.max(np.abs(after - start)) < 1e-4


def test_solution_respects_every_bound(amber, gait, problem):
    limits = amber.torque_limits
    dofs = gait.analysis["actuator_dofs"]
    left = amber.labellings["left"]
    for phase in gait.orbit:
        assert np.all(phase.u >= limits[:, 0] - TOLERANCE) and np.all(
            phase.u <= limits[:, 1] + TOLERANCE
        )
        assert np.max(np.abs(phase.qd[:, dofs])) <= problem.joint_speed_limit_rps + TOLERANCE
        knees = [left.dof_order[3], left.dof_order[6]]
        assert np.min(phase.q[:, knees]) >= problem.min_knee_rad - TOLERANCE
        assert np.max(np.abs(phase.q[:, 2])) <= problem.max_pitch_rad + TOLERANCE
        force_x, force_z = phase.force.T
        assert np.min(force_z) >= problem.min_normal_force_n - TOLERANCE
        assert np.all(np.abs(force_x) <= problem.design_mu * force_z + TOLERANCE)
        swing = np.array([amber.evaluate(q, q * 0).feet["right"].position for q in phase.q])
        assert np.min(swing[1:-1, 1]) >= -TOLERANCE
        assert np.max(swing[:, 1]) >= problem.clearance_m - TOLERANCE
    impulse_x, impulse_z = gait.impulse
    assert impulse_z >= 0 and abs(impulse_x) <= problem.design_mu * impulse_z + TOLERANCE


@pytest.mark.slow
@pytest.mark.parametrize("name", ["slippery-0.30", "slippery-0.30-mu0.05", "sticky-0.42"])
def test_a_shipped_gait_resolves_cold_to_its_stored_optimum(amber, name):
    """The transcription and solver settings of today find the shipped gaits' optima again."""
    shipped = load_gait(name)
    problem = shipped_problem(shipped.family, shipped.speed_mps, shipped.design_mu)
    gait = solve_gait(problem, biped=amber, verbose=False)
    assert gait.cost == pytest.approx(shipped.cost, rel=1e-6)
    np.testing.assert_allclose(gait.alpha, shipped.alpha, atol=1e-4)
    assert gait.step_duration_s == pytest.approx(shipped.step_duration_s, rel=1e-5)
