"""Gymnasium environments; importing ``slippery_biped_env`` registers ``SlipperyBiped-v0``,
``SlipperyBiped-v1`` (v0 with a reward that tracks the gait's nominal speed instead of paying for
progress) and ``SlipperyBiped-v2`` (v1 with the reference controller sampled at a fixed rate, as
on hardware); see the env's Version History. Each also has a vector entry point
(:mod:`.vector`): ``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``."""

from gymnasium.envs.registration import register, registry

__all__ = [
    "DEFAULT_CONTROL_PERIOD_S",
    "DEFAULT_REFERENCE_RATE_HZ",
    "ENV_ID",
    "EPISODE_SECONDS",
    "LATEST_ENV_ID",
    "MAX_EPISODE_STEPS",
    "V1_ENV_ID",
    "V1_KWARGS",
    "V2_KWARGS",
]

ENV_ID = "SlipperyBiped-v0"
V1_ENV_ID = "SlipperyBiped-v1"
#: The newest version: the one to train new agents on.
LATEST_ENV_ID = "SlipperyBiped-v2"
#: s per env step, the env's default ``control_period``.
DEFAULT_CONTROL_PERIOD_S = 0.01
#: s, an episode's length (its time limit): 30 or more walking steps at the paper's speeds. The
#: harness, the gait library's ranges and the cards measure episodes of this length.
EPISODE_SECONDS = 30.0
#: The registered time limit: :data:`EPISODE_SECONDS` at the default control period.
MAX_EPISODE_STEPS = round(EPISODE_SECONDS / DEFAULT_CONTROL_PERIOD_S)

#: v1's defaults that differ from v0's: speed tracking replaces progress in the reward.
V1_KWARGS = {"progress_reward_weight": 0.0, "speed_tracking_reward_weight": 1.0}
#: Hz, v2's sampled reference controller (chosen by measurement: see the env's docstring).
DEFAULT_REFERENCE_RATE_HZ = 1000.0
#: v2's defaults that differ from v0's: v1's reward, and the reference controller sampled.
V2_KWARGS = {**V1_KWARGS, "reference_rate": DEFAULT_REFERENCE_RATE_HZ}

#: ``gym.make_vec(..., vectorization_mode="vector_entry_point")``: N robots in one VectorEnv.
_VECTOR_ENTRY_POINT = "slippery_biped_env.envs.vector:SlipperyBipedVectorEnv"

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="slippery_biped_env.envs.slippery_biped:SlipperyBipedEnv",
        vector_entry_point=_VECTOR_ENTRY_POINT,
        max_episode_steps=MAX_EPISODE_STEPS,
    )
for _id, _kwargs in ((V1_ENV_ID, V1_KWARGS), (LATEST_ENV_ID, V2_KWARGS)):
    if _id not in registry:
        register(
            id=_id,
            entry_point="slippery_biped_env.envs.slippery_biped:SlipperyBipedEnv",
            vector_entry_point=_VECTOR_ENTRY_POINT,
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs=_kwargs,
        )
