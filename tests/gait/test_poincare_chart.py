"""The Poincare chart's pre-impact states: the swing foot is put on the ground by a solve that
cannot fail on round-off, and a chart point without such a state is named as one."""

from __future__ import annotations

import numpy as np
import pytest

from slippery_biped_env.control import OutputPD
from slippery_biped_env.gait import PoincareMap, load_gait
from slippery_biped_env.gait.poincare import NoConsistentStart, ReturnMapFailed
from slippery_biped_env.hybrid import HybridSimulator


@pytest.fixture(scope="module")
def chart(amber):
    gait = load_gait("slippery-0.30")
    simulator = HybridSimulator(amber, OutputPD(*gait.controller_gait(), 600.0, 40.0))
    return PoincareMap(simulator), gait


def test_perturbed_points_give_touchdown_states_or_say_there_is_none(amber, chart):
    poincare, gait = chart
    nominal = poincare.chart(*gait.pre_impact, gait.stance_leg)
    rng = np.random.default_rng(0)
    solved = unreachable = 0
    for scale in (0.01, 0.05, 0.1, 0.3):
        for _ in range(25):
            poincare.search_near(gait.pre_impact[0])
            try:
                q, qd = poincare.state(nominal + rng.uniform(-1.0, 1.0, nominal.size) * scale)
            except NoConsistentStart as error:
                assert "cannot reach the ground" in str(error)
                unreachable += 1
                continue
            solved += 1
            feet = amber.evaluate(q, qd).feet
            stance, swing = poincare.labelling.stance_leg, poincare.labelling.swing_leg
            assert abs(feet[swing].position[1]) <= 1e-12  # on the ground, to round-off
            if scale <= 0.1:  # beyond, the stance leg may lean past the landing foot
                assert feet[swing].position[0] > feet[stance].position[0]  # in front
            np.testing.assert_allclose(feet[stance].position, 0.0, atol=1e-12)
            np.testing.assert_allclose(feet[stance].velocity, 0.0, atol=1e-12)
    assert solved > 50 and unreachable > 0  # both outcomes were exercised


def test_the_nominal_point_is_the_gait_s_own_pre_impact_state(chart):
    poincare, gait = chart
    poincare.search_near(gait.pre_impact[0])
    q, qd = poincare.state(poincare.chart(*gait.pre_impact, gait.stance_leg))
    np.testing.assert_allclose(q[2:], gait.pre_impact[0][2:], atol=1e-5)
    np.testing.assert_allclose(qd[2:], gait.pre_impact[1][2:], atol=1e-12)


def test_a_swing_leg_too_short_to_reach_the_ground_is_no_start(chart):
    poincare, gait = chart
    point = poincare.chart(*gait.pre_impact, gait.stance_leg)
    point[3] = 2.5  # swing knee folded: the foot's circle stays above the ground
    with pytest.raises(NoConsistentStart, match="cannot reach the ground"):
        poincare.state(point)


class _ToyMap(PoincareMap):
    """P(x) = x / 2 + x^2 on |x| < 1 (a step from elsewhere fails, as from a chart point that is
    no touchdown state). Its fixed point 0 attracts; from x = 0.24, where P - x is nearly flat,
    Newton's full step lands at -2.9, outside."""

    def __init__(self):  # (no simulator: only the fixed-point search is exercised)
        pass

    def step(self, point, *, sample_forces=False):
        if np.max(np.abs(point)) >= 1.0:
            raise ReturnMapFailed("the chart point is no touchdown state")
        return 0.5 * point + point**2, {}

    def jacobian(self, point, step=1e-6):
        return np.array([[0.5 + 2.0 * point[0]]])


def test_newton_steps_are_halved_while_they_leave_the_touchdown_states():
    toy = _ToyMap()
    with pytest.raises(ReturnMapFailed):
        toy._newton(np.array([0.24]), 1e-12, 12)
    point, jacobian, _ = toy._newton(np.array([0.24]), 1e-12, 12, backtrack=True)
    assert abs(point[0]) < 1e-12 and jacobian[0, 0] == pytest.approx(0.5)


def test_settling_walks_the_map_towards_its_orbit_and_says_why_it_cannot():
    toy = _ToyMap()
    assert abs(toy._settle(np.array([0.3]), 40, ReturnMapFailed("newton"))[0]) < 1e-5
    with pytest.raises(ReturnMapFailed, match="walking on from it failed too"):
        toy._settle(np.array([1.5]), 40, ReturnMapFailed("newton"))
