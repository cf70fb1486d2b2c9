"""Rigid-body dynamics of planar bipeds, built symbolically from a compiled ``MjModel``."""

from slippery_biped_env.dynamics.biped import BipedDynamics, DynamicsTerms, FootTerms
from slippery_biped_env.dynamics.compiled import CompiledFunction, compile_to_c
from slippery_biped_env.dynamics.labelling import StanceLabelling, stance_labellings
from slippery_biped_env.dynamics.planar_tree import ModelError, PlanarTree
from slippery_biped_env.dynamics.symbolic import FootKinematics, SymbolicDynamics

__all__ = [
    "BipedDynamics",
    "CompiledFunction",
    "DynamicsTerms",
    "FootKinematics",
    "FootTerms",
    "ModelError",
    "PlanarTree",
    "StanceLabelling",
    "SymbolicDynamics",
    "compile_to_c",
    "stance_labellings",
]
