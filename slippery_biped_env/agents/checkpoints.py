"""Deprecated alias of :mod:`slippery_biped_env.agents.exported` (the exported, shipped policies).

Training checkpoints, which the old name suggested, are :mod:`slippery_biped_env.agents.resume`'s.
"""

from __future__ import annotations

import warnings

from slippery_biped_env.agents.exported import *  # noqa: F403
from slippery_biped_env.agents.exported import __all__  # noqa: F401

warnings.warn(
    "slippery_biped_env.agents.checkpoints is now slippery_biped_env.agents.exported (exported "
    "policies); training checkpoints are slippery_biped_env.agents.resume's",
    DeprecationWarning,
    stacklevel=2,
)
