"""The batched VectorEnv: N robots that each behave exactly as a single env, same-step autoreset."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import slippery_biped_env  # noqa: F401  (registers the envs)
from slippery_biped_env.envs import LATEST_ENV_ID
from slippery_biped_env.envs.vector import SlipperyBipedVectorEnv, _same_flat_keys

#: The sticky gait on mu drawn from [0.01, 0.3]: from seeds 5-8, the fourth robot draws 0.105
#: and falls (joint_limit) within 0.25 s, again and again; the other three walk on.
N, SEED, PERIODS, FALLS = 4, 5, 250, 3
KWARGS = {"friction": (0.01, 0.3), "gait": "sticky-0.30"}


def _actions(step: int) -> np.ndarray:
    """Small residuals, different for each robot and step."""
    return 0.05 * np.sin(np.arange(N)[:, None] + 0.1 * step + np.arange(4)[None, :])


def test_make_vec_gives_the_batched_env_with_same_step_autoreset():
    envs = gym.make_vec(LATEST_ENV_ID, num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(envs.unwrapped, SlipperyBipedVectorEnv)
    assert envs.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    assert envs.observation_space.shape == (3, 15) and envs.action_space.shape == (3, 4)
    observations, infos = envs.reset(seed=0)
    assert observations.shape == (3, 15) and infos["_mu"].all() and infos["mu"].shape == (3,)
    envs.close()


def test_each_robot_is_the_single_env_with_its_seed_through_an_autoreset():
    """N = 4 with frictions drawn per env, one of them falling and starting again while the
    others go on: observations, rewards, endings and infos as N single envs, bit for bit."""
    batched = gym.make_vec(
        LATEST_ENV_ID, num_envs=N, vectorization_mode="vector_entry_point", **KWARGS
    )
    singles = [gym.make(LATEST_ENV_ID, **KWARGS) for _ in range(N)]
    observations, infos = batched.reset(seed=SEED)
    for i, env in enumerate(singles):
        observation, info = env.reset(seed=SEED + i)
        np.testing.assert_array_equal(observations[i], observation)
        assert infos["mu"][i] == info["mu"]
    assert len(set(infos["mu"].tolist())) == N  # (mixed frictions)
    ended = np.zeros(N, dtype=int)
    for step in range(PERIODS):
        actions = _actions(step)
        observations, rewards, terminated, truncated, infos = batched.step(actions)
        for i, env in enumerate(singles):
            observation, reward, single_terminated, single_truncated, info = env.step(actions[i])
            assert (terminated[i], truncated[i]) == (single_terminated, single_truncated)
            assert rewards[i] == reward
            if single_terminated or single_truncated:
                ended[i] += 1
                np.testing.assert_array_equal(infos["final_obs"][i], observation)
                final = infos["final_info"]
                assert final["termination_reason"][i] == info["termination_reason"]
                assert final["x_position"][i] == info["x_position"]
                observation, info = env.reset()  # (seed None: the env's own generator goes on)
            else:
                assert not infos.get("_final_obs", np.zeros(N, bool))[i]
            np.testing.assert_array_equal(observations[i], observation)
            assert infos["x_position"][i] == info["x_position"]
            assert infos["mu"][i] == info["mu"]
            assert infos["steps_walked"][i] == info["steps_walked"]
    others = [i for i in range(N) if i != FALLS]
    assert ended[FALLS] >= 1 and (ended[others] == 0).all()  # it ended, the others went on
    batched.close()
    for env in singles:
        env.close()


def test_the_time_limit_truncates_and_restarts_each_robot():
    envs = gym.make_vec(
        LATEST_ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=5
    )
    envs.reset(seed=0)
    for _ in range(4):
        assert not envs.step(np.zeros((2, 4)))[3].any()
    _, _, terminated, truncated, infos = envs.step(np.zeros((2, 4)))
    assert truncated.all() and not terminated.any() and infos["_final_obs"].all()
    envs.close()


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="num_envs must be a positive integer"):
        SlipperyBipedVectorEnv(0)
    with pytest.raises(ValueError, match="does not render"):
        SlipperyBipedVectorEnv(2, render_mode="rgb_array")
    envs = SlipperyBipedVectorEnv(2)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 4\)"):
        envs.step(np.zeros(4))
    with pytest.raises(ValueError, match="seed needs 2 entries"):
        envs.reset(seed=[1, 2, 3])
    envs.close()


def _same_infos(a: dict, b: dict) -> None:
    assert list(a) == list(b)
    for key in a:
        if isinstance(a[key], dict):
            _same_infos(a[key], b[key])
            continue
        assert type(a[key]) is type(b[key]) and a[key].dtype == b[key].dtype, key
        assert a[key].shape == b[key].shape, key
        for x, y in zip(a[key], b[key], strict=True):
            assert repr(x) == repr(y), key


def test_the_merged_infos_are_gymnasium_s_own_through_an_autoreset():
    """``add_info`` replaces Gymnasium's ``_add_info`` for speed; on this env's infos, with a
    robot that has just restarted (``final_obs``, ``final_info``) among others that have not,
    both give the same keys, masks, dtypes and values."""
    envs = SlipperyBipedVectorEnv(N, max_episode_steps=1000, **KWARGS)
    envs.reset(seed=SEED)
    for step in range(60):
        *_, infos = envs.step_envs(_actions(step))
        if any("final_info" in info for info in infos):
            break
    assert any("final_info" in info for info in infos) and not all(
        "final_info" in info for info in infos
    )
    theirs: dict = {}
    for i, info in enumerate(infos):
        theirs = gym.vector.VectorEnv._add_info(envs, theirs, info, i)
    _same_infos(envs._merged(infos), theirs)
    envs.close()


def test_the_merged_infos_of_a_step_without_endings_are_gymnasium_s_own():
    """A step in which no robot ended is merged a key at a time (``_merged_by_key``); it gives
    what Gymnasium's ``_add_info`` gives, keys, masks, dtypes and values."""
    envs = SlipperyBipedVectorEnv(N, max_episode_steps=1000, **KWARGS)
    envs.reset(seed=SEED)
    *_, infos = envs.step_envs(_actions(0))
    assert _same_flat_keys(infos)
    theirs: dict = {}
    for i, info in enumerate(infos):
        theirs = gym.vector.VectorEnv._add_info(envs, theirs, info, i)
    ours = envs._merged(infos)
    assert list(ours) == list(theirs)
    _same_infos(ours, theirs)
    envs.close()
