"""The reward's terms: speed tracking around the nominal speed (v1), and v0 left as it was."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import slippery_biped_env  # noqa: F401  (registers the envs)
from slippery_biped_env.envs import ENV_ID, LATEST_ENV_ID, MAX_EPISODE_STEPS
from slippery_biped_env.envs.task import REWARD_KEYS, RewardWeights, SpeedWindow, WalkingTask

DT = 0.01


def _task(**weights) -> WalkingTask:
    return WalkingTask(nominal_speed_mps=0.3, weights=RewardWeights(**weights))


def test_the_speed_window_averages_the_last_second_and_starts_empty():
    window = SpeedWindow(DT)
    assert window.push(0.003) == pytest.approx(0.3)  # one period: its own speed
    assert window.push(0.001) == pytest.approx(0.2)  # two periods: their mean
    for _ in range(100):
        speed = window.push(0.005)
    assert speed == pytest.approx(0.5)  # the first two periods have left the 1 s window
    window.clear()
    assert window.push(-0.002) == pytest.approx(-0.2)


def test_speed_tracking_peaks_at_the_nominal_speed_and_falls_to_1_over_e_at_its_width():
    task = _task(speed_tracking=2.0, speed_tracking_width_mps=0.1)

    def tracking(speed: float, terminated: bool = False) -> float:
        terms = task.reward_terms(
            0.003, 0.0, DT, 300.0, average_speed_mps=speed, terminated=terminated
        )
        return terms["reward_speed_tracking"]

    assert tracking(0.3) == pytest.approx(2.0)
    assert tracking(0.4) == pytest.approx(2.0 / math.e)
    assert tracking(0.2) == pytest.approx(tracking(0.4))
    assert tracking(0.6) < 0.01 * tracking(0.3)  # running at twice the speed earns almost none
    assert tracking(0.3, terminated=True) == 0.0


def test_with_progress_weighted_zero_faster_no_longer_pays():
    task = _task(progress=0.0, speed_tracking=1.0)

    def reward(speed: float) -> float:
        terms = task.reward_terms(
            speed * DT, 1.0, DT, 300.0, average_speed_mps=speed, terminated=False
        )
        return sum(terms[key] for key in REWARD_KEYS)

    assert reward(0.3) > reward(0.45) > reward(0.6)
    v0 = _task()  # progress pays linearly for speed
    terms = v0.reward_terms(0.006, 1.0, DT, 300.0, average_speed_mps=0.6, terminated=False)
    assert terms["reward_progress"] == pytest.approx(2.0)
    assert terms["reward_speed_tracking"] == 0.0


@pytest.mark.filterwarnings("ignore:.*is out of date")  # (v0's weights, compared on purpose)
def test_v1_is_registered_with_speed_tracking_instead_of_progress():
    env = gym.make(LATEST_ENV_ID)
    assert env.spec.max_episode_steps == MAX_EPISODE_STEPS
    weights = env.unwrapped._task.weights
    assert (weights.progress, weights.speed_tracking, weights.survival, weights.energy) == (
        0.0,
        1.0,
        1.0,
        1.0,
    )
    env.close()
    v0 = gym.make(ENV_ID).unwrapped._task.weights
    assert (v0.progress, v0.speed_tracking) == (1.0, 0.0)


def _recorded_episode(env_id: str, steps: int, **kwargs):
    env = gym.make(env_id, friction=1.0, **kwargs)
    _, info = env.reset(seed=3)
    positions, rewards, infos = [info["x_position"]], [], []
    for _ in range(steps):
        _, reward, terminated, _, info = env.step(np.zeros(4))
        positions.append(info["x_position"])
        rewards.append(reward)
        infos.append(info)
        if terminated:
            break
    env.close()
    return np.array(positions), rewards, infos


def test_v1_speed_tracking_follows_the_hips_one_second_average_and_terms_sum_exactly():
    positions, rewards, infos = _recorded_episode(LATEST_ENV_ID, 250, speed_tracking_width=0.2)
    window = round(1.0 / DT)
    assert len(infos) == 250  # the reference walks on dry ground
    for step, (reward, info) in enumerate(zip(rewards, infos, strict=True), start=1):
        assert reward == sum(info[key] for key in REWARD_KEYS)
        assert info["reward_progress"] == 0.0
        first = max(0, step - window)
        average = (positions[step] - positions[first]) / ((step - first) * DT)
        expected = math.exp(-(((average - 0.3) / 0.2) ** 2))
        assert info["reward_speed_tracking"] == pytest.approx(expected, rel=1e-9, abs=1e-12)
    late = [info["reward_speed_tracking"] for info in infos[window:]]
    assert min(late) < max(late) < 1.0  # the reference walks faster than nominal on dry ground


@pytest.mark.filterwarnings("ignore:.*is out of date")  # (v0's reward, on purpose)
def test_v0_rewards_are_progress_survival_and_energy_as_before():
    positions, rewards, infos = _recorded_episode(ENV_ID, 120)
    for step, (reward, info) in enumerate(zip(rewards, infos, strict=True), start=1):
        assert info["reward_speed_tracking"] == 0.0
        assert reward == info["reward_progress"] + info["reward_survival"] + info["reward_energy"]
        dx = positions[step] - positions[step - 1]
        assert info["reward_progress"] == pytest.approx(dx / (0.3 * DT), rel=1e-9)


def test_a_fall_earns_neither_survival_nor_speed_tracking():
    limp = gym.make(LATEST_ENV_ID, action_mode="torque", friction=1.0)
    limp.reset(seed=0)
    for _ in range(500):
        _, reward, terminated, _, info = limp.step(np.zeros(4))
        if terminated:
            break
    assert terminated
    assert info["reward_survival"] == info["reward_speed_tracking"] == 0.0
    assert reward == info["reward_energy"]
    limp.close()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"speed_tracking_width": 0.0}, "speed_tracking_width"),
        ({"speed_tracking_width": float("inf")}, "speed_tracking_width"),
        ({"speed_tracking_reward_weight": float("nan")}, "speed_tracking_reward_weight"),
        ({"energy_cost_weight": float("inf")}, "energy_cost_weight"),
    ],
)
def test_bad_reward_arguments_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make(LATEST_ENV_ID, **kwargs)
