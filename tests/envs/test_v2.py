"""SlipperyBiped-v2: the sampled reference controller's contract on both backends."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import slippery_biped_env  # noqa: F401  (registers the envs)
from slippery_biped_env.envs import DEFAULT_REFERENCE_RATE_HZ, LATEST_ENV_ID
from slippery_biped_env.envs.slippery_biped import INFO_KEYS
from slippery_biped_env.envs.task import REWARD_KEYS


@pytest.fixture(scope="module")
def env():
    environment = gym.make(LATEST_ENV_ID, friction=(0.05, 1.0))
    yield environment
    environment.close()


def test_v2_is_the_newest_version_and_samples_its_reference():
    assert LATEST_ENV_ID == "SlipperyBiped-v2"
    made = gym.make(LATEST_ENV_ID)
    assert made.unwrapped.reference_rate == DEFAULT_REFERENCE_RATE_HZ
    simulator = made.unwrapped._backend.simulator
    assert simulator.sample_clock.rate_hz == pytest.approx(DEFAULT_REFERENCE_RATE_HZ)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*out of date.*")
        for old in ("SlipperyBiped-v0", "SlipperyBiped-v1"):  # continuous, as they were
            assert gym.make(old).unwrapped.reference_rate is None


def test_check_env_passes_without_warnings():
    made = gym.make(LATEST_ENV_ID)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(made.unwrapped, skip_render_check=True)
    made.close()


def test_same_seed_same_trajectory_and_every_info_key(env):
    def rollout(seed):
        observation, info = env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        observations, infos = [observation], [info]
        for _ in range(120):
            action = np.clip(rng.normal(0.0, 0.3, 4), -1, 1)
            observation, reward, terminated, truncated, info = env.step(action)
            observations.append(observation)
            infos.append(info)
            assert reward == sum(info[key] for key in REWARD_KEYS)
            if terminated or truncated:
                break
        return np.array(observations), infos

    first, infos = rollout(4)
    second, _ = rollout(4)
    np.testing.assert_array_equal(first, second)
    assert set(INFO_KEYS) <= set(infos[-1])
    assert all(np.isfinite(o).all() for o in first)


def test_the_reported_reference_torque_is_the_sample_held_with_the_action(env):
    env.reset(seed=2, options={"friction": 1.0})
    action = np.array([0.5, -0.5, 0.25, -0.25])
    _, _, _, _, info = env.step(action)
    expected = np.clip(info["reference_torque"] + 10.0 * action, -40, 40)
    np.testing.assert_allclose(info["torque"], expected, atol=1e-9)


def test_mujoco_backend_samples_at_the_same_rate():
    made = gym.make(LATEST_ENV_ID, physics="mujoco", friction=1.0, reference_rate=500.0)
    made.reset(seed=0)
    backend = made.unwrapped._backend
    assert backend.sample_clock.rate_hz == pytest.approx(500.0)
    assert backend._steps_per_sample == 4  # 2 ms of 0.5 ms steps
    _, _, terminated, _, info = made.step(np.zeros(4))
    assert not terminated and np.isfinite(info["torque"]).all()
    made.close()


@pytest.mark.parametrize(
    ("rate", "error", "match"),
    [
        (0.0, ValueError, "reference_rate must be a positive number"),
        (-100.0, ValueError, "reference_rate must be a positive number"),
        (float("nan"), ValueError, "reference_rate must be a positive number"),
        ("1000", TypeError, "reference_rate must be a number"),
        (True, TypeError, "reference_rate must be a number"),
        (150.0, ValueError, "divide the control period"),  # 1.5 samples per period
        (30.0, ValueError, "divide the control period"),  # slower than one sample per period
    ],
)
def test_bad_reference_rate_is_named(rate, error, match):
    with pytest.raises(error, match=match):
        gym.make(LATEST_ENV_ID, reference_rate=rate)


def test_a_rate_that_is_no_whole_number_of_mujoco_steps_is_named():
    gym.make(LATEST_ENV_ID, reference_rate=4000.0)  # 0.25 ms: fine on the exact physics
    with pytest.raises(ValueError, match="whole number of the physics timestep"):
        gym.make(LATEST_ENV_ID, physics="mujoco", reference_rate=4000.0)


def test_human_rendering_without_a_display_is_a_clear_error(monkeypatch):
    """Without a display GLFW would abort the interpreter inside the viewer: the env says why
    first, and names the headless alternative."""
    from slippery_biped_env.envs.rendering import NoDisplay

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    with pytest.raises(NoDisplay, match=r"needs a display.*rgb_array.*MUJOCO_GL=egl"):
        gym.make(LATEST_ENV_ID, render_mode="human")


def test_reset_without_a_consistent_start_raises_a_named_error_with_its_seed(monkeypatch):
    from slippery_biped_env.gait.poincare import NoConsistentStart

    made = gym.make(LATEST_ENV_ID, friction=0.5).unwrapped

    def no_touchdown():
        raise ValueError("the swing foot cannot reach the ground")

    monkeypatch.setattr(made, "_start_state", no_touchdown)
    with pytest.raises(NoConsistentStart, match=r"mu = 0\.5 \(reset seed 11\).*cannot reach"):
        made.reset(seed=11)


def test_the_io_gain_is_the_gaits_own_unless_given():
    made = gym.make(LATEST_ENV_ID, reference_controller="io").unwrapped
    assert made.io_epsilon == made.gait.epsilon
    assert gym.make(LATEST_ENV_ID, io_epsilon=12.5).unwrapped.io_epsilon == 12.5


def test_the_friction_estimate_is_observed_and_finds_mu_on_ice():
    """``observe_friction_estimate`` appends the robot's own estimate after the oracle's mu, and
    reports it in info; on ice the first slide measures mu, and the estimate stays there."""
    made = gym.make(
        LATEST_ENV_ID, friction=0.05, observe_friction=True, observe_friction_estimate=True
    )
    assert made.observation_space.shape == (17,)
    observation, info = made.reset(seed=1)
    assert observation[-1] == info["friction_estimate"]
    slid = False
    for _ in range(100):
        observation, _, terminated, _, info = made.step(np.zeros(4))
        slid |= "slip" in info["foot_modes"]
        if slid:
            assert observation[-2] == info["mu"] == pytest.approx(0.05)
            assert info["friction_estimate"] == pytest.approx(0.05, rel=0.1)
        if terminated:
            break
    assert slid
    plain = gym.make(LATEST_ENV_ID)
    assert plain.observation_space.shape == (15,)
    assert "friction_estimate" not in plain.reset(seed=0)[1]


def _estimates_after_first_slide(**kwargs) -> tuple[float, float]:
    """mu 0.2, seed 0: the estimate one control period after the first slide that a robot's
    1 kHz readout can see (a foot faster than the estimator's 1 mm/s), and one walking step
    (0.6 s) later. That slide lasts 7.6 ms after the first touchdown and starts 30 us before a
    period ends, so every period's end sees the foot almost at rest."""
    made = gym.make(LATEST_ENV_ID, friction=0.2, observe_friction_estimate=True, **kwargs)
    made.reset(seed=0)
    sim = made.unwrapped._backend.simulator
    first = None
    estimates = []
    for _ in range(200):
        _, _, terminated, _, info = made.step(np.zeros(4))
        assert not terminated, info["termination_reason"]
        estimates.append(info["friction_estimate"])
        seen = [event.time for event in sim.events if event.edge == "s->0"]
        if first is None and seen:
            first = len(estimates)  # (the period in which the slide stopped)
    assert first is not None, "the feet never slid"
    return estimates[first - 1], estimates[first - 1 + 60]


def test_the_estimate_reads_a_slide_between_two_periods_ends_at_its_fastest_sample():
    """By default (``friction_estimate_samples`` on, the hybrid physics has samples) the slide
    is read at its fastest sample, within the period it ends in; at the periods' ends alone
    (``friction_estimate_samples=False``) the estimate keeps its prior through it."""
    sampled, step_later = _estimates_after_first_slide()
    assert sampled == pytest.approx(0.2, rel=1e-6)
    assert step_later == pytest.approx(0.2, rel=1e-6)
    assert _estimates_after_first_slide(friction_estimate_samples=True)[0] == sampled
    at_ends, _ = _estimates_after_first_slide(friction_estimate_samples=False)
    assert at_ends == 1.0


def test_the_estimate_reads_the_periods_ends_where_there_are_no_samples_to_read():
    """MuJoCo's soft contact, and a continuous reference, have no slide samples: the default
    reads the periods' ends there, and asking for samples is an error (below)."""
    made = gym.make(LATEST_ENV_ID, observe_friction_estimate=True, physics="mujoco")
    assert made.unwrapped.friction_estimate_samples is False
    hybrid = gym.make(LATEST_ENV_ID, observe_friction_estimate=True)
    assert hybrid.unwrapped.friction_estimate_samples is True
    assert gym.make(LATEST_ENV_ID).unwrapped.friction_estimate_samples is False  # (no estimate)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({}, "observe_friction_estimate=True"),
        ({"observe_friction_estimate": True, "physics": "mujoco"}, "physics='hybrid'"),
        ({"observe_friction_estimate": True, "friction_estimate_samples": "yes"}, "True or False"),
    ],
)
def test_friction_estimate_samples_needs_an_estimate_and_the_hybrid_samples(kwargs, message):
    kwargs = {"friction_estimate_samples": True, **kwargs}
    with pytest.raises((ValueError, TypeError), match=message):
        gym.make(LATEST_ENV_ID, **kwargs)


