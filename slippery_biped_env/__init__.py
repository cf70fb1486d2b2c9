"""slippery_biped_env: bipedal walking on slippery ground (Ma, Or and Ames, AMBER-3M).

Layout, dependencies pointing one way: ``model`` (MJCF robots) -> ``dynamics`` (symbolic rigid-body
model, compiled evaluation) -> ``hybrid`` (stick/slip simulator) -> ``control`` (HZD controllers)
-> ``gait`` (optimiser, library, stability) -> ``envs`` (``SlipperyBiped-v0`` and ``-v1``,
registered on import). ``atomic`` (files and folders written whole or not at all) imports none of
them, so every layer, and ``agents`` and ``evaluation``, write through it.
"""

from slippery_biped_env import envs as _envs  # noqa: F401  (registers the envs)

__version__ = "0.4.0"
__all__ = ["__version__"]
