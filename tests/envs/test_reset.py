"""Resets under domain randomisation: every draw of the start noise gives a consistent start."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import slippery_biped_env  # noqa: F401  (registers the env)
from slippery_biped_env.envs import LATEST_ENV_ID


@pytest.mark.parametrize("noise", [0.05, 0.1])
def test_a_hundred_noisy_resets_never_raise(noise):
    env = gym.make(LATEST_ENV_ID, reset_noise_scale=noise)
    starts = []
    for seed in range(100):
        observation, info = env.reset(seed=seed)
        assert env.observation_space.contains(observation)
        assert info["events"][0]["edge"].startswith("I:")  # it starts with its touchdown
        starts.append(observation)
    assert len({tuple(np.round(o, 9)) for o in starts}) == 100  # every start its own
    env.close()


@pytest.mark.parametrize("distribution", ["uniform", "log-uniform"])
def test_friction_distribution_puts_its_share_of_episodes_below_the_geometric_mean(distribution):
    """Log-uniform draws put half the episodes below sqrt(low high); uniform ones put fewer (for
    [0.05, 1]: (0.224 - 0.05) / 0.95 = 18 %). 400 draws separate the two by over 8 sigma."""
    env = gym.make(LATEST_ENV_ID, friction=(0.05, 1.0), friction_distribution=distribution)
    unwrapped = env.unwrapped
    unwrapped.reset(seed=0)
    draws = np.array([unwrapped._draw_friction(0.05, 1.0) for _ in range(400)])
    assert ((draws >= 0.05) & (draws <= 1.0)).all()
    share_below = float((draws < np.sqrt(0.05)).mean())
    expected = 0.5 if distribution == "log-uniform" else (np.sqrt(0.05) - 0.05) / 0.95
    assert abs(share_below - expected) < 0.075  # 3 sigma of a binomial share at n = 400
    _, info = env.reset(seed=3)
    assert 0.05 <= info["mu"] <= 1.0
    env.close()


def test_an_unknown_friction_distribution_is_refused_by_name():
    with pytest.raises(ValueError, match="friction_distribution must be 'uniform' or 'log-unif"):
        gym.make(LATEST_ENV_ID, friction_distribution="normal")
