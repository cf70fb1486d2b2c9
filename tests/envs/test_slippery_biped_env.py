"""SlipperyBiped-v0: the Gymnasium contract, the dm_control battery, physics through the env."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import slippery_biped_env  # noqa: F401  (registers the env)
from slippery_biped_env.envs.slippery_biped import INFO_KEYS
from slippery_biped_env.envs.task import FALL_REASONS, REWARD_KEYS
from slippery_biped_env.hybrid import FAULT_REASONS

#: v0 on purpose: the contract of the first version, which every later one keeps; the newer
#: versions have their own tests.
pytestmark = pytest.mark.filterwarnings("ignore:.*SlipperyBiped-v0 is out of date")


@pytest.fixture(scope="module")
def env():
    environment = gym.make("SlipperyBiped-v0")
    yield environment
    environment.close()


def _rollout(env, seed: int, steps: int, action=None):
    observation, info = env.reset(seed=seed)
    observations, infos = [observation], [info]
    for _ in range(steps):
        observation, _, terminated, truncated, info = env.step(
            np.zeros(4) if action is None else action
        )
        observations.append(observation)
        infos.append(info)
        if terminated or truncated:
            break
    return np.array(observations), infos


def test_check_env_passes_without_warnings():
    env = gym.make("SlipperyBiped-v0")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_registration_and_time_limit(env):
    assert env.spec.id == "SlipperyBiped-v0"
    assert env.spec.max_episode_steps * env.unwrapped.control_period >= 30 * 0.86


def test_observations_are_finite_and_inside_their_space(env):
    observations, _ = _rollout(env, seed=1, steps=300)
    assert np.all(np.isfinite(observations))
    assert all(env.observation_space.contains(o) for o in observations)


def test_same_seed_same_trajectory_and_seeds_draw_friction(env):
    first, first_info = _rollout(env, seed=7, steps=150)
    second, second_info = _rollout(env, seed=7, steps=150)
    np.testing.assert_array_equal(first, second)
    assert [i["mu"] for i in first_info] == [i["mu"] for i in second_info]
    draws = {env.reset(seed=seed)[1]["mu"] for seed in range(6)}
    assert len(draws) == 6 and all(0.1 <= mu <= 1.0 for mu in draws)


def test_observations_do_not_alias_internal_buffers(env):
    observation, _ = env.reset(seed=3)
    kept = observation.copy()
    observation[:] = 1e6
    following, *_ = env.step(np.zeros(4))
    again, _ = env.reset(seed=3)
    np.testing.assert_array_equal(again, kept)
    assert np.all(np.abs(following) < 1e5)


def test_state_accessors_are_copies_in_mujoco_order(env):
    _, info = env.reset(seed=5)
    assert np.isnan(info["mcot_plus"])  # nothing walked yet: undefined, not a perfect 0
    qpos, qvel = env.unwrapped.qpos, env.unwrapped.qvel
    model = env.unwrapped.mjmodel
    assert qpos.shape == (model.nq,) and qvel.shape == (model.nv,)
    assert qpos[0] == pytest.approx(info["x_position"])  # the root frame is the hip
    qpos[:] = 1e6
    assert np.all(np.abs(env.unwrapped.qpos) < 10)
    _, _, _, _, info = env.step(np.zeros(4))
    assert env.unwrapped.qpos[0] == pytest.approx(info["x_position"])
    assert env.unwrapped.qvel[0] == pytest.approx(info["x_velocity"])


def test_friction_option_of_reset_is_the_same_episode_as_a_fixed_friction_env(env):
    fixed = gym.make("SlipperyBiped-v0", friction=0.2)
    expected, _ = _rollout(fixed, seed=11, steps=60)
    observation, info = env.reset(seed=11, options={"friction": 0.2})
    assert info["mu"] == 0.2
    np.testing.assert_array_equal(observation, expected[0])
    for target in expected[1:]:
        observation, *_ = env.step(np.zeros(4))
        np.testing.assert_array_equal(observation, target)
    assert env.reset(seed=11)[1]["mu"] != 0.2  # the next reset draws again
    for bad in (0.0, -1.0, float("nan"), "dry"):
        with pytest.raises(ValueError, match="friction"):
            env.reset(seed=0, options={"friction": bad})
    fixed.close()


def test_reset_noise_randomises_the_start():
    quiet = gym.make("SlipperyBiped-v0", reset_noise_scale=0.0, friction=1.0)
    noisy = gym.make("SlipperyBiped-v0", reset_noise_scale=0.01, friction=1.0)
    quiet_starts = {tuple(np.round(quiet.reset(seed=s)[0][:13], 12)) for s in range(4)}
    noisy_starts = {tuple(np.round(noisy.reset(seed=s)[0][:13], 12)) for s in range(4)}
    assert len(noisy_starts) == 4 and len(quiet_starts) <= 2  # quiet: only the stance leg varies
    quiet.close(), noisy.close()


def test_reward_terms_sum_exactly_and_every_info_key_is_there(env):
    _, info = env.reset(seed=4)
    assert set(INFO_KEYS) | set(REWARD_KEYS) <= set(info)
    for _ in range(100):
        _, reward, terminated, _, info = env.step(env.action_space.sample() * 0.3)
        assert set(INFO_KEYS) | set(REWARD_KEYS) <= set(info)
        assert reward == sum(info[key] for key in REWARD_KEYS)
        if terminated:
            break


@pytest.mark.parametrize("friction", [0.1, 0.3, 1.0])
def test_energy_balance_and_friction_cone_through_the_env(friction):
    env = gym.make("SlipperyBiped-v0", friction=friction, reference_controller="io")
    _, info = env.reset(seed=5)
    energy, domains = info["energy"], set()
    for _ in range(400):
        _, _, terminated, _, info = env.step(np.zeros(4))
        expected = info["motor_work"] - info["friction_work"] - info["impact_loss"]
        assert info["energy"] - energy == pytest.approx(expected, abs=1e-6)
        energy = info["energy"]
        force_x, force_z = info["contact_force"]
        assert abs(force_x) <= info["mu"] * force_z * (1 + 1e-9) + 1e-9
        if info["domain"] == "slip":
            assert abs(force_x) == pytest.approx(info["mu"] * force_z, rel=1e-9)
        domains.add(info["domain"])
        if terminated:
            break
    assert "stick" in domains and (friction > 0.1 or "slip" in domains)
    env.close()


def test_zero_residual_is_the_reference_and_walks_thirty_steps_on_dry_ground():
    env = gym.make("SlipperyBiped-v0", friction=1.0, gait="sticky-0.30")
    env.reset(seed=0)
    info = {}
    for _ in range(3000):
        _, _, terminated, _, info = env.step(np.zeros(4))
        assert not terminated, info["termination_reason"]
        np.testing.assert_allclose(info["torque"], info["reference_torque"])
        if info["steps_walked"] >= 30:
            break
    assert info["steps_walked"] >= 30 and info["x_position"] > 30 * 0.2
    env.close()


def test_a_fall_terminates_with_its_reason_and_the_time_limit_truncates():
    limp = gym.make("SlipperyBiped-v0", action_mode="torque", friction=1.0)
    limp.reset(seed=0)
    for _ in range(500):
        _, _, terminated, truncated, info = limp.step(np.zeros(4))  # no torque: it falls
        if terminated:
            break
    assert terminated and not truncated
    assert info["termination_reason"] in FALL_REASONS + tuple(FAULT_REASONS)
    assert info["reward_survival"] == 0.0
    limp.close()
    short = gym.make("SlipperyBiped-v0", friction=1.0, gait="sticky-0.30", max_episode_steps=5)
    short.reset(seed=0)
    for _ in range(5):
        _, _, terminated, truncated, info = short.step(np.zeros(4))
    assert truncated and not terminated and info["termination_reason"] is None
    short.close()


def test_reset_info_counts_the_starting_impact(env):
    _, info = env.reset(seed=0)
    assert info["events"][0]["edge"].startswith("I:")
    assert info["impact_loss"] > 0.0
    sim = env.unwrapped._physics.backend
    assert abs(sim.foot_position(sim.stance_leg)[0]) < 1e-12  # the first stance foot at x = 0
    assert -0.2 < info["x_position"] < 0.0  # the hip still behind it


def test_bad_input_is_named(env):
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="must be finite"):
        env.step(np.array([0.0, np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match="friction must be positive"):
        gym.make("SlipperyBiped-v0", friction=0.0)
    with pytest.raises(ValueError, match="friction must be positive"):
        gym.make("SlipperyBiped-v0", friction=float("nan"))
    with pytest.raises(ValueError, match=r"unknown gait 'moonwalk'.*slippery-0.30"):
        gym.make("SlipperyBiped-v0", gait="moonwalk")
    with pytest.raises(ValueError, match="action_mode"):
        gym.make("SlipperyBiped-v0", action_mode="velocity")
    with pytest.raises(ValueError, match="reference_controller"):
        gym.make("SlipperyBiped-v0", reference_controller="mpc")
    with pytest.raises(ValueError, match="friction patch"):
        gym.make("SlipperyBiped-v0", friction_patches=[(1.0, 0.5, 0.1)])
    with pytest.raises(ValueError, match="control_period"):
        gym.make("SlipperyBiped-v0", control_period=-0.01)


def test_torque_mode_and_observed_friction():
    env = gym.make("SlipperyBiped-v0", action_mode="torque", observe_friction=True, friction=0.4)
    observation, info = env.reset(seed=2)
    assert observation.shape == (16,) and observation[15] == pytest.approx(0.4)
    _, _, _, _, info = env.step(np.full(4, 0.5))
    np.testing.assert_allclose(info["torque"], 20.0)
    np.testing.assert_array_equal(info["reference_torque"], np.zeros(4))
    env.close()


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_env_of_four_copies(mode):
    envs = gym.make_vec("SlipperyBiped-v0", num_envs=4, vectorization_mode=mode)
    observations, infos = envs.reset(seed=11)
    assert observations.shape == (4, 15)
    assert len(set(np.round(infos["mu"], 12))) == 4
    for _ in range(20):
        observations, rewards, _, _, infos = envs.step(np.zeros((4, 4)))
    assert observations.shape == (4, 15) and np.all(np.isfinite(observations))
    assert rewards.shape == (4,) and np.all(rewards > 0)
    envs.close()


def test_rgb_rendering_shows_the_robot_and_the_patches():
    env = gym.make(
        "SlipperyBiped-v0",
        render_mode="rgb_array",
        friction=0.1,
        friction_patches=[(-0.5, 0.5, 0.05)],
        width=160,
        height=120,
    )
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 10  # not a blank image
    plain = gym.make(
        "SlipperyBiped-v0", render_mode="rgb_array", friction=0.1, width=160, height=120
    )
    plain.reset(seed=0)  # the same start: only the patch differs
    np.testing.assert_array_equal(plain.unwrapped.qpos, env.unwrapped.qpos)
    assert np.abs(frame.astype(int) - plain.render().astype(int)).sum() > 0  # the patch shows
    env.close(), plain.close()
