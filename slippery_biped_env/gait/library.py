"""The gait library: solved gaits stored as JSON, loadable by name.

The shipped gaits live next to this module and are package data (they are in every wheel). Gaits
a user solves or rebuilds go to a user directory instead (never into the installed package):
``$SLIPPERY_BIPED_GAITS``, else ``$XDG_DATA_HOME/slippery_biped_env/gaits``, else
``~/.local/share/slippery_biped_env/gaits``. Names resolve to the shipped gaits first, so that
``SlipperyBiped-v0`` means the same gait on every machine; a user gait whose name does not ship
loads by name too, and any gait file loads by its path.
"""

from __future__ import annotations

import os
from pathlib import Path

from slippery_biped_env.gait.gait import Gait
from slippery_biped_env.gait.problem import GaitProblem

__all__ = [
    "DESIGN_MU",
    "FAMILIES",
    "INDEX_PATH",
    "LIBRARY_DIR",
    "PAPER_SPEEDS_MPS",
    "available_gaits",
    "gait_path",
    "load_gait",
    "shipped_gaits",
    "shipped_problem",
    "user_gait_directory",
]

LIBRARY_DIR = Path(__file__).resolve().parent / "library"
#: The library index: per shipped gait, controller and grid mu, the walk rate and the speed and
#: MCOT+ it settles to, with the package version, env and reference rate they were measured on
#: (figures of a simulator version: next to the gait files, not inside them).
#: ``benchmarks/gait_library.py --record`` writes it.
INDEX_PATH = LIBRARY_DIR / "index.json"

#: The treadmill speeds of the paper's experiments.
PAPER_SPEEDS_MPS = (0.26, 0.30, 0.38, 0.42)

#: The gait families that ship: one gait per paper speed each, and low-friction slippery gaits.
FAMILIES = ("sticky", "slippery")
#: Each family's default design friction (dry ground; the paper's lubricated floor).
DESIGN_MU = {"sticky": 1.0, "slippery": 0.1}


def shipped_problem(
    family: str, speed: float, mu: float | None = None, intervals: int = 32
) -> GaitProblem:
    """The problem a shipped gait solves: sticky (design mu 1.0) or slippery (design mu 0.1,
    3 cm slip per step; its slip phase gets half the intervals of the stick phase). A design mu
    other than the family's is part of the name: ``slippery-0.30-mu0.05``."""
    if family not in DESIGN_MU:
        raise ValueError(f"unknown gait family {family!r}: choose one of {FAMILIES}")
    design_mu = DESIGN_MU[family] if mu is None else float(mu)
    name = f"{family}-{speed:.2f}"
    if design_mu != DESIGN_MU[family]:
        name += f"-mu{design_mu:.2f}"
    if family == "sticky":
        return GaitProblem.sticky(speed, design_mu=design_mu, intervals=intervals, name=name)
    return GaitProblem.slippery(
        speed, design_mu=design_mu, intervals=(max(2, intervals // 2), intervals), name=name
    )


def user_gait_directory() -> Path:
    """Where rebuilt and user-solved gaits are written by default, and found by name."""
    if os.environ.get("SLIPPERY_BIPED_GAITS"):
        return Path(os.environ["SLIPPERY_BIPED_GAITS"])
    base = os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share"
    return Path(base) / "slippery_biped_env" / "gaits"


def _named(directory: Path) -> dict[str, Path]:
    try:
        return {
            path.stem: path
            for path in directory.glob("*.json")
            if path.is_file() and path.name != INDEX_PATH.name
        }
    except OSError:  # an unreadable user directory holds no gaits
        return {}


def _by_name() -> dict[str, Path]:
    """Every gait that loads by name: the user's, then the shipped ones over them."""
    return {**_named(user_gait_directory()), **_named(LIBRARY_DIR)}


def shipped_gaits() -> list[str]:
    """Names of the gaits that ship with the package (the same on every machine)."""
    return sorted(_named(LIBRARY_DIR))


def available_gaits() -> list[str]:
    """Names of the gaits that load by name (shipped, and the user's), e.g. ``sticky-0.30``."""
    return sorted(_by_name())


def gait_path(name_or_path: str | Path) -> Path:
    """The file of a gait's name (shipped first, then the user's), or a gait file's path."""
    named = _by_name()
    if isinstance(name_or_path, str) and name_or_path in named:
        return named[name_or_path]
    path = Path(name_or_path)
    if path.suffix == ".json" and path.is_file():
        return path
    raise ValueError(
        f"unknown gait {str(name_or_path)!r}: give a gait file's path or one of "
        f"{', '.join(sorted(named)) or '(none shipped)'}"
    )


def load_gait(name_or_path: str | Path) -> Gait:
    """Load a gait by name (see :func:`gait_path`), or any gait file by path."""
    return Gait.load(gait_path(name_or_path))
