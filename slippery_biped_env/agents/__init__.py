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

from slippery_biped_env.agents.exported import ShippedAgent, shipped_agents
from slippery_biped_env.agents.reference import ReferencePolicy

__all__ = ["ReferencePolicy", "ShippedAgent", "shipped_agents"]
