"""Episode summaries from the env's infos, and their averages in SB3's logger."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.logger import configure

from slippery_biped_env.agents.callbacks import WalkingMetricsCallback, mu_band
from slippery_biped_env.agents.envs import SUMMARY_KEY, EpisodeSummary, episode_outcome
from slippery_biped_env.envs import LATEST_ENV_ID
from slippery_biped_env.envs.task import FALL_REASONS
from slippery_biped_env.hybrid import FAULT_REASONS


def _run(env, steps: int):
    _, first = env.reset(seed=2)
    for _ in range(steps):
        _, _, terminated, truncated, info = env.step(np.zeros(4))
        if terminated or truncated:
            return first, info
        assert SUMMARY_KEY not in info  # only the last step has one
    raise AssertionError("the episode did not end")


def test_a_walked_episode_is_summarised_at_its_time_limit():
    env = EpisodeSummary(gym.make(LATEST_ENV_ID, friction=1.0, max_episode_steps=250))
    first, last = _run(env, 300)
    summary = last[SUMMARY_KEY]
    assert summary["outcome"] == "time_limit" and summary["termination_reason"] is None
    assert summary["duration_s"] == pytest.approx(2.5)
    assert summary["distance_m"] == pytest.approx(last["x_position"] - first["x_position"])
    assert summary["speed_mps"] == pytest.approx(summary["distance_m"] / 2.5)
    assert summary["walking"] is (summary["speed_mps"] >= 0.15)
    assert summary["walking"]  # the reference walks on dry ground
    assert summary["mcot_plus"] == last["mcot_plus"] > 0
    assert summary["steps_walked"] == last["steps_walked"] >= 3
    assert summary["slip_per_step_m"] == pytest.approx(last["slip_distance"] / last["steps_walked"])
    assert summary["mu"] == 1.0
    env.close()


def test_a_fall_is_summarised_with_its_reason():
    env = EpisodeSummary(gym.make(LATEST_ENV_ID, action_mode="torque", friction=1.0))
    _, last = _run(env, 500)  # no torque at all: it collapses
    summary = last[SUMMARY_KEY]
    assert summary["termination_reason"] == last["termination_reason"] is not None
    assert summary["outcome"] in ("fall", "fault") and not summary["walking"]
    env.close()


def test_outcomes_separate_falls_from_faults_and_the_time_limit():
    assert all(episode_outcome(reason) == "fall" for reason in FALL_REASONS)
    assert all(episode_outcome(reason) == "fault" for reason in FAULT_REASONS)
    assert episode_outcome("a_fault_added_later") == "fault"
    assert episode_outcome(None) == "time_limit"


def _summary(reason, speed=0.3, mcot=0.05, slip=0.01, mu=0.5):
    return {
        "mu": mu,
        "termination_reason": reason,
        "outcome": episode_outcome(reason),
        "walking": reason is None and speed >= 0.15,
        "duration_s": 30.0 if reason is None else 2.0,
        "speed_mps": speed,
        "mcot_plus": mcot,
        "steps_walked": 10,
        "slip_per_step_m": slip,
    }


def test_the_callback_averages_episodes_until_sb3_writes_its_logs():
    callback = WalkingMetricsCallback()
    logger = configure(None, [])
    callback.init_callback(_FakeModel(logger))
    callback.record_episode(_summary(None, speed=0.3, mcot=0.04))
    callback.record_episode(_summary("torso_pitch", speed=0.1, mcot=math.nan))
    callback.record_episode(_summary("painleve", speed=0.2, mcot=0.06))
    callback.record_episode(_summary(None, speed=0.4, mcot=0.05, slip=math.nan))
    values = logger.name_to_value
    assert values["walking/fall_rate"] == pytest.approx(0.25)
    assert values["walking/fault_rate"] == pytest.approx(0.25)
    assert values["walking/walk_rate"] == pytest.approx(0.5)
    assert values["walking/speed_mps"] == pytest.approx(0.25)
    assert values["walking/mcot_plus"] == pytest.approx(0.05)  # NaN (no progress) left out
    assert values["walking/slip_per_step_m"] == pytest.approx(0.01)
    assert values["termination/time_limit"] == pytest.approx(0.5)
    assert values["termination/torso_pitch"] == pytest.approx(0.25)
    assert values["termination_count/painleve"] == 1
    assert values["walking_by_mu/walk_rate_mu_0.30-"] == pytest.approx(0.5)
    logger.dump()  # SB3 writes and clears: the next window starts afresh, the counts go on
    callback.record_episode(_summary("painleve"))
    assert logger.name_to_value["termination/painleve"] == 1.0
    assert logger.name_to_value["termination/time_limit"] == 0.0
    assert logger.name_to_value["termination_count/painleve"] == 2
    assert logger.name_to_value["termination_count/time_limit"] == 2


def test_walking_is_also_split_by_the_episodes_friction():
    callback = WalkingMetricsCallback()
    logger = configure(None, [])
    callback.init_callback(_FakeModel(logger))
    callback.record_episode(_summary(None, speed=0.3, mu=0.08))
    callback.record_episode(_summary(None, speed=0.02, mu=0.09))
    callback.record_episode(_summary(None, speed=0.3, mu=0.12))
    callback.record_episode(_summary(None, speed=0.3, mu=1.0))
    values = logger.name_to_value
    assert values["walking_by_mu/walk_rate_mu_0.00-0.10"] == pytest.approx(0.5)
    assert values["walking_by_mu/speed_mps_mu_0.00-0.10"] == pytest.approx(0.16)
    assert values["walking_by_mu/walk_rate_mu_0.10-0.15"] == 1.0
    assert "walking_by_mu/walk_rate_mu_0.15-0.30" not in values  # no episode there
    assert mu_band(0.1) == "mu_0.10-0.15" and mu_band(0.3) == "mu_0.30-"


class _FakeModel:
    """What ``BaseCallback.init_callback`` reads from a model."""

    def __init__(self, logger):
        self.logger = logger

    def get_env(self):
        return None
