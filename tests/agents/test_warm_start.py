"""Kick-starting a residual agent: the expert residual, its demonstrations, and the clone."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import train
from slippery_biped_env.agents.exported import SB3Agent
from slippery_biped_env.agents.warm_start import ExpertResidual, clone_into, expert_rollouts
from slippery_biped_env.envs import LATEST_ENV_ID
from tests.agents.helpers import tiny_model

KWARGS = {"friction": 0.1, "action_mode": "residual"}


def test_the_envs_own_reference_as_expert_is_the_zero_residual():
    env = gym.make(LATEST_ENV_ID, **KWARGS)
    expert = ExpertResidual(env, "pd")
    _, info = env.reset(seed=0)
    for _ in range(150):  # through the first impacts, slip and stick
        action = expert(info)
        np.testing.assert_allclose(action, 0.0, atol=1e-9)
        _, _, terminated, _, info = env.step(action)
        assert not terminated
    env.close()


def test_the_io_residual_makes_the_pd_env_walk_where_pd_alone_stands():
    """At mu = 0.10 the PD reference is stuck in double support after its first step; with the
    IO reference's residual held over each period it walks on."""
    env = gym.make(LATEST_ENV_ID, **KWARGS)
    expert = ExpertResidual(env, "io")
    _, info = env.reset(seed=1000)
    start_x = info["x_position"]
    for _ in range(600):
        _, _, terminated, _, info = env.step(expert(info))
        assert not terminated, info["termination_reason"]
    assert info["steps_walked"] >= 5
    assert (info["x_position"] - start_x) / 6.0 > 0.15  # m/s: walking, by the SPEC's definition
    env.close()


def test_a_clone_fits_the_demonstrations_through_the_observation_normalisation():
    demonstrations = expert_rollouts(
        LATEST_ENV_ID, {**KWARGS, "friction": (0.08, 0.3)}, "io", 1500, seed=5, progress_bar=False
    )
    assert demonstrations.observations.shape == (1500, 15)
    assert demonstrations.actions.shape == (1500, 4)
    assert np.abs(demonstrations.actions).max() <= 1.0
    assert np.abs(demonstrations.actions).mean() > 0.05  # IO differs from PD
    model, venv = tiny_model("residual-ppo")
    losses = clone_into(model, demonstrations, epochs=40)
    assert losses[-1] < 0.2 * losses[0]
    agent = SB3Agent(model, venv)  # VecNormalize, as the exported policy applies it
    predicted = np.array([agent.predict(o)[0] for o in demonstrations.observations[:200]])
    assert np.mean((predicted - demonstrations.actions[:200]) ** 2) < 2 * losses[-1] + 1e-3


def test_a_warm_start_is_for_residual_agents_only():
    with pytest.raises(ValueError, match="--warm-start clones a residual"):
        train.resolve(train.Args(action_mode="torque", warm_start="io"))
    with pytest.raises(ValueError, match="--warm-start-steps must be at least 1"):
        train.resolve(train.Args(warm_start="io", warm_start_steps=0))
    assert train.resolve(train.Args(warm_start="io"))["warm_start"] == {
        "expert": "io",
        "steps": 20_000,
    }
