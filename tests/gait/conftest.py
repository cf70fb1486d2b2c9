"""The cold-start optimisation that several gait tests check, solved once per session."""

from __future__ import annotations

import pytest

from slippery_biped_env.gait import Gait, GaitProblem, solve_gait


@pytest.fixture(scope="session")
def sticky_problem() -> GaitProblem:
    return GaitProblem.sticky(0.30, intervals=32)


@pytest.fixture(scope="session")
def cold_sticky_gait(amber, sticky_problem) -> Gait:
    """sticky-0.30 from the cold start."""
    return solve_gait(sticky_problem, biped=amber, verbose=False)
