"""The shipped gait library: solved gaits stored as JSON next to this module, loadable by name."""

from __future__ import annotations

from pathlib import Path

from slippery_biped_env.gait.gait import Gait
from slippery_biped_env.gait.problem import GaitProblem

__all__ = [
    "FAMILIES",
    "LIBRARY_DIR",
    "PAPER_SPEEDS_MPS",
    "available_gaits",
    "gait_path",
    "load_gait",
    "shipped_problem",
]

LIBRARY_DIR = Path(__file__).resolve().parent / "library"

#: The treadmill speeds of the paper's experiments.
PAPER_SPEEDS_MPS = (0.26, 0.30, 0.38, 0.42)

#: The gait families that ship, one gait per paper speed each.
FAMILIES = ("sticky", "slippery")


def shipped_problem(
    family: str, speed: float, mu: float | None = None, intervals: int = 32
) -> GaitProblem:
    """The problem a shipped gait solves: sticky (design mu 1.0) or slippery (design mu 0.1,
    3 cm slip per step; its slip phase gets half the intervals of the stick phase)."""
    if family == "sticky":
        return GaitProblem.sticky(speed, design_mu=1.0 if mu is None else mu, intervals=intervals)
    if family == "slippery":
        return GaitProblem.slippery(
            speed,
            design_mu=0.1 if mu is None else mu,
            intervals=(max(2, intervals // 2), intervals),
        )
    raise ValueError(f"unknown gait family {family!r}: choose one of {FAMILIES}")


def available_gaits() -> list[str]:
    """Names of the shipped gaits, e.g. ``sticky-0.30``."""
    return sorted(path.stem for path in LIBRARY_DIR.glob("*.json"))


def gait_path(name_or_path: str | Path) -> Path:
    """The file of a shipped gait's name, or an existing gait file's path."""
    if isinstance(name_or_path, str) and name_or_path in available_gaits():
        return LIBRARY_DIR / f"{name_or_path}.json"
    path = Path(name_or_path)
    if path.suffix == ".json" and path.is_file():
        return path
    raise ValueError(
        f"unknown gait {str(name_or_path)!r}: give a gait file's path or one of "
        f"{', '.join(available_gaits()) or '(none shipped)'}"
    )


def load_gait(name_or_path: str | Path) -> Gait:
    """Load a shipped gait by name, or any gait file by path."""
    return Gait.load(gait_path(name_or_path))
