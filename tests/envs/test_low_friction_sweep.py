"""On ice the reference controllers meet double support: no Painleve fault where none can be."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest

from slippery_biped_env.envs import ENV_ID
from slippery_biped_env.envs.task import FALL_REASONS
from slippery_biped_env.hybrid import FAULT_REASONS

#: v0 on purpose: the continuous-time reference on ice, whose double-support faults this guards;
#: the newer versions have their own tests.
pytestmark = pytest.mark.filterwarnings("ignore:.*SlipperyBiped-v0 is out of date")

#: mu_P = W_zz / |W_zx| >= 0.39 at every state these episodes visit (W = J D^-1 J^T of either
#: foot), so a Painleve paradox is impossible at mu <= 0.2.
FRICTIONS = (0.03, 0.05, 0.08, 0.1, 0.15, 0.2)


@pytest.mark.slow
def test_reference_episodes_on_ice_end_in_no_painleve_fault():
    reasons = []
    for gait, controller in itertools.product(("sticky-0.30", "slippery-0.30"), ("pd", "io")):
        for mu, seed in itertools.product(FRICTIONS, (100, 101)):
            env = gym.make(
                ENV_ID, gait=gait, reference_controller=controller, friction=mu
            ).unwrapped
            env.reset(seed=seed)
            for _ in range(3000):
                _, _, terminated, _, info = env.step(np.zeros(4))
                if terminated:
                    reasons.append(info["termination_reason"])
                    break
            env.close()
    assert "painleve" not in reasons
    assert set(reasons) <= set(FAULT_REASONS) | set(FALL_REASONS)
