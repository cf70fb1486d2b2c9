"""The reference controller as a policy: a zero residual, with the interface of SB3's models.

In the env's ``"residual"`` action mode the HZD reference controller runs inside the simulator, so
the agent that adds nothing to it *is* the reference. Giving it SB3's ``predict`` lets evaluation
treat the reference and the learned agents alike.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from slippery_biped_env.policy import Policy

__all__ = ["ReferencePolicy"]


class ReferencePolicy(Policy):
    """Always the zero residual action: the env's reference controller alone.

    Use it with ``action_mode="residual"`` (the default); in ``"torque"`` mode a zero action is no
    torque at all, and the robot falls.
    """

    def __init__(self, action_dim: int = 4):
        if action_dim < 1:
            raise ValueError(f"action_dim must be at least 1, not {action_dim}")
        self.action_dim = int(action_dim)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Zeros, shaped ``(action_dim,)`` for one observation (1-D) or ``(n, action_dim)`` for a
        batch (2-D); ``state`` is returned unchanged (the policy has none)."""
        observation = np.asarray(observation)
        if observation.ndim not in (1, 2):
            raise ValueError(
                "observation must be one observation (1-D) or a batch (2-D), "
                f"not shape {observation.shape}"
            )
        shape = (self.action_dim,) if observation.ndim == 1 else (len(observation), self.action_dim)
        return np.zeros(shape, dtype=np.float32), state
