"""The agents, built from their names: one table holds every default hyperparameter.

Residual agents add a learned torque to the env's HZD reference controller (``u = u_ref + scale *
a``). They must start where the reference is, at a zero residual, and explore near it:

* the actor mean's last layer starts at zero (``mean_init_gain`` 0: zero weights and bias), so
  the deterministic action before training is exactly 0 and the agent walks exactly like the
  reference (even at the friction edge, where a residual of 0.01 N m changes which fault ends an
  episode); its gradient is not zero (it is the hidden features), so it learns from the first
  update;
* the initial standard deviation of the Gaussian is small (``log_std_init`` well below 0: about a
  tenth of the action range, 1-2 N m at the env's 10 N m residual scale);
* SAC's warm-up acts with that initial policy (zero residual plus its small noise) instead of
  SB3's uniform random actions, which would fill the replay buffer with full-range residuals the
  reference never needs; then only the critic learns for ``critic_burn_in_steps`` (the critic
  burn-in of residual policy learning, Silver et al. 2018), so that the actor's first gradients
  come from a critic that has seen the reference walk.

gSDE (``use_sde``) is available but off: its noise scales with the norm of the latent features, so
``log_std_init`` alone does not set a small initial exploration. Torque-mode agents are plain SB3
with the same networks and rollout sizes: the baseline that shows what the reference is worth.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.utils import update_learning_rate
from stable_baselines3.common.vec_env import VecEnv

__all__ = [
    "ACTIVATIONS",
    "AGENTS",
    "ALGORITHMS",
    "AgentRecipe",
    "WarmStartSAC",
    "agent_name",
    "build_model",
    "hyperparameters",
    "steps_per_rollout",
]

#: Activation functions by the name the configs use.
ACTIVATIONS: dict[str, type[torch.nn.Module]] = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}


class WarmStartSAC(SAC):
    """SAC whose warm-up acts with its own initial policy and whose actor waits for its critic.

    ``policy_warmup``: during the first ``learning_starts`` steps, act with the (stochastic)
    initial policy instead of uniform random actions. ``critic_burn_in_steps``: for that many
    env steps after ``learning_starts``, only the critic learns (the actor's and the entropy
    coefficient's learning rates are held at 0). With ``policy_warmup=False`` and no burn-in
    this is SB3's SAC.
    """

    def __init__(
        self, *args: Any, policy_warmup: bool = False, critic_burn_in_steps: int = 0, **kwargs: Any
    ):
        if critic_burn_in_steps < 0:
            raise ValueError(f"critic_burn_in_steps must be >= 0, not {critic_burn_in_steps}")
        self.policy_warmup = bool(policy_warmup)
        self.critic_burn_in_steps = int(critic_burn_in_steps)
        super().__init__(*args, **kwargs)

    def _sample_action(
        self, learning_starts: int, action_noise: Any = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        # SB3 samples the policy instead of the uniform distribution from step 0 when this is 0.
        return super()._sample_action(
            0 if self.policy_warmup else learning_starts, action_noise, n_envs
        )

    def _update_learning_rate(self, optimizers: Any) -> None:
        super()._update_learning_rate(optimizers)
        if self.num_timesteps < self.learning_starts + self.critic_burn_in_steps:
            update_learning_rate(self.actor.optimizer, 0.0)
            if self.ent_coef_optimizer is not None:
                update_learning_rate(self.ent_coef_optimizer, 0.0)


#: SB3 classes by algorithm name.
ALGORITHMS: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "sac": WarmStartSAC}

_PPO = {
    "n_steps": 1000,  # 4 envs x 1000 = 4000 steps per rollout, which divides round budgets
    "batch_size": 200,
    "n_epochs": 10,
    "learning_rate": 3e-4,
    "gamma": 0.99,  # a horizon of 1 s: about two walking steps
    "gae_lambda": 0.95,
    "clip_range": 0.2,
    "ent_coef": 0.0,
    "vf_coef": 0.5,
    "max_grad_norm": 0.5,
    "use_sde": False,
    "policy_kwargs": {
        "net_arch": {"pi": [64, 64], "vf": [64, 64]},
        "activation_fn": "tanh",
        "log_std_init": 0.0,
    },
}
_SAC = {
    "learning_rate": 3e-4,
    "buffer_size": 300_000,  # the whole default budget: nothing is forgotten
    "learning_starts": 10_000,
    "batch_size": 256,
    "tau": 0.005,
    "gamma": 0.99,
    "train_freq": 1,
    "gradient_steps": 1,
    "ent_coef": "auto",
    "use_sde": False,
    "policy_warmup": False,
    "critic_burn_in_steps": 0,
    "policy_kwargs": {"net_arch": [256, 256], "activation_fn": "relu"},
}
#: What a zero-residual start changes in the algorithms' defaults.
_RESIDUAL_PPO = {"policy_kwargs": {"log_std_init": -1.5}}
_RESIDUAL_SAC = {
    "ent_coef": "auto_0.01",  # SB3's 1.0 would first buy entropy: widen the residual's noise
    "policy_warmup": True,
    "critic_burn_in_steps": 10_000,
    "policy_kwargs": {"log_std_init": -1.5},
}


@dataclass(frozen=True)
class AgentRecipe:
    """How to build and train one agent: algorithm, action mode and their defaults."""

    name: str
    algorithm: str  # a key of ALGORITHMS
    action_mode: str  # the env's action_mode
    #: SB3 constructor arguments, JSON-friendly (activations by name, see ACTIVATIONS);
    #: ``policy_kwargs["log_std_init"]`` also sets SAC's initial log std without gSDE.
    hyperparameters: Mapping[str, Any]
    n_envs: int
    total_timesteps: int
    #: Reward normalisation by VecNormalize (observations are always normalised).
    normalize_reward: bool
    #: Gain of the orthogonal init of the actor mean's last layer (0: zeros); None keeps SB3's.
    mean_init_gain: float | None = None
    description: str = field(default="", compare=False)


def _merged(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    merged = copy.deepcopy(dict(base))
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = _merged(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


#: Every agent this package trains, by name ("<action mode>-<algorithm>").
AGENTS: dict[str, AgentRecipe] = {
    recipe.name: recipe
    for recipe in (
        AgentRecipe(
            "residual-ppo", "ppo", "residual", _merged(_PPO, _RESIDUAL_PPO), 4, 1_000_000, True,
            mean_init_gain=0.0, description="PPO residual over the PD reference, zero start",
        ),
        AgentRecipe(
            "residual-sac", "sac", "residual", _merged(_SAC, _RESIDUAL_SAC), 1, 300_000, False,
            mean_init_gain=0.0, description="SAC residual, reference warm-up, critic burn-in",
        ),
        AgentRecipe(
            "torque-ppo", "ppo", "torque", _merged(_PPO, {}), 4, 1_000_000, True,
            description="plain PPO commanding the motors, from scratch",
        ),
        AgentRecipe(
            "torque-sac", "sac", "torque", _merged(_SAC, {}), 1, 300_000, False,
            description="plain SAC commanding the motors, from scratch",
        ),
    )
}  # fmt: skip


def agent_name(algorithm: str, action_mode: str) -> str:
    """The :data:`AGENTS` name of an algorithm in an action mode, e.g. ``"residual-ppo"``."""
    name = f"{action_mode}-{algorithm}"
    if name not in AGENTS:
        raise ValueError(
            f"no agent for algorithm={algorithm!r}, action_mode={action_mode!r}; "
            f"known: {sorted(AGENTS)}"
        )
    return name


def hyperparameters(name: str, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The resolved, JSON-friendly hyperparameters of agent ``name`` with ``overrides`` merged in
    (``policy_kwargs`` merged key by key)."""
    recipe = _recipe(name)
    resolved = _merged(recipe.hyperparameters, overrides or {})
    activation = resolved.get("policy_kwargs", {}).get("activation_fn", "tanh")
    if activation not in ACTIVATIONS:
        raise ValueError(f"activation_fn must be one of {sorted(ACTIVATIONS)}, not {activation!r}")
    return resolved


def build_model(
    name: str,
    env: VecEnv,
    *,
    seed: int,
    overrides: Mapping[str, Any] | None = None,
    tensorboard_log: Path | None = None,
    device: str = "cpu",
    verbose: int = 0,
) -> BaseAlgorithm:
    """A fresh SB3 model of agent ``name`` (a key of :data:`AGENTS`) on ``env``, with the recipe's
    hyperparameters (``overrides`` merged in) and, for residual agents, a zero-residual start."""
    recipe = _recipe(name)
    kwargs = hyperparameters(name, overrides)
    policy_kwargs = dict(kwargs.pop("policy_kwargs", {}))
    policy_kwargs["activation_fn"] = ACTIVATIONS[policy_kwargs.get("activation_fn", "tanh")]
    log_std_init = policy_kwargs.get("log_std_init")
    if recipe.algorithm == "sac" and not kwargs.get("use_sde", False):
        policy_kwargs.pop("log_std_init", None)  # SB3 uses it only with gSDE; set below instead
    model = ALGORITHMS[recipe.algorithm](
        "MlpPolicy",
        env,
        policy_kwargs=policy_kwargs,
        seed=seed,
        device=device,
        verbose=verbose,
        tensorboard_log=None if tensorboard_log is None else str(tensorboard_log),
        **kwargs,
    )
    if recipe.mean_init_gain is not None:
        _start_near_zero(model, recipe.mean_init_gain, log_std_init)
    return model


def _start_near_zero(model: BaseAlgorithm, gain: float, log_std_init: float | None) -> None:
    """Re-initialise the actor mean's last layer (orthogonal with ``gain``, zeros for 0; zero
    bias) and, for SAC without gSDE, its state-dependent log std layer likewise but with the
    bias ``log_std_init``: a constant log std to start."""
    policy: Any = model.policy
    mean: torch.nn.Linear
    log_std: torch.nn.Linear | None
    if isinstance(model, SAC):
        mu: Any = policy.actor.mu  # with gSDE: Sequential(Linear, Hardtanh)
        mean = mu[0] if isinstance(mu, torch.nn.Sequential) else mu  # type: ignore[assignment]
        log_std = None if model.use_sde else policy.actor.log_std
    else:
        mean, log_std = policy.action_net, None
    with torch.no_grad():
        for layer in (mean, log_std):
            if layer is not None and gain > 0:
                torch.nn.init.orthogonal_(layer.weight, gain=gain)
            elif layer is not None:
                layer.weight.zero_()
        mean.bias.zero_()
        if log_std is not None and log_std_init is not None:
            log_std.bias.fill_(log_std_init)


def _recipe(name: str) -> AgentRecipe:
    if name not in AGENTS:
        raise ValueError(f"unknown agent {name!r}; known: {sorted(AGENTS)}")
    return AGENTS[name]


def steps_per_rollout(name: str, resolved: Mapping[str, Any], n_envs: int) -> int:
    """Env steps between two rollout starts, where training can checkpoint and stop: PPO's
    ``n_steps`` per env, SAC's ``train_freq`` (in steps) per env."""
    per_env = resolved["n_steps"] if _recipe(name).algorithm == "ppo" else resolved["train_freq"]
    if not (isinstance(per_env, int) and per_env >= 1):
        key = "n_steps" if _recipe(name).algorithm == "ppo" else "train_freq"
        raise ValueError(f"{key} must be a whole number of steps >= 1, not {per_env!r}")
    return n_envs * per_env
