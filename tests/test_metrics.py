"""MCOT+ and positive power: the paper's definitions on cases with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from slippery_biped_env.metrics import mcot_plus, positive_power, walks


def test_positive_power_counts_only_positive_joint_power():
    torque = np.array([[2.0, -3.0, 1.0, 0.0], [1.0, 1.0, 1.0, 1.0]])
    velocity = np.array([[1.0, 1.0, -1.0, 5.0], [-1.0, -1.0, -1.0, -1.0]])
    np.testing.assert_allclose(positive_power(torque, velocity), [2.0, 0.0])


def test_mcot_plus_is_work_over_weight_times_distance():
    assert mcot_plus(21.0, 21.0, 10.0, 0.5) == pytest.approx(0.2)


@pytest.mark.parametrize("distance_m", [0.0, -0.2, float("nan")])
def test_mcot_plus_is_nan_without_forward_progress(distance_m):
    """Marching in place or backwards costs energy for nothing: undefined, never a perfect 0."""
    assert np.isnan(mcot_plus(5.0, 21.0, 9.81, distance_m))


def test_walking_needs_survival_and_half_the_nominal_speed():
    assert walks(True, 0.15, 0.30)
    assert not walks(True, 0.149, 0.30)  # survived but too slow
    assert not walks(True, -0.009, 0.30)  # marching in place, drifting back
    assert not walks(False, 0.40, 0.30)  # fast, but fell
    assert not walks(True, float("nan"), 0.30)
