"""A warm start from the library: the same optimum as the cold start, in fewer iterations."""

from __future__ import annotations

import numpy as np
import pytest

from slippery_biped_env.gait import GaitProblem, load_gait, shipped_gaits, solve_gait
from slippery_biped_env.gait.guess import guess_from_gait, nearest_gait


@pytest.fixture(scope="module")
def problem(sticky_problem) -> GaitProblem:
    return sticky_problem


def test_the_guess_is_the_orbit_on_the_new_mesh(problem):
    """A gait's own orbit, resampled onto its own mesh, is the orbit: node for node."""
    gait = load_gait("sticky-0.30")
    guess = guess_from_gait(gait, problem)
    (orbit,) = gait.orbit
    np.testing.assert_allclose(guess["q"][0], orbit.q.T, atol=1e-12)
    np.testing.assert_allclose(guess["force"][0], orbit.force.T, atol=1e-12)
    assert guess["durations"] == [pytest.approx(gait.step_duration_s)]
    coarse = GaitProblem.sticky(0.30, intervals=8)
    assert guess_from_gait(gait, coarse)["u"][0].shape == (4, 17)  # any mesh


def test_a_gait_of_other_phases_is_refused(problem):
    with pytest.raises(ValueError, match="same robot and phases"):
        guess_from_gait(load_gait("slippery-0.30"), problem)


def test_the_nearest_gait_has_the_phases_then_the_speed(problem):
    library = [load_gait(name) for name in shipped_gaits()]
    others = [g for g in library if g.name != "sticky-0.30"]
    assert nearest_gait(problem, library).name == "sticky-0.30"
    assert nearest_gait(problem, others).name == "sticky-0.26"
    with pytest.raises(ValueError, match="no gait with the phases"):
        nearest_gait(problem, [g for g in library if g.family == "slippery"])


def test_a_warm_start_from_a_neighbour_reaches_the_cold_optimum_sooner(
    amber, problem, cold_sticky_gait
):
    """From sticky-0.26 to sticky-0.30: the cold start's optimum, in fewer iterations."""
    cold = cold_sticky_gait
    warm = solve_gait(problem, biped=amber, verbose=False, warm_start=load_gait("sticky-0.26"))
    assert warm.solver["return_status"] == "Solve_Succeeded"
    assert warm.solver["warm_start"] == "sticky-0.26"
    assert warm.solver["iterations"] < cold.solver["iterations"]
    assert warm.cost == pytest.approx(cold.cost, rel=1e-6)
    np.testing.assert_allclose(warm.alpha, cold.alpha, atol=1e-4)
