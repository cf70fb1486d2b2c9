"""Gymnasium environments; importing ``slippery_biped_env`` registers ``SlipperyBiped-v0`` and
``SlipperyBiped-v1`` (v0 with a reward that tracks the gait's nominal speed instead of paying for
progress; see the env's Version History)."""

from gymnasium.envs.registration import register, registry

__all__ = ["ENV_ID", "LATEST_ENV_ID", "MAX_EPISODE_STEPS", "V1_KWARGS"]

ENV_ID = "SlipperyBiped-v0"
#: The newest version: the one to train new agents on.
LATEST_ENV_ID = "SlipperyBiped-v1"
#: 30 s at the default 10 ms control period: 30 or more walking steps at the paper's speeds.
MAX_EPISODE_STEPS = 3000

#: v1's defaults that differ from v0's: speed tracking replaces progress in the reward.
V1_KWARGS = {"progress_reward_weight": 0.0, "speed_tracking_reward_weight": 1.0}

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="slippery_biped_env.envs.slippery_biped:SlipperyBipedEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )
if LATEST_ENV_ID not in registry:
    register(
        id=LATEST_ENV_ID,
        entry_point="slippery_biped_env.envs.slippery_biped:SlipperyBipedEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
        kwargs=V1_KWARGS,
    )
