"""Resets under domain randomisation: every draw of the start noise gives a consistent start."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import slippery_biped_env  # noqa: F401  (registers the env)


@pytest.mark.parametrize("noise", [0.05, 0.1])
def test_a_hundred_noisy_resets_never_raise(noise):
    env = gym.make("SlipperyBiped-v0", reset_noise_scale=noise)
    starts = []
    for seed in range(100):
        observation, info = env.reset(seed=seed)
        assert env.observation_space.contains(observation)
        assert info["events"][0]["edge"].startswith("I:")  # it starts with its touchdown
        starts.append(observation)
    assert len({tuple(np.round(o, 9)) for o in starts}) == 100  # every start its own
    env.close()
