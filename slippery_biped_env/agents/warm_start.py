"""Kick-starting a residual agent from another reference controller, by behaviour cloning.

A residual agent starts at the zero residual, where it walks exactly like the env's reference.
At the edge of the reference's friction range that start has a problem exploration does not
solve: at mu = 0.10 the PD reference of the slippery gaits gets stuck in double support after
its first step, while the IO-linearising reference of the same gait walks on. The residual that
turns one into the other, ``(u_IO - u_PD) / residual_scale``, lies inside the action box 97 % of
the time and, held over each control period, makes the PD env walk at 0.10 (0.40 m/s); a
Gaussian policy exploring around zero with 1-2 N m of noise never finds it within 1M steps.

So this module writes that residual into the policy before RL starts:

1. :func:`expert_rollouts` runs the training env (same gait, friction distribution and PD
   reference) with the expert's residual as the action: the states are the ones the cloned
   policy will meet, not the expert env's;
2. :func:`clone_into` first feeds those observations to the model's observation normalisation,
   then fits the deterministic action (PPO's Gaussian mean, SAC's squashed mean) to the expert
   residual by least squares, leaving the exploration noise as built.

RL then goes on from a policy that walks where the expert does; its reward decides what to keep.
The expert steps count as env steps of the agent's budget (the card's command and config say
how many).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecNormalize
from tqdm import tqdm

from slippery_biped_env.control.reference import ReferenceTorque

__all__ = [
    "EXPERTS",
    "Demonstrations",
    "ExpertResidual",
    "actor_of",
    "clone_into",
    "expert_rollouts",
]

#: Reference controllers a residual agent can be kick-started from.
EXPERTS = ("io", "pd")


class ExpertResidual:
    """The residual action that makes ``env``'s reference act like ``expert``'s.

    Both controllers are the gait's own (:meth:`~slippery_biped_env.gait.Gait.reference_controller`
    with the env's gains), evaluated at the current state, saturated as the env saturates, and
    divided by the residual scale; the result is clipped to the action box.
    """

    def __init__(self, env: gym.Env, expert: str):
        if expert not in EXPERTS:
            raise ValueError(f"unknown expert {expert!r}: choose from {EXPERTS}")
        base: Any = env.unwrapped
        if base.action_mode != "residual":
            raise ValueError("an expert residual needs an env in action_mode='residual'")
        self._env = base
        biped = base._physics.backend.biped
        gait, gains = base.gait, {"pd_gains": base.pd_gains, "io_epsilon": base.io_epsilon}
        self._expert = ReferenceTorque(biped, gait.reference_controller(expert, **gains))
        self._reference = ReferenceTorque(
            biped, gait.reference_controller(base.reference_controller, **gains)
        )
        self._limit_nm = base._torque_limit
        self._scale_nm = base.residual_scale

    def __call__(self, info: Mapping[str, Any]) -> np.ndarray:
        """The expert residual at the env's current state (``info``: its last step's)."""
        backend = self._env._physics.backend
        mode = info["foot_modes"][0]
        mode = "stick" if mode not in ("slip", "flight") else mode
        force_x = float(info["contact_force"][0])
        sigma = -math.copysign(1.0, force_x) if force_x else 1.0  # lambda_x = -sigma mu lambda_z
        args = (backend.stance_leg, backend.q, backend.qd, float(info["mu"]), mode, sigma)
        expert = np.clip(self._expert(*args), -self._limit_nm, self._limit_nm)
        reference = np.clip(self._reference(*args), -self._limit_nm, self._limit_nm)
        return np.clip((expert - reference) / self._scale_nm, -1.0, 1.0).astype(np.float32)


@dataclass(frozen=True)
class Demonstrations:
    """Observations and the expert's residual actions, one row per env step."""

    observations: np.ndarray
    actions: np.ndarray


def expert_rollouts(
    env_id: str,
    env_kwargs: Mapping[str, Any],
    expert: str,
    steps: int,
    *,
    seed: int,
    progress_bar: bool = True,
) -> Demonstrations:
    """``steps`` env steps of the training env acting with ``expert``'s residual."""
    if steps < 1:
        raise ValueError(f"the warm start needs at least one env step, not {steps}")
    env = gym.make(env_id, **dict(env_kwargs))
    residual = ExpertResidual(env, expert)
    observations, actions = [], []
    observation, info = env.reset(seed=seed)
    episode = 0
    for _ in tqdm(range(steps), desc=f"{expert} demonstrations", disable=not progress_bar):
        action = residual(info)
        observations.append(observation)
        actions.append(action)
        observation, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            episode += 1
            observation, info = env.reset(seed=seed + episode)
    env.close()
    return Demonstrations(np.array(observations), np.array(actions))


def clone_into(
    model: BaseAlgorithm,
    demonstrations: Demonstrations,
    *,
    epochs: int = 30,
    batch_size: int = 256,
    learning_rate: float = 1e-3,
    seed: int = 0,
) -> list[float]:
    """Fit ``model``'s deterministic action to the demonstrations; returns the mean squared
    error after each epoch. The model's ``VecNormalize`` (if any) first sees every observation,
    so the policy is fitted on the inputs it will get."""
    observations: Any = demonstrations.observations
    normalizer = model.get_vec_normalize_env()
    if isinstance(normalizer, VecNormalize):
        normalizer.obs_rms.update(observations)
        observations = normalizer.normalize_obs(observations)
    policy = model.policy
    parameters, predict = actor_of(model)
    optimizer = torch.optim.Adam(parameters, lr=learning_rate)
    inputs = torch.as_tensor(observations, dtype=torch.float32, device=policy.device)
    targets = torch.as_tensor(demonstrations.actions, dtype=torch.float32, device=policy.device)
    generator = torch.Generator().manual_seed(seed)
    losses = []
    policy.set_training_mode(True)
    for _ in range(epochs):
        order = torch.randperm(len(inputs), generator=generator)
        total = 0.0
        for start in range(0, len(inputs), batch_size):
            batch = order[start : start + batch_size]
            loss = torch.nn.functional.mse_loss(predict(inputs[batch]), targets[batch])
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            total += loss.item() * len(batch)
        losses.append(total / len(inputs))
    policy.set_training_mode(False)
    return losses


def actor_of(model: BaseAlgorithm) -> tuple[list[torch.nn.Parameter], Any]:
    """The actor's parameters and its deterministic action as a differentiable function."""
    if isinstance(model, SAC):
        actor = model.actor
        return list(actor.parameters()), lambda obs: actor(obs, deterministic=True)
    policy: Any = model.policy
    modules = [policy.features_extractor, policy.mlp_extractor.policy_net, policy.action_net]
    if not policy.share_features_extractor:
        modules[0] = policy.pi_features_extractor
    parameters = [p for module in modules for p in module.parameters()]

    def mean(obs: torch.Tensor) -> torch.Tensor:
        features = policy.extract_features(obs, modules[0])
        return policy.action_net(policy.mlp_extractor.forward_actor(features))

    return parameters, mean
