"""The reference controller as a policy: :class:`slippery_biped_env.policy.ReferencePolicy`.

It is defined below ``agents`` and ``evaluation`` alike, so that either can run the reference
without the other (and without torch); this module keeps its name among the agents.
"""

from __future__ import annotations

from slippery_biped_env.policy import ReferencePolicy

__all__ = ["ReferencePolicy"]