@pytest.mark.filterwarnings("ignore:.*out of date.*:DeprecationWarning")
def test_friction_estimate_samples_needs_a_sampled_reference():
    """v1's reference is continuous: it has no samples to read."""
    with pytest.raises(ValueError, match="reference_rate"):
        gym.make("SlipperyBiped-v1", observe_friction_estimate=True, friction_estimate_samples=True)


def test_the_fall_limits_are_arguments():
    """As Walker2d-v5's ``healthy_z_range``: the hip height and torso pitch that end an episode
    are env arguments (0.55 m and 0.6 rad by default), checked like the others."""
    strict = gym.make(LATEST_ENV_ID, friction=1.0, min_hip_height=1.5)
    strict.reset(seed=0)
    _, _, terminated, _, info = strict.step(np.zeros(4))
    assert terminated and info["termination_reason"] == "hip_too_low"
    upright = gym.make(LATEST_ENV_ID, friction=1.0, max_torso_pitch=1e-4)
    upright.reset(seed=0)
    _, _, terminated, _, info = upright.step(np.zeros(4))
    assert terminated and info["termination_reason"] == "torso_pitch"
    relaxed = gym.make(LATEST_ENV_ID, friction=1.0)
    relaxed.reset(seed=0)
    assert not relaxed.step(np.zeros(4))[2]
    for name in ("min_hip_height", "max_torso_pitch"):
        with pytest.raises(ValueError, match=name):
            gym.make(LATEST_ENV_ID, **{name: -1.0})
