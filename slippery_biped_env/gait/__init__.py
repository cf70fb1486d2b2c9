"""Gait design: the collocation problem, its solution as a Gait, the shipped library, stability."""

from slippery_biped_env.gait.gait import Gait, GaitFileError, OrbitPhase
from slippery_biped_env.gait.library import (
    LIBRARY_DIR,
    PAPER_SPEEDS_MPS,
    available_gaits,
    gait_path,
    load_gait,
    shipped_gaits,
    user_gait_directory,
)
from slippery_biped_env.gait.poincare import PoincareMap, StabilityResult, analyse_gait
from slippery_biped_env.gait.problem import GaitProblem, Phase
from slippery_biped_env.gait.solve import GaitOptimizationError, solve_gait

__all__ = [
    "LIBRARY_DIR",
    "PAPER_SPEEDS_MPS",
    "Gait",
    "GaitFileError",
    "GaitOptimizationError",
    "GaitProblem",
    "OrbitPhase",
    "Phase",
    "PoincareMap",
    "StabilityResult",
    "analyse_gait",
    "available_gaits",
    "gait_path",
    "load_gait",
    "shipped_gaits",
    "solve_gait",
    "user_gait_directory",
]
