"""The walking task's per-step values, compiled with the features (one call per step): the
observation's entries are the features they name, and each fall test fires where its reason holds,
first reason first."""

from __future__ import annotations

import numpy as np
import pytest

from slippery_biped_env.control.virtual_constraints import phase_fraction
from slippery_biped_env.envs.physics import WalkerPhysics
from slippery_biped_env.envs.task import FALL_REASONS, RewardWeights, WalkingTask

PHASE_RANGE = (-0.2, 0.3)


class _Backend:
    """Just what WalkerPhysics reads of a backend: the biped and its state."""

    def __init__(self, biped, stance_leg: str):
        self.biped, self.stance_leg = biped, stance_leg
        self.q, self.qd = np.zeros(biped.n), np.zeros(biped.n)


@pytest.fixture(scope="module")
def task() -> WalkingTask:
    return WalkingTask(nominal_speed_mps=0.3, weights=RewardWeights())


def _physics(amber, task, stance_leg: str) -> tuple[WalkerPhysics, _Backend]:
    backend = _Backend(amber, stance_leg)
    return WalkerPhysics(backend, PHASE_RANGE, task_outputs=task.outputs), backend  # type: ignore[arg-type]


def _standing(amber, backend: _Backend) -> None:
    """Upright, knees slightly bent, the hip at its height over the stance foot."""
    backend.q[:] = 0.0
    backend.q[[4, 6]] = 0.2  # knees
    backend.qd[:] = np.linspace(-0.5, 0.5, amber.n)
    foot = amber.evaluate(backend.q, backend.qd).feet[backend.stance_leg].position
    backend.q[1] -= foot[1]  # the stance foot on the ground


@pytest.mark.parametrize("stance_leg", ["left", "right"])
def test_the_observation_is_the_features_it_names(amber, task, stance_leg):
    physics, backend = _physics(amber, task, stance_leg)
    _standing(amber, backend)
    features, values = physics.evaluate()
    observed = values[: task.observation_size(physics)]
    q_s, qd_s = features.q_stance, features.qd_stance
    expected = [
        features.hip[1],
        *q_s[2:],
        *features.hip_velocity,
        *qd_s[2:],
        phase_fraction(features.phase_position, *PHASE_RANGE),
        1.0 if stance_leg == "left" else -1.0,
    ]
    np.testing.assert_array_equal(observed, expected)
    assert task.fall_reason(values[len(observed) :].tolist()) is None


@pytest.mark.parametrize("stance_leg", ["left", "right"])
def test_each_fall_test_fires_where_its_reason_holds(amber, task, stance_leg):
    physics, backend = _physics(amber, task, stance_leg)
    size = task.observation_size(physics)
    stance_knee = 4 if stance_leg == "left" else 6

    def reason_after(change) -> str | None:
        _standing(amber, backend)
        change(backend.q)
        return task.fall_reason(physics.evaluate()[1][size:].tolist())

    def crouch(q):
        q[1] -= 0.35  # the hip (0.86 m standing) below 0.55 m, the knees still above ground

    def pitch(q):
        q[2] = 0.7

    def bent_knee(q):
        q[stance_knee] = 1.6  # past the knee's range, nothing else amiss

    def sunk(q):
        q[1] -= 1.0  # everything below the ground: the first reason in the order wins

    assert reason_after(crouch) == "hip_too_low"
    assert reason_after(pitch) == "torso_pitch"
    assert reason_after(bent_knee) == "joint_limit"
    assert reason_after(sunk) == FALL_REASONS[0]


def test_fall_reason_takes_the_first_that_holds(task):
    assert task.fall_reason([0.0] * len(FALL_REASONS)) is None
    assert task.fall_reason([0.0, 1.0, 0.0, 1.0, 1.0]) == "torso_pitch"
    assert task.fall_reason([0.0, 0.0, 0.0, 0.0, 1.0]) == "joint_limit"
