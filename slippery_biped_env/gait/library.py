"""The shipped gait library: solved gaits stored as JSON next to this module, loadable by name."""

from __future__ import annotations

from pathlib import Path

from slippery_biped_env.gait.gait import Gait

__all__ = ["LIBRARY_DIR", "PAPER_SPEEDS_MPS", "available_gaits", "gait_path", "load_gait"]

LIBRARY_DIR = Path(__file__).resolve().parent / "library"

#: The treadmill speeds of the paper's experiments.
PAPER_SPEEDS_MPS = (0.26, 0.30, 0.38, 0.42)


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
