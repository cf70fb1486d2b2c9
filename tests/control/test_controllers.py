"""The HZD controllers inside the hybrid simulator: exact IO linearisation, PD, parameters."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from slippery_biped_env.control import InputOutputLinearizing, OutputPD, VirtualConstraints
from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.gait import load_gait
from slippery_biped_env.hybrid import Domain, HybridSimulator
from slippery_biped_env.model import load_model

EPSILON = 20.0


@pytest.fixture(scope="module")
def gait():
    return load_gait("sticky-0.30")


@pytest.fixture(scope="module")
def outputs(amber, gait):
    """(y, y_dot, y_ddot) as a numeric function of (q, qd, qdd), left leg in stance."""
    s = amber.symbolic
    constraints = VirtualConstraints(s, amber.labellings["left"], gait.phase_variable)
    terms = constraints.outputs(ca.DM(gait.alpha), gait.p0, gait.p1)
    qdd = ca.SX.sym("qdd", amber.n)
    return ca.Function(
        "outputs",
        [s.q, s.qd, qdd],
        [terms.y, terms.jacobian @ s.qd, terms.jacobian @ qdd + terms.jacobian_dot_qd],
    )


def _perturbed_states(amber, gait, count: int, seed: int, slip_velocity: float = 0.0):
    """States near the orbit with the stance foot at the origin, at rest or sliding."""
    rng = np.random.default_rng(seed)
    phase = gait.orbit[0]
    left = amber.labellings["left"]
    for index in rng.integers(2, len(phase.time) - 2, count):
        q_s = left.to_stance(phase.q[index]) + np.r_[0, 0, rng.normal(0, 0.02, 5)]
        qd_s = left.to_stance(phase.qd[index]) + np.r_[0, 0, rng.normal(0, 0.1, 5)]
        q = left.to_mujoco(q_s)
        q[:2] -= amber.evaluate(q, np.zeros(7)).feet["left"].position
        qd = left.to_mujoco(qd_s)
        foot = amber.evaluate(q, qd).feet["left"]
        qd[:2] = np.linalg.solve(
            foot.jacobian[:, :2], [slip_velocity, 0] - foot.jacobian[:, 2:] @ qd[2:]
        )
        yield q, qd


@pytest.fixture(scope="module")
def unsaturated_amber():
    """AMBER-3M with motors that never saturate, so that linearisation is exact everywhere."""
    model = load_model("amber3m")
    model.actuator_ctrlrange[:] = [-1e5, 1e5]
    return BipedDynamics(model)


@pytest.mark.parametrize(
    ("mu", "slip_velocity", "domain"),
    [(1.0, 0.0, Domain.STICK), (0.15, 0.2, Domain.SLIP_FORWARD)],
)
def test_io_controller_imposes_the_linear_output_dynamics(
    unsaturated_amber, gait, outputs, mu, slip_velocity, domain
):
    """At states off the orbit, in stick and in slip, y_ddot + 2 eps y_dot + eps^2 y = 0."""
    alpha, p0, p1 = gait.controller_gait()
    controller = InputOutputLinearizing(alpha, p0, p1, epsilon=EPSILON)
    sim = HybridSimulator(unsaturated_amber, controller, friction=mu)
    checked = 0
    for q, qd in _perturbed_states(unsaturated_amber, gait, 12, 1, slip_velocity):
        sim.reset(q, qd, "left")
        assert sim.domain is domain and sim.fault is None
        observation = sim.observe()
        y, y_dot, y_ddot = (np.asarray(v).ravel() for v in outputs(q, qd, observation.qdd))
        scale = max(1.0, np.max(np.abs(EPSILON**2 * y)))
        residual = y_ddot + 2 * EPSILON * y_dot + EPSILON**2 * y
        np.testing.assert_allclose(residual, 0, atol=1e-8 * scale)
        assert np.max(np.abs(y)) > 1e-3  # off the orbit: the identity is not trivially 0
        checked += 1
    assert checked == 12


def test_pd_controller_is_minus_kp_y_minus_kd_ydot(amber, gait, outputs):
    alpha, p0, p1 = gait.controller_gait()
    kp, kd = 500.0, 30.0
    sim = HybridSimulator(amber, OutputPD(alpha, p0, p1, kp=kp, kd=kd), friction=1.0)
    for q, qd in _perturbed_states(amber, gait, 5, seed=2):
        sim.reset(q, qd, "left")
        y, y_dot, _ = (np.asarray(v).ravel() for v in outputs(q, qd, np.zeros(7)))
        expected = np.clip(-kp * y - kd * y_dot, -40, 40)
        np.testing.assert_allclose(sim.observe().torque, expected, rtol=1e-10, atol=1e-10)


def test_new_gait_or_gains_are_parameters_not_a_recompile(amber, gait):
    alpha, p0, p1 = gait.controller_gait()
    controller = OutputPD(alpha, p0, p1, kp=500.0, kd=30.0)
    other = load_gait("sticky-0.42")
    parameters = controller.parameters_for(*other.controller_gait())
    assert parameters.size == controller.parameter_count == 24
    np.testing.assert_array_equal(parameters[:20], other.alpha.ravel())
    np.testing.assert_array_equal(parameters[-2:], [500.0, 30.0])


def test_bad_controller_arguments_are_named(gait):
    alpha, p0, p1 = gait.controller_gait()
    with pytest.raises(ValueError, match=r"alpha must have shape \(4, 5\)"):
        OutputPD(alpha[:, :4], p0, p1)
    with pytest.raises(ValueError, match="p0 != p1"):
        OutputPD(alpha, 0.1, 0.1)
    with pytest.raises(ValueError, match="must be >= 0"):
        OutputPD(alpha, p0, p1, kp=-1.0)
    with pytest.raises(ValueError, match="unknown phase variable 'time'"):
        InputOutputLinearizing(alpha, p0, p1, phase="time")
