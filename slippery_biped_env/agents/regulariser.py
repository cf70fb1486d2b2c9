"""A behaviour-cloning term that keeps a skill while RL refines the rest of the policy.

Residual PPO forgets the low-friction edge: edge episodes are a small share of training, and as the
dry-ground gait is refined the policy drifts away from what walked on ice. A warm start
(:mod:`slippery_biped_env.agents.warm_start`) writes that skill into the policy once; this term
holds it there. Its demonstrations are the demonstrator's residual
(:class:`~slippery_biped_env.agents.warm_start.ExpertResidual`: the IO reference acting through the
PD env) on the low-friction band only, collected once at the start, and every actor update of the RL
algorithm then minimises

    L_RL + weight * mean ||a_det(s) - a_demo||^2

over a fresh minibatch of demonstrations (``a_det`` is the deterministic action: PPO's Gaussian
mean, SAC's squashed mean; actions in [-1, 1]). The term's gradient is added to the RL loss's in
the same optimizer step (:class:`BehaviourCloningTerm` wraps the actor optimizer's ``step``), so
``weight`` is a true weight of the sum, not a second optimiser (PPO clips its own gradient's
norm before the step; the term's gradient is added after that clip). Observations are normalised
with the model's current ``VecNormalize`` statistics, as the policy sees them.

:class:`BehaviourCloningLogger` writes the term to TensorBoard: ``regulariser/bc_mse`` (the mean
squared error over the last rollout's updates) and ``regulariser/bc_weight``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecNormalize

from slippery_biped_env.agents.warm_start import Demonstrations, actor_of

__all__ = ["BehaviourCloningLogger", "BehaviourCloningTerm"]


class BehaviourCloningTerm:
    """Adds ``weight`` times the demonstrations' behaviour-cloning loss to every actor update of
    ``model`` (PPO or SAC), from the moment it is made."""

    def __init__(
        self,
        model: BaseAlgorithm,
        demonstrations: Demonstrations,
        weight: float,
        *,
        batch_size: int = 256,
        seed: int = 0,
    ):
        if not (math.isfinite(weight) and weight > 0):
            raise ValueError(f"the behaviour-cloning weight must be positive, not {weight}")
        if len(demonstrations.observations) < 1:
            raise ValueError("the behaviour-cloning term needs at least one demonstration")
        if batch_size < 1:
            raise ValueError(f"batch_size must be at least 1, not {batch_size}")
        self.model, self.weight, self.batch_size = model, float(weight), int(batch_size)
        self._observations = np.asarray(demonstrations.observations)
        device = model.policy.device
        self._actions = torch.as_tensor(demonstrations.actions, dtype=torch.float32, device=device)
        self._generator = np.random.default_rng(seed)
        _, self._predict = actor_of(model)
        self.losses: list[float] = []  # the term's mean squared error at each update since read
        optimizer = model.actor.optimizer if isinstance(model, SAC) else model.policy.optimizer
        rl_step = optimizer.step

        def step(*args: Any, **kwargs: Any) -> Any:
            loss = self.loss()
            (self.weight * loss).backward()  # (added to the RL loss's gradient, already there)
            self.losses.append(float(loss.detach()))
            return rl_step(*args, **kwargs)

        optimizer.step = step  # type: ignore[method-assign]

    def loss(self) -> torch.Tensor:
        """The mean squared error of the deterministic action on one minibatch."""
        rows = self._generator.integers(len(self._observations), size=self.batch_size)
        observations: Any = self._observations[rows]
        normalizer = self.model.get_vec_normalize_env()
        if isinstance(normalizer, VecNormalize):
            observations = normalizer.normalize_obs(observations)
        inputs = torch.as_tensor(observations, dtype=torch.float32, device=self.model.device)
        return torch.nn.functional.mse_loss(self._predict(inputs), self._actions[rows])

    def take_losses(self) -> list[float]:
        """The losses of the updates since the last call."""
        losses, self.losses = self.losses, []
        return losses


class BehaviourCloningLogger(BaseCallback):
    """Logs ``term`` at the end of every rollout (the updates of the previous one)."""

    def __init__(self, term: BehaviourCloningTerm):
        super().__init__()
        self.term = term

    def _on_rollout_end(self) -> None:
        losses = self.term.take_losses()
        if losses:
            self.logger.record("regulariser/bc_mse", float(np.mean(losses)))
        self.logger.record("regulariser/bc_weight", self.term.weight)

    def _on_step(self) -> bool:
        return True
