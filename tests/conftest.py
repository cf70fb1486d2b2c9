"""Shared fixtures: the robots every physics test runs on."""

from __future__ import annotations

import os
from pathlib import Path

# Rendering tests run headless: MuJoCo picks its GL backend when it is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

from slippery_biped_env.dynamics import BipedDynamics

TEST_MODELS = Path(__file__).parent / "models"

#: AMBER-3M as shipped, and RABBIT as a second, differently written planar biped.
ROBOTS = {"amber3m": "amber3m", "rabbit": TEST_MODELS / "rabbit.xml"}


@pytest.fixture(scope="session", autouse=True)
def _sb3_logs_in_pytest_tmp(tmp_path_factory: pytest.TempPathFactory):
    """stable-baselines3 makes a ``SB3-<date>`` log folder in the system temp directory for
    every model without a log folder of its own: keep those under pytest's tmp paths."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3-logs")))
        yield


@pytest.fixture(scope="session", params=sorted(ROBOTS))
def biped(request: pytest.FixtureRequest) -> BipedDynamics:
    return BipedDynamics.from_robot(ROBOTS[request.param])


@pytest.fixture(scope="session")
def amber() -> BipedDynamics:
    return BipedDynamics.from_robot("amber3m")


def random_states(n_dof: int, count: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """States spread well beyond a walking gait: angles in +-pi, velocities of a few rad/s."""
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-np.pi, np.pi, n_dof), rng.normal(0.0, 3.0, n_dof)) for _ in range(count)]
