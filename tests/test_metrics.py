"""MCOT+ and positive power: the paper's definitions on cases with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from slippery_biped_env.metrics import mcot_plus, positive_power


def test_positive_power_counts_only_positive_joint_power():
    torque = np.array([[2.0, -3.0, 1.0, 0.0], [1.0, 1.0, 1.0, 1.0]])
    velocity = np.array([[1.0, 1.0, -1.0, 5.0], [-1.0, -1.0, -1.0, -1.0]])
    np.testing.assert_allclose(positive_power(torque, velocity), [2.0, 0.0])


def test_mcot_plus_is_work_over_weight_times_distance():
    assert mcot_plus(21.0, 21.0, 10.0, 0.5) == pytest.approx(0.2)
    assert mcot_plus(5.0, 21.0, 9.81, 0.0) == 0.0  # nothing walked yet: no NaN, no infinity
