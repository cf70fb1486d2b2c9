"""What acts in the env: anything with stable-baselines3's ``predict``; and the reference alone.

:class:`Policy` is the one definition of that interface. The policies of ``agents`` declare it (the
zero-residual reference, exported policies, SB3 models behind their statistics) and ``evaluation``
runs any object that has it (``slippery_biped_env.evaluation.policies.Policy`` is this class). It
lives here, below both, because ``agents`` may not import ``evaluation``, and importing ``agents``
would cost ``evaluation`` torch and SB3 at import time. It imports nothing of the package.

:class:`ReferencePolicy` is the zero residual. In the env's ``"residual"`` action mode the HZD
reference controller runs inside the simulator, so the agent that adds nothing to it *is* the
reference; with SB3's ``predict`` the evaluation treats the reference and the learned agents alike.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["Policy", "ReferencePolicy"]


@runtime_checkable
class Policy(Protocol):
    """The stable-baselines3 ``predict`` signature, which every evaluated policy offers.

    ``predict`` takes one observation or a batch and returns ``(action, state)``; a policy without
    recurrent state returns ``state`` unchanged. ``isinstance(x, Policy)`` checks only that ``x``
    has a ``predict``, not its signature (a type checker checks that).
    """

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]: ...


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
