"""Gymnasium environments; importing ``slippery_biped_env`` registers ``SlipperyBiped-v0``."""

from gymnasium.envs.registration import register, registry

__all__ = ["ENV_ID", "MAX_EPISODE_STEPS"]

ENV_ID = "SlipperyBiped-v0"
#: 30 s at the default 10 ms control period: 30 or more walking steps at the paper's speeds.
MAX_EPISODE_STEPS = 3000

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="slippery_biped_env.envs.slippery_biped:SlipperyBipedEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )
