"""Simulators for the hybrid tests, built once per session (compiling takes seconds)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.hybrid import HybridSimulator, JointPD
from tests.hybrid.scenarios import POSTURE


@pytest.fixture(scope="session")
def make_pd_simulator(amber: BipedDynamics) -> Callable[..., HybridSimulator]:
    """AMBER-3M with a posture-holding PD controller; keyword arguments go to the simulator."""

    def make(
        kp: float = 300.0, kd: float = 30.0, targets: np.ndarray = POSTURE, **kwargs
    ) -> HybridSimulator:
        return HybridSimulator(amber, JointPD(targets, kp=kp, kd=kd), **kwargs)

    return make
