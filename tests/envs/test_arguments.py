"""Keyword arguments of SlipperyBiped-v0: bad ones are refused at construction, by name."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

import slippery_biped_env  # noqa: F401  (registers the env)
from slippery_biped_env.envs import LATEST_ENV_ID, arguments
from slippery_biped_env.envs.slippery_biped import SlipperyBipedEnv
from slippery_biped_env.envs.task import FALL_REASONS
from slippery_biped_env.hybrid import FAULT_REASONS

NAN, INF = float("nan"), float("inf")

REFUSED = [
    ({"progress_reward_weight": NAN}, ValueError, "progress_reward_weight must be a finite"),
    ({"survival_reward_weight": INF}, ValueError, "survival_reward_weight must be a finite"),
    ({"energy_cost_weight": "1.0"}, TypeError, "energy_cost_weight must be a number"),
    ({"energy_cost_weight": True}, TypeError, "energy_cost_weight must be a number"),
    ({"pd_gains": (600.0,)}, ValueError, r"pd_gains must be a \(kp, kd\) pair"),
    ({"pd_gains": (600.0, 40.0, 1.0)}, ValueError, r"pd_gains must be a \(kp, kd\) pair"),
    ({"pd_gains": 600.0}, TypeError, r"pd_gains must be a \(kp, kd\) pair"),
    ({"pd_gains": (NAN, 40.0)}, ValueError, r"pd_gains kp must lie in \[0, 1e\+06\]"),
    ({"pd_gains": (1e12, 1e12)}, ValueError, "pd_gains kp must lie in"),
    ({"pd_gains": (600.0, 1e5)}, ValueError, r"pd_gains kd must lie in \[0, 10000\]"),
    ({"pd_gains": (600.0, -1.0)}, ValueError, "pd_gains kd must lie in"),
    ({"pd_gains": ("600", 40.0)}, TypeError, "pd_gains kp must be a number"),
    ({"width": 0}, ValueError, "width must lie in"),
    ({"height": -5}, ValueError, "height must lie in"),
    ({"width": 640.5}, TypeError, "width must be a whole number"),
    ({"height": "360"}, TypeError, "height must be a whole number"),
    ({"render_mode": "rgb_array", "width": 4000}, ValueError, "width 4000 exceeds the model's"),
    ({"friction_patches": [(0.0, 1.0, 100.0)]}, ValueError, r"needs 0 < mu <= 10"),
    ({"friction_patches": [(0.0, 1.0, 0.0)]}, ValueError, r"needs 0 < mu <= 10"),
    ({"friction_patches": [(0.0, 1.0, NAN)]}, ValueError, r"needs 0 < mu <= 10"),
    ({"friction_patches": (0.0, 1.0, 0.1)}, TypeError, r"for a single strip write \[\(0.0"),
    ({"friction_patches": np.array([0.0, 1.0, 0.1])}, ValueError, r"shape \(n, 3\), not \(3,\)"),
    ({"friction_patches": [(0.0, 1.0)]}, ValueError, r"friction_patches\[0\] must be an"),
    ({"friction_patches": [(0.0, 1.0, 0.1), 5]}, TypeError, r"friction_patches\[1\] must be an"),
    ({"friction_patches": [("a", 1.0, 0.1)]}, TypeError, r"friction_patches\[0\] x must be a"),
    ({"friction_patches": "0 1 0.1"}, TypeError, "friction_patches must be a sequence"),
    ({"friction_patches": [(1.0, 0.5, 0.1)]}, ValueError, "friction patch"),
    ({"friction": None}, TypeError, r"friction must be a number or a \(low, high\) pair, not None"),
    ({"friction": "0.5"}, TypeError, r"friction must be a number or a \(low, high\) pair"),
    ({"friction": np.array(-0.5)}, ValueError, "friction must be positive"),
    ({"friction": (0.1, 0.5, 0.9)}, ValueError, r"friction must be a number or a \(low, high\)"),
    ({"friction": 100.0}, ValueError, "friction above 10.0"),
    ({"observe_friction": "yes"}, TypeError, "observe_friction must be True or False"),
    ({"gait": 3}, TypeError, "gait must be a gait's name"),
    ({"residual_scale": "big"}, TypeError, "residual_scale must be a number"),
    ({"reset_noise_scale": INF}, ValueError, "reset_noise_scale must be a finite"),
    ({"reset_noise_scale": -0.1}, ValueError, "reset_noise_scale must be >= 0"),
]


@pytest.mark.parametrize(("kwargs", "error", "message"), REFUSED)
def test_bad_arguments_are_refused_by_name(kwargs, error, message):
    with pytest.raises(error, match=message):
        gym.make(LATEST_ENV_ID, **kwargs)


def test_numpy_forms_of_good_arguments_are_taken_as_their_values():
    env = gym.make(
        LATEST_ENV_ID,
        friction=np.array(0.4),
        friction_patches=np.array([[0.3, 0.6, 0.2], [1.0, 1.5, 5.0]]),
        pd_gains=np.array([600.0, 40.0]),
        energy_cost_weight=np.float32(0.5),
        width=np.int64(320),
        observe_friction=np.bool_(True),
    )
    unwrapped = env.unwrapped
    assert unwrapped._friction_range == (0.4, 0.4)
    assert unwrapped._patches == ((0.3, 0.6, 0.2), (1.0, 1.5, 5.0))
    assert unwrapped._render_size == (320, 360)
    observation, info = env.reset(seed=0)
    assert observation.shape == (16,) and info["mu"] == pytest.approx(0.4)
    env.close()


def test_the_documented_gain_bounds_are_the_checked_ones():
    assert arguments.pd_gains((1e6, 1e4)) == (1e6, 1e4)
    assert arguments.pd_gains([0, 0]) == (0.0, 0.0)
    with pytest.raises(ValueError, match="kp"):
        arguments.pd_gains((np.nextafter(1e6, 2e6), 40.0))
    assert "Kp in [0, 1e6] N m/rad, Kd in [0, 1e4] N m s/rad" in SlipperyBipedEnv.__doc__


@pytest.mark.parametrize(
    "kwargs",
    [
        {"action_mode": "torque", "friction": 1.0},  # no torque: it falls
        {"action_mode": "torque", "friction": 0.05},  # no torque on ice
    ],
)
def test_a_terminated_episode_must_be_reset_before_stepping_again(kwargs):
    env = gym.make(LATEST_ENV_ID, **kwargs)
    with pytest.raises(ResetNeeded):
        env.unwrapped.step(np.zeros(4))  # the bare env enforces the order too
    env.reset(seed=0)
    for _ in range(1000):
        _, _, terminated, truncated, info = env.step(np.zeros(4))
        if terminated:
            break
    assert terminated and not truncated
    reason = info["termination_reason"]
    assert reason in FALL_REASONS + tuple(FAULT_REASONS)
    with pytest.raises(ResetNeeded, match=rf"terminated \({reason}\): call reset\(\)"):
        env.step(np.zeros(4))
    env.reset(seed=1)
    env.step(np.zeros(4))  # a new episode steps again
    env.close()
