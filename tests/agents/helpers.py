"""Small models and envs for the agent tests: tiny budgets, one process."""

from __future__ import annotations

from slippery_biped_env.agents.builders import build_model
from slippery_biped_env.agents.envs import make_vec_env
from slippery_biped_env.envs import LATEST_ENV_ID

#: Hyperparameters that make a model learn something in a few hundred steps.
TINY = {
    "ppo": {"n_steps": 64, "batch_size": 64, "n_epochs": 2},
    "sac": {"learning_starts": 100, "critic_burn_in_steps": 50, "buffer_size": 2_000},
}
ENV_KWARGS = {"friction": (0.05, 1.0)}


def tiny_model(name: str, *, steps: int = 0, seed: int = 0, **overrides):
    """Agent ``name`` on two envs of the newest version, trained ``steps`` steps."""
    algorithm = name.split("-")[1]
    env = make_vec_env(
        LATEST_ENV_ID,
        {**ENV_KWARGS, "action_mode": name.split("-")[0]},
        2,
        normalize_reward=True,
    )
    model = build_model(name, env, seed=seed, overrides={**TINY[algorithm], **overrides})
    if steps:
        model.learn(steps)
    return model, env
