"""The reference policy: SB3's predict, a zero residual, the env's reference controller alone."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from slippery_biped_env.agents import ReferencePolicy
from slippery_biped_env.envs import LATEST_ENV_ID


def test_predict_gives_zeros_for_one_observation_and_for_a_batch():
    policy = ReferencePolicy()
    action, state = policy.predict(np.ones(15))
    assert action.shape == (4,) and action.dtype == np.float32 and not action.any()
    assert state is None
    actions, state = policy.predict(np.ones((3, 16)), state="kept", episode_start=np.ones(3))
    assert actions.shape == (3, 4) and not actions.any() and state == "kept"
    with pytest.raises(ValueError, match="observation must be"):
        policy.predict(np.ones((2, 3, 15)))
    with pytest.raises(ValueError, match="action_dim"):
        ReferencePolicy(0)


def test_in_the_env_its_torque_is_the_reference_controllers():
    env = gym.make(LATEST_ENV_ID, friction=0.5)
    policy = ReferencePolicy()
    observation, _ = env.reset(seed=1)
    for _ in range(50):
        action, _ = policy.predict(observation)
        observation, _, terminated, _, info = env.step(action)
        np.testing.assert_allclose(info["torque"], info["reference_torque"])
        assert not terminated
    env.close()
