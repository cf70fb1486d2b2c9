"""Deprecated alias of :mod:`agents.exported` (the exported, shipped policies).

Training checkpoints, which the old name suggested, are :mod:`agents.resume`'s.
"""

from __future__ import annotations

import warnings

from agents.exported import *  # noqa: F403
from agents.exported import __all__  # noqa: F401

warnings.warn(
    "agents.checkpoints is now agents.exported (exported policies); training checkpoints are "
    "agents.resume",
    DeprecationWarning,
    stacklevel=2,
)
