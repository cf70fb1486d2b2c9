"""The env's info dict: a plain dict whose deep copy (SB3's DummyVecEnv takes one per step) is
as deep as ``copy.deepcopy``'s."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np

import slippery_biped_env  # noqa: F401  (registers the envs)
from slippery_biped_env.envs.info import StepInfo


def _same(first, second) -> bool:
    if isinstance(first, np.ndarray):
        return isinstance(second, np.ndarray) and np.array_equal(first, second, equal_nan=True)
    if isinstance(first, dict):
        return first.keys() == second.keys() and all(_same(first[k], second[k]) for k in first)
    if isinstance(first, list | tuple):
        return len(first) == len(second) and all(map(_same, first, second))
    if isinstance(first, float) and np.isnan(first):  # (an MCOT+ before any distance)
        return isinstance(second, float) and np.isnan(second)
    return first == second


def test_deep_copy_equals_and_shares_nothing_mutable():
    info = StepInfo(
        x_position=1.5,
        domain="stick",
        foot_modes=("stick", "flight"),
        torque=np.arange(4.0),
        contact_forces=np.ones((2, 2)),
        events=[{"time": 0.25, "edge": "I:0->0"}],
        termination_reason=None,
        steps_walked=3,
        extra={"nested": [np.zeros(2)]},  # (anything else: copy.deepcopy)
    )
    copied = copy.deepcopy(info)
    assert type(copied) is StepInfo and _same(copied, info)
    assert _same(copied, copy.deepcopy(dict(info)))
    copied["torque"][0] = 9.0
    copied["events"][0]["edge"] = "changed"
    copied["extra"]["nested"][0][0] = 9.0
    assert info["torque"][0] == 0.0 and info["events"][0]["edge"] == "I:0->0"
    assert info["extra"]["nested"][0][0] == 0.0
    restored = pickle.loads(pickle.dumps(info))
    assert type(restored) is StepInfo and _same(restored, info)


def test_env_infos_are_step_infos():
    env = gym.make("SlipperyBiped-v2")
    _, reset_info = env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(4))
    for value in (reset_info, info):
        assert type(value) is StepInfo
        assert _same(copy.deepcopy(value), value)
    env.close()
