"""The one episode loop: reset, act, step until the episode ends, and what it came to.

Everything that runs episodes runs them here: the harness's measured episodes
(:mod:`.runner`), the recorded rollouts of the plots and videos (:mod:`.rollouts`), the Minari
datasets (:mod:`.dataset`), the gait library's walkable ranges (:mod:`.gait_ranges`) and the
benchmarks. Each caller keeps its own accounting in the ``on_step`` hook (a steady window, a
recording, a dataset buffer) and reads the rest from the :class:`EpisodeRecord`.

A step that hangs is cut by a CPU-time alarm (:func:`step_alarm`) and ends the episode as
:data:`STEP_TIMEOUT`; the env is then in an unknown state, and the caller discards it.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from slippery_biped_env.evaluation.results import TIME_LIMIT
from slippery_biped_env.policy import Policy

__all__ = [
    "STEP_TIMEOUT",
    "STEP_TIMEOUT_S",
    "EpisodeRecord",
    "StepHook",
    "StepTimeout",
    "play_episode",
    "step_alarm",
]

#: ``termination_reason`` of an episode one of whose env steps used more than
#: :data:`STEP_TIMEOUT_S` of CPU time: the simulator hung. A 10 ms step normally takes well under
#: a millisecond; the simulator's own substep budget ends a runaway step as ``substep_budget``
#: within about 12 s (measured, on a loaded machine), and this guard is far above that so that
#: the named, deterministic fault always comes first. CPU time, not wall time, so that other
#: work on the machine cannot end an episode. The env is then discarded.
STEP_TIMEOUT = "step_timeout"
STEP_TIMEOUT_S = 60.0

#: Called after every env step: (steps so far, observation, action, reward, terminated,
#: truncated, info).
StepHook = Callable[[int, np.ndarray, Any, float, bool, bool, dict[str, Any]], None]


class StepTimeout(Exception):
    """Raised by the alarm inside a hung env step."""


def _expire(signum: int, frame: Any) -> None:
    raise StepTimeout


@contextmanager
def step_alarm() -> Iterator[Callable[[bool], None]]:
    """``arm(True)`` before a step, ``arm(False)`` after: SIGPROF interrupts a step that uses more
    than :data:`STEP_TIMEOUT_S` of this process's CPU time. Signals reach only the main thread;
    elsewhere steps are unguarded."""
    if threading.current_thread() is not threading.main_thread():
        yield lambda on: None
        return
    previous = signal.signal(signal.SIGPROF, _expire)

    def arm(on: bool) -> None:
        signal.setitimer(signal.ITIMER_PROF, STEP_TIMEOUT_S if on else 0.0)

    try:
        yield arm
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0.0)
        signal.signal(signal.SIGPROF, previous)


@dataclass
class EpisodeRecord:
    """How one episode went: its start, its last step, and how it ended."""

    start_observation: np.ndarray
    start_info: dict[str, Any]
    #: The last step's info (the start's, if the episode took no step).
    info: dict[str, Any]
    steps: int  # control periods taken
    control_period_s: float
    terminated: bool = False  # a fall or a physics fault (``info["termination_reason"]``)
    truncated: bool = False  # the env's time limit
    timed_out: bool = False  # a step hung (:data:`STEP_TIMEOUT`)
    total_reward: float = 0.0
    observation: np.ndarray = field(default_factory=lambda: np.zeros(0))  # the last one

    @property
    def termination_reason(self) -> str:
        """The env's reason for a terminated episode, :data:`STEP_TIMEOUT` for a hung step, and
        ``time_limit`` for one that survived (to its time limit, or to ``max_steps``)."""
        if self.timed_out:
            return STEP_TIMEOUT
        if self.terminated:
            return str(self.info["termination_reason"])
        return TIME_LIMIT

    @property
    def duration_s(self) -> float:
        return self.steps * self.control_period_s

    @property
    def distance_m(self) -> float:
        """Forward progress of the hip, start to last step, m."""
        return float(self.info["x_position"]) - float(self.start_info["x_position"])

    @property
    def mean_speed_mps(self) -> float:
        """Mean forward speed over the episode (NaN without a step)."""
        return self.distance_m / self.duration_s if self.steps else math.nan


def play_episode(
    env: gym.Env,
    policy: Policy,
    *,
    seed: int | None = None,
    options: dict[str, Any] | None = None,
    max_steps: int | None = None,
    on_reset: Callable[[np.ndarray, dict[str, Any]], None] | None = None,
    on_step: StepHook | None = None,
    action_dtype: Any = None,
    watchdog: bool = True,
) -> EpisodeRecord:
    """One episode of ``policy`` (deterministic) in ``env``, from ``env.reset(seed, options)``.

    It ends when the env terminates or truncates, after ``max_steps`` steps if given, or when a
    step hangs (with ``watchdog``, see :func:`step_alarm`). ``action_dtype`` casts each action
    before it is applied (a dataset then records exactly what was applied). The env's own
    errors, a start that cannot be made consistent included, propagate to the caller.
    """
    observation, start_info = env.reset(seed=seed, options=options)
    if on_reset is not None:
        on_reset(observation, start_info)
    base: Any = env.unwrapped
    record = EpisodeRecord(
        start_observation=observation,
        start_info=start_info,
        info=start_info,
        steps=0,
        control_period_s=float(base.control_period),
        observation=observation,
    )
    state, episode_start = None, np.ones((1,), dtype=bool)
    alarm = step_alarm() if watchdog else contextlib.nullcontext(lambda on: None)
    with alarm as arm:
        while max_steps is None or record.steps < max_steps:
            action, state = policy.predict(
                observation, state=state, episode_start=episode_start, deterministic=True
            )
            episode_start = np.zeros((1,), dtype=bool)
            if action_dtype is not None:
                action = np.asarray(action, dtype=action_dtype)
            try:
                arm(True)
                observation, reward, terminated, truncated, info = env.step(action)
                arm(False)
            except StepTimeout:
                record.timed_out = True
                break
            record.steps += 1
            record.info, record.observation = info, observation
            record.total_reward += float(reward)
            if on_step is not None:
                on_step(
                    record.steps, observation, action, float(reward), terminated, truncated, info
                )
            if terminated or truncated:
                record.terminated, record.truncated = bool(terminated), bool(truncated)
                break
    return record
