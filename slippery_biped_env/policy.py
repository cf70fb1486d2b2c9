"""What acts in the env: anything with stable-baselines3's ``predict``.

:class:`Policy` is the one definition of that interface. The policies of ``agents`` declare it
(the zero-residual reference, exported policies, SB3 models behind their statistics) and
``evaluation`` runs any object that has it (``evaluation.policies.Policy`` is this class). It
lives here, below both, because ``agents`` may not import ``evaluation``, and importing ``agents``
would cost ``evaluation`` torch and SB3 at import time. It imports nothing of the package.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["Policy"]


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
