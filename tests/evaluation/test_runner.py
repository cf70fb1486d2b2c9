"""One episode -> one row: the metrics of the runner, on a scripted env and on the real one."""

from __future__ import annotations

import math
import signal
import time
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

from slippery_biped_env.agents import ReferencePolicy
from slippery_biped_env.evaluation import episode, runner
from slippery_biped_env.evaluation.runner import make_env, run_episode
from slippery_biped_env.evaluation.sweep import EpisodeSpec, frozen_kwargs


class ScriptedWalker(gym.Env):
    """Moves the hip at a fixed speed, costs 2 J of positive work per step, steps every 50."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (3,))
    action_space = gym.spaces.Box(-1.0, 1.0, (4,))

    def __init__(self, speed_mps: float, steps: int = 300, fall_at: int | None = None):
        self.speed, self.limit, self.fall_at = speed_mps, steps, fall_at
        self.control_period = 0.01
        self.gait = SimpleNamespace(analysis={"total_mass_kg": 20.0, "gravity_mps2": 10.0})

    def _info(self, **extra):
        return {
            "x_position": 1.0 + self.speed * self.t * self.control_period,
            "slip_distance": 0.001 * self.t,
            "steps_walked": self.t // 50,
            "positive_work": 2.0,
            "termination_reason": None,
            "mu": 0.2,
        } | extra

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(3, dtype=np.float32), self._info(positive_work=0.0)

    def step(self, action):
        self.t += 1
        fell = self.fall_at is not None and self.t >= self.fall_at
        reason = "hip_too_low" if fell else None
        return (
            np.zeros(3, dtype=np.float32),
            0.0,
            fell,
            self.t >= self.limit,
            self._info(termination_reason=reason),
        )


def _spec(nominal_mps: float = 0.3) -> EpisodeSpec:
    return EpisodeSpec("reference-sticky", "pd", "sticky-0.30", 0.2, 0, nominal_mps, ())


def _run(env: gym.Env, transient_s: float = 1.0):
    return run_episode(env, ReferencePolicy(), _spec(), transient_s)


def test_forward_episode_measures_mcot_over_the_steady_window():
    row = _run(ScriptedWalker(0.3))
    assert row.walked and row.termination_reason == "time_limit" and not row.fell
    assert row.distance_m == pytest.approx(0.9) and row.mean_speed_mps == pytest.approx(0.3)
    # Steady window: steps 101-300, 200 steps of 2 J over 0.6 m, weight 200 N.
    assert row.mcot_plus == pytest.approx(400.0 / (200.0 * 0.6))
    assert row.slip_per_step_m == pytest.approx(0.2 / 4)  # 0.2 m over steps 2..6


@pytest.mark.parametrize("speed_mps", [0.0, -0.05])
def test_in_place_or_backward_episode_has_nan_mcot_and_does_not_walk(speed_mps):
    row = _run(ScriptedWalker(speed_mps))
    assert row.termination_reason == "time_limit"  # it survived ...
    assert not row.walked  # ... but did not walk
    assert math.isnan(row.mcot_plus)  # undefined, never a perfect 0


def test_slow_survivor_and_fast_faller_do_not_walk():
    assert not _run(ScriptedWalker(0.149)).walked  # below half of 0.3 m/s
    fallen = _run(ScriptedWalker(0.5, fall_at=150))
    assert fallen.fell and not fallen.walked and fallen.termination_reason == "hip_too_low"
    short = _run(ScriptedWalker(0.5, fall_at=50))  # ended inside the transient
    assert math.isnan(short.mcot_plus) and math.isnan(short.slip_per_step_m)


def test_real_env_episode_row_is_consistent():
    kwargs = {"gait": "slippery-0.30", "reference_controller": "io"}
    env = make_env(kwargs, 2.0)
    spec = EpisodeSpec(
        "reference-slippery", "io", "slippery-0.30", 0.1, 3, 0.3, frozen_kwargs(kwargs)
    )
    first = run_episode(env, ReferencePolicy(), spec, 0.5)
    again = run_episode(env, ReferencePolicy(), spec, 0.5)  # env reused
    fresh_env = make_env(kwargs, 2.0)
    fresh = run_episode(fresh_env, ReferencePolicy(), spec, 0.5)
    for row in (again, fresh):
        assert row.distance_m == first.distance_m and row.mcot_plus == first.mcot_plus
    assert first.walked and first.steps_walked >= 2 and 0.01 < first.slip_per_step_m < 0.06
    assert first.mcot_plus > 0
    env.close(), fresh_env.close()


class HangingWalker(ScriptedWalker):
    """A step that never returns in time: a stuck simulator, spinning."""

    def step(self, action):
        if self.t == 20:
            until = time.process_time() + 5.0
            while time.process_time() < until:
                pass
        return super().step(action)


def test_a_hung_env_step_ends_the_episode_as_a_fault(monkeypatch):
    monkeypatch.setattr(episode, "STEP_TIMEOUT_S", 0.2)  # the one episode loop's alarm
    started = time.perf_counter()
    row = _run(HangingWalker(0.3))
    assert time.perf_counter() - started < 2.0  # interrupted, not waited for
    assert row.termination_reason == runner.STEP_TIMEOUT and not row.walked and not row.fell
    assert row.faulted and row.distance_m == pytest.approx(0.3 * 0.2)  # 20 steps were taken
    assert signal.getsignal(signal.SIGPROF) is signal.SIG_DFL  # the alarm is put back
