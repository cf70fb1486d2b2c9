"""Robot models: MJCF files shipped with the package and the one way to load them.

The MJCF file is the single source of every mass, length and inertia. Everything downstream (the
symbolic dynamics, the simulator, the MuJoCo backend, rendering) reads the compiled ``MjModel``
returned here instead of repeating numbers.
"""

from __future__ import annotations

from pathlib import Path

import mujoco

__all__ = ["ROBOTS", "load_model", "model_path"]

_MODEL_DIR = Path(__file__).resolve().parent

#: Robots shipped with the package, by name, with the path of their MJCF file.
ROBOTS: dict[str, Path] = {
    "amber3m": _MODEL_DIR / "amber3m" / "amber3m.xml",
}


def model_path(robot: str | Path) -> Path:
    """Path of an MJCF file: a shipped robot's name, or a path to any MJCF file."""
    if isinstance(robot, str) and robot in ROBOTS:
        return ROBOTS[robot]
    path = Path(robot)
    if path.suffix.lower() != ".xml" or not path.is_file():
        known = ", ".join(sorted(ROBOTS))
        raise ValueError(
            f"unknown robot {str(robot)!r}: give one of the shipped robots ({known}) "
            "or the path of an existing MJCF .xml file"
        )
    return path


def load_model(robot: str | Path = "amber3m") -> mujoco.MjModel:
    """Compile a robot's MJCF file into an ``MjModel``."""
    return mujoco.MjModel.from_xml_path(str(model_path(robot)))
