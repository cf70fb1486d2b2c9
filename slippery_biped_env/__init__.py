"""slippery_biped_env: bipedal walking on slippery ground (Ma, Or and Ames, AMBER-3M).

Layout, dependencies pointing one way: ``model`` (MJCF robots) -> ``dynamics`` (symbolic rigid-body
model, compiled evaluation) -> ``hybrid`` (stick/slip simulator) -> ``control`` (HZD controllers) ->
``gait`` (optimiser, library, stability) -> ``envs`` (``SlipperyBiped-v0`` to ``-v2``, registered on
import) -> ``agents`` (the reference policy, the residual and plain RL agents, the shipped
checkpoints) -> ``evaluation`` (the harness behind ``eval.py``). ``agents`` and ``evaluation`` pull
in torch and stable-baselines3, so importing this package does not import them. ``atomic`` (files
and folders written whole or not at all) imports none of them, so every layer writes through it.

``agents`` and ``evaluation`` live here, not at the top level, because both names are taken on
the package index by unrelated projects: installed at the top level, either would overwrite or be
overwritten by them. The checkout's top-level ``agents/`` says so and points here.
"""

from slippery_biped_env import envs as _envs  # noqa: F401  (registers the envs)

__version__ = "0.5.0"
__all__ = ["__version__"]
