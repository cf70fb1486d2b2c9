"""Agents for SlipperyBiped: the reference HZD policy, residual-RL agents on top of it, and plain
RL from scratch as the baseline.

Every agent has SB3's ``predict(obs, state=None, episode_start=None, deterministic=True)``
(:class:`slippery_biped_env.policy.Policy`, which each declares), so evaluation treats them alike:
:class:`ReferencePolicy` (the zero residual) and the trained agents that ship with the package
(:func:`shipped_agents`, read without unpickling). ``train.py`` trains them;
:mod:`slippery_biped_env.agents.builders` holds every default,
:mod:`slippery_biped_env.agents.warm_start` kick-starts a residual agent from another reference
controller, :mod:`slippery_biped_env.agents.curves` draws a run's learning curves.
"""

import warnings

from slippery_biped_env.agents.exported import ShippedAgent, shipped_agents
from slippery_biped_env.agents.reference import ReferencePolicy

__all__ = ["ReferencePolicy", "ShippedAgent", "shipped_agents"]

if __name__ == "agents":  # through the checkout's top-level link, by the name it had before 0.5
    warnings.warn(
        "the agents package is slippery_biped_env.agents: `agents` is taken on the package index "
        "by an unrelated project, so it is not installed under that name. Importing it as "
        "`agents` from a checkout is deprecated, and gives a second copy of the modules imported "
        "that way",
        DeprecationWarning,
        stacklevel=2,
    )
