"""The MuJoCo backend: walking, slip against the exact simulator, and the env contract on both."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import env_checker
from gymnasium.utils.env_checker import check_env

import slippery_biped_env  # noqa: F401  (registers the env)
from slippery_biped_env.envs.backend import BACKENDS, PhysicsBackend
from slippery_biped_env.envs.slippery_biped import INFO_KEYS
from slippery_biped_env.envs.task import FALL_REASONS, REWARD_KEYS
from slippery_biped_env.gait import load_gait
from slippery_biped_env.hybrid import FAULT_REASONS

#: v0 on purpose: the sim-to-sim comparison and the contract of both backends, on the version the
#: table was measured with; the newer versions have their own tests.
pytestmark = pytest.mark.filterwarnings("ignore:.*SlipperyBiped-v0 is out of date")

PHYSICS = sorted(BACKENDS)


def _walk(physics: str, gait: str, mu: float, controller: str, steps: int, max_s: float):
    """Zero-residual episode until ``steps`` steps, a termination or ``max_s``; the last info."""
    env = gym.make(
        "SlipperyBiped-v0",
        physics=physics,
        gait=gait,
        friction=mu,
        reference_controller=controller,
        max_episode_steps=None,
    )
    _, info = env.reset(seed=0)
    terminated = False
    for _ in range(round(max_s / env.unwrapped.control_period)):
        _, _, terminated, _, info = env.step(np.zeros(4))
        if terminated or info["steps_walked"] >= steps:
            break
    env.close()
    return info, terminated


@pytest.fixture(scope="module", params=PHYSICS)
def env(request):
    environment = gym.make("SlipperyBiped-v0", physics=request.param)
    yield environment
    environment.close()


def test_each_backend_implements_the_interface(env):
    backend = env.unwrapped._backend
    assert isinstance(backend, PhysicsBackend)
    assert env.unwrapped.physics in BACKENDS


@pytest.mark.slow
def test_sticky_gait_walks_30_steps_on_mujoco():
    info, terminated = _walk("mujoco", "sticky-0.30", 1.0, "pd", steps=30, max_s=40.0)
    assert not terminated and info["termination_reason"] is None
    assert info["steps_walked"] >= 30
    assert info["x_position"] > 30 * 0.15  # forward steps, not stepping on the spot


def test_slip_per_step_at_the_design_mu_agrees_within_a_factor_of_two():
    gait = "slippery-0.30"
    mu = load_gait(gait).design_mu
    per_step = {}
    for physics in PHYSICS:
        info, terminated = _walk(physics, gait, mu, "io", steps=5, max_s=10.0)
        assert not terminated and info["steps_walked"] >= 5, (physics, info["termination_reason"])
        per_step[physics] = info["slip_distance"] / info["steps_walked"]
    assert per_step["hybrid"] > 0.005  # the gait does slip at its design mu
    assert 0.5 < per_step["mujoco"] / per_step["hybrid"] < 2.0, per_step


@pytest.mark.parametrize("physics", PHYSICS)
def test_sticky_gait_fails_at_the_slippery_design_mu(physics):
    mu = load_gait("slippery-0.30").design_mu
    info, terminated = _walk(physics, "sticky-0.30", mu, "io", steps=5, max_s=5.0)
    assert terminated or info["steps_walked"] < 3  # falls, faults or stalls


def _nan_equal(data_equivalence):
    """Gymnasium's data equivalence, except that NaN equals NaN: MuJoCo's ``impact_loss`` is NaN
    by design, and NaN != NaN would fail the determinism check on every step."""

    def equivalent(first, second, exact=False):
        if isinstance(first, float) and isinstance(second, float):
            return first == second or (math.isnan(first) and math.isnan(second))
        if isinstance(first, dict) and isinstance(second, dict):
            return first.keys() == second.keys() and all(
                equivalent(first[k], second[k], exact) for k in first
            )
        return data_equivalence(first, second, exact)

    return equivalent


def test_check_env_passes_without_warnings(env, monkeypatch):
    monkeypatch.setattr(env_checker, "data_equivalence", _nan_equal(env_checker.data_equivalence))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)


def _rollout(env, seed: int, steps: int, action=None):
    observation, info = env.reset(seed=seed)
    observations, rewards, infos = [observation], [], [info]
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        step_action = rng.uniform(-1, 1, 4) if action is None else action
        observation, reward, terminated, truncated, info = env.step(step_action)
        observations.append(observation)
        rewards.append(reward)
        infos.append(info)
        if terminated or truncated:
            break
    return np.array(observations), rewards, infos


def test_same_seed_same_trajectory(env):
    first, first_rewards, _ = _rollout(env, seed=3, steps=40)
    second, second_rewards, _ = _rollout(env, seed=3, steps=40)
    np.testing.assert_array_equal(first, second)
    assert first_rewards == second_rewards


def test_observations_inside_their_space_reward_terms_sum_and_info_keys(env):
    observations, rewards, infos = _rollout(env, seed=1, steps=60)
    assert all(env.observation_space.contains(o) for o in observations)
    for reward, info in zip(rewards, infos[1:], strict=True):
        assert set(INFO_KEYS) | set(REWARD_KEYS) == set(info)
        assert reward == sum(info[key] for key in REWARD_KEYS)
        assert info["domain"] in ("stick", "slip", "flight", "double")
        assert all(mode in ("stick", "slip", "flight") for mode in info["foot_modes"])
        assert info["contact_forces"].shape == (2, 2)
        assert np.all(np.abs(info["torque"]) <= 40.0)
        reason = info["termination_reason"]
        assert reason is None or reason in FALL_REASONS + FAULT_REASONS
    assert set(INFO_KEYS) | set(REWARD_KEYS) == set(infos[0])


def test_mujoco_reports_its_own_quantities():
    env = gym.make("SlipperyBiped-v0", physics="mujoco", friction=1.0, gait="sticky-0.30")
    _, info = env.reset(seed=0)
    assert info["impact_loss"] > 0.0  # the start is the exact rigid impact
    weight = 0.0
    for _ in range(50):
        _, _, terminated, _, info = env.step(np.zeros(4))
        assert not terminated
        weight = max(weight, info["contact_forces"][:, 1].sum())
        assert math.isnan(info["impact_loss"])  # a soft contact has no separable impact loss
        assert info["positive_work"] >= max(info["motor_work"], 0.0) - 1e-12
    mass = env.unwrapped._mass_kg * env.unwrapped._gravity
    assert 0.8 * mass < weight < 3.0 * mass  # the floor carries the robot
    env.close()


def test_unknown_physics_is_named():
    with pytest.raises(ValueError, match="physics"):
        gym.make("SlipperyBiped-v0", physics="bullet")
