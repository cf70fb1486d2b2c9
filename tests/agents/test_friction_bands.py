"""FrictionBands: the low-friction edge held at a fixed share of the training episodes."""

from __future__ import annotations

from collections import Counter

import gymnasium as gym
import numpy as np
import pytest

from agents.envs import FrictionBands
from slippery_biped_env.envs import LATEST_ENV_ID

BANDS = ((0.05, 0.1, 0.5), (0.1, 0.3, 0.3), (0.3, 1.0, 0.2))


@pytest.fixture(scope="module")
def env():
    made = FrictionBands(gym.make(LATEST_ENV_ID, friction=(0.05, 1.0)), BANDS)
    yield made
    made.close()


def test_each_band_gets_its_share_and_mu_lies_in_it(env):
    counts = Counter()
    env.reset(seed=0)
    for _ in range(200):
        _, info = env.reset()
        band = info["friction_band"]
        low, high, _ = BANDS[band]
        assert low <= info["mu"] <= high
        counts[band] += 1
    for band, (_, _, share) in enumerate(BANDS):
        assert abs(counts[band] / 200 - share) < 0.1  # (binomial sd at most 0.035)


def test_a_seed_gives_the_same_draw_and_an_explicit_friction_wins(env):
    first = env.reset(seed=5)[1]["mu"]
    assert env.reset(seed=5)[1]["mu"] == first
    _, info = env.reset(options={"friction": 0.42})
    assert info["mu"] == 0.42
    _, _, _, _, info = env.step(np.zeros(4))
    assert "friction_band" in info


@pytest.mark.parametrize(
    ("bands", "match"),
    [
        ((), "at least one"),
        (((0.1, 0.05, 1.0),), "0 < low < high"),
        (((0.05, 0.1, 0.5),), "sum to 1"),
        (((0.05, 0.1, -1.0), (0.1, 1.0, 2.0)), "positive"),
        (((0.05, 0.1),), "low, high, share"),
    ],
)
def test_bad_bands_are_named(bands, match):
    with pytest.raises(ValueError, match=match):
        FrictionBands(gym.make(LATEST_ENV_ID), bands)
