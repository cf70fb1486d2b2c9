"""Saving and restoring an episode: get_state/set_state, deepcopy and pickling."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np

from slippery_biped_env.envs import LATEST_ENV_ID


def _rollout(env, actions):
    out = []
    for action in actions:
        observation, reward, terminated, truncated, info = env.step(action)
        out.append((observation, reward, terminated, info["x_position"], info["energy"]))
        if terminated or truncated:
            break
    return out


def _same(a, b):
    assert len(a) == len(b)
    for (obs_a, *rest_a), (obs_b, *rest_b) in zip(a, b, strict=True):
        np.testing.assert_array_equal(obs_a, obs_b)
        assert rest_a == rest_b


def test_restoring_a_state_reproduces_the_rest_of_the_episode_bit_for_bit():
    env = gym.make(LATEST_ENV_ID, friction=(0.1, 1.0), reset_noise_scale=0.02)
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    _rollout(env, rng.uniform(-0.3, 0.3, (40, 4)))
    saved = env.unwrapped.get_state()
    actions = rng.uniform(-0.3, 0.3, (150, 4))
    first = _rollout(env, actions)
    env.unwrapped.set_state(saved)
    _same(first, _rollout(env, actions))
    # and the random generator: the next episodes start alike
    env.unwrapped.set_state(saved)
    start_a = env.reset()[0]
    env.unwrapped.set_state(saved)
    np.testing.assert_array_equal(start_a, env.reset()[0])
    env.close()


def test_deepcopy_and_pickle_continue_mid_episode():
    env = gym.make(LATEST_ENV_ID, friction=0.3)  # the wrappers travel along, in step with the env
    env.reset(seed=1)
    actions = np.random.default_rng(1).uniform(-0.2, 0.2, (60, 4))
    _rollout(env, actions[:20])
    twin = copy.deepcopy(env)
    thawed = pickle.loads(pickle.dumps(env))
    reference = _rollout(env, actions[20:])
    _same(reference, _rollout(twin, actions[20:]))
    _same(reference, _rollout(thawed, actions[20:]))


def test_chattering_touchdowns_are_not_counted_as_steps():
    """sticky-0.30 on mu = 0.1 once counted 23 steps in 40 ms while the hip moved 1 cm."""
    from slippery_biped_env.hybrid.steps import MIN_STEP_DURATION_S

    env = gym.make(LATEST_ENV_ID, gait="sticky-0.30", friction=0.1)
    _, info = env.reset(seed=0)
    start_x, elapsed = info["x_position"], 0.0
    for _ in range(300):
        _, _, terminated, _, info = env.step(np.zeros(4))
        elapsed += 0.01
        if terminated:
            break
    assert info["steps_walked"] <= 1 + elapsed / MIN_STEP_DURATION_S
    assert info["steps_walked"] <= 1 + abs(info["x_position"] - start_x) / 0.05
    env.close()


def test_mujoco_backend_restores_the_rest_of_an_episode_and_deep_copies():
    env = gym.make(LATEST_ENV_ID, physics="mujoco", friction=0.3, reset_noise_scale=0.02)
    env.reset(seed=2)
    rng = np.random.default_rng(2)
    _rollout(env, rng.uniform(-0.3, 0.3, (25, 4)))
    saved = env.unwrapped.get_state()
    actions = rng.uniform(-0.3, 0.3, (40, 4))
    twin = copy.deepcopy(env)
    first = _rollout(env, actions)
    env.unwrapped.set_state(saved)
    _same(first, _rollout(env, actions))
    _same(first, _rollout(twin, actions))
    env.close()
