"""FrictionBands: the low-friction edge held at a fixed share of the training episodes."""

from __future__ import annotations

from collections import Counter

import gymnasium as gym
import numpy as np
import pytest

from slippery_biped_env.agents.envs import FrictionBands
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


def test_ten_thousand_draws_give_the_stated_shares_log_uniformly_inside_each_band(env):
    """The bands' shares within 5 binomial standard deviations (at most 0.025 here), every mu
    inside its band, and log mu uniform there: its mean at the band's log midpoint, within 5
    standard errors."""
    draws = 10_000
    env.reset(seed=1)
    bands, mus = np.array([env.draw() for _ in range(draws)]).T
    for index, (low, high, share) in enumerate(BANDS):
        inside = mus[bands == index]
        assert abs(inside.size / draws - share) <= 5 * np.sqrt(share * (1 - share) / draws)
        assert ((low <= inside) & (inside <= high)).all()
        fraction = (np.log(inside) - np.log(low)) / (np.log(high) - np.log(low))
        assert abs(fraction.mean() - 0.5) <= 5 * np.sqrt(1 / 12 / inside.size)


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


def test_training_envs_draw_from_the_bands_and_summarise_the_band():
    """train.py's --friction-bands reaches every env of the vector (make_vec_env), and each
    finished episode's summary names its band for the TensorBoard shares."""
    from slippery_biped_env.agents.envs import SUMMARY_KEY, make_vec_env

    kwargs = {"friction": [0.05, 1.0], "max_episode_steps": 20}  # (episodes of 0.2 s)
    venv = make_vec_env(LATEST_ENV_ID, kwargs, 2, friction_bands=BANDS)
    venv.seed(3)
    venv.reset()
    summaries = []
    for _ in range(60):
        *_, infos = venv.step(np.zeros((2, 4)))
        summaries += [info[SUMMARY_KEY] for info in infos if SUMMARY_KEY in info]
    venv.close()
    assert len(summaries) >= 4
    for summary in summaries:
        low, high, _ = BANDS[summary["friction_band"]]
        assert low <= summary["mu"] <= high and summary["friction_band_count"] == 3
