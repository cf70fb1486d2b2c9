"""Agents built from their names; residual agents start at the reference and explore near it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

from slippery_biped_env.agents import ReferencePolicy
from slippery_biped_env.agents.builders import (
    AGENTS,
    agent_name,
    hyperparameters,
    steps_per_rollout,
)
from slippery_biped_env.agents.exported import SB3Agent
from slippery_biped_env.envs import LATEST_ENV_ID
from tests.agents.helpers import tiny_model


def test_the_table_names_every_algorithm_and_action_mode():
    assert {"residual-ppo", "residual-sac", "torque-ppo"} <= set(AGENTS)
    for name, recipe in AGENTS.items():
        assert agent_name(recipe.algorithm, recipe.action_mode) == name
    with pytest.raises(ValueError, match="no agent for algorithm='td3'"):
        agent_name("td3", "residual")


def test_overrides_merge_into_the_defaults_key_by_key():
    resolved = hyperparameters("residual-ppo", {"policy_kwargs": {"log_std_init": -3.0}})
    assert resolved["policy_kwargs"]["log_std_init"] == -3.0
    assert (
        resolved["policy_kwargs"]["net_arch"]
        == AGENTS["residual-ppo"].hyperparameters["policy_kwargs"]["net_arch"]
    )
    assert AGENTS["residual-ppo"].hyperparameters["policy_kwargs"]["log_std_init"] == -1.5
    with pytest.raises(ValueError, match="activation_fn"):
        hyperparameters("residual-ppo", {"policy_kwargs": {"activation_fn": "gelu"}})
    with pytest.raises(ValueError, match="unknown agent"):
        hyperparameters("residual-td3")
    assert steps_per_rollout("residual-ppo", hyperparameters("residual-ppo"), 4) == 4000
    assert steps_per_rollout("residual-sac", hyperparameters("residual-sac"), 1) == 1


def _episode(policy, friction: float, steps: int):
    """(steps taken, termination reason, MCOT+, hip x) of one episode of ``policy``."""
    env = gym.make(LATEST_ENV_ID, friction=friction)
    observation, info = env.reset(seed=5)
    taken, terminated = 0, False
    while taken < steps and not terminated:
        action, _ = policy.predict(observation, deterministic=True)
        observation, _, terminated, _, info = env.step(action)
        taken += 1
    env.close()
    return taken, info["termination_reason"], info["mcot_plus"], info["x_position"]


@pytest.mark.parametrize("name", ["residual-ppo", "residual-sac"])
@pytest.mark.parametrize("friction", [1.0, 0.06])
def test_a_zero_residual_start_reproduces_the_reference_episode(name, friction):
    model, env = tiny_model(name)
    agent = SB3Agent(model, env)
    reference = _episode(ReferencePolicy(), friction, 800)
    untrained = _episode(agent, friction, 800)
    assert untrained[:2] == reference[:2]  # the same end (or none), at the same step
    assert untrained[2] == pytest.approx(reference[2], rel=0.01)
    assert untrained[3] == pytest.approx(reference[3], rel=0.01)
    if friction == 1.0:
        assert reference[1] is None and reference[2] > 0  # it walked: MCOT+ means something
    env.close()


def test_sac_warms_up_with_its_small_initial_noise_not_uniform_actions():
    model, env = tiny_model("residual-sac", learning_starts=10_000)
    model.learn(200)
    actions = model.replay_buffer.actions[: model.replay_buffer.pos].reshape(-1, 4)
    assert len(actions) == 200  # 100 vector steps of two envs
    assert np.abs(actions).mean() < 0.25  # uniform on [-1, 1] would give 0.5
    assert np.abs(actions).mean() > 0.05  # and it does explore
    env.close()


def test_during_the_critic_burn_in_only_the_critic_learns():
    model, env = tiny_model("residual-sac", learning_starts=40, critic_burn_in_steps=200)
    actor = [p.detach().clone() for p in model.actor.parameters()]
    critic = [p.detach().clone() for p in model.critic.parameters()]
    model.learn(160)  # 80 vector steps of 2 envs: updates from step 40 on, burn-in until 240
    assert model._n_updates > 0
    assert all(torch.equal(a, b) for a, b in zip(actor, model.actor.parameters(), strict=True))
    assert not all(
        torch.equal(a, b) for a, b in zip(critic, model.critic.parameters(), strict=True)
    )
    model.learn(200, reset_num_timesteps=False)  # past the burn-in the actor learns
    assert not all(torch.equal(a, b) for a, b in zip(actor, model.actor.parameters(), strict=True))
    env.close()


def test_residual_agents_start_near_zero_and_torque_agents_keep_sb3s_init():
    residual, residual_env = tiny_model("residual-ppo")
    torque, torque_env = tiny_model("torque-ppo")
    assert not residual.policy.action_net.weight.any()
    # SB3's orthogonal 4 x 64 weights of gain 0.01 have the norm 2 x 0.01.
    assert torque.policy.action_net.weight.norm().item() == pytest.approx(2e-2, rel=1e-4)
    assert torch.allclose(residual.policy.log_std, torch.full((4,), -1.5))
    assert torch.allclose(torque.policy.log_std, torch.zeros(4))
    sac, sac_env = tiny_model("residual-sac")
    assert not sac.actor.mu.weight.any() and not sac.actor.log_std.weight.any()
    assert torch.allclose(sac.actor.log_std.bias, torch.full((4,), -1.5))
    for env in (residual_env, torque_env, sac_env):
        env.close()
