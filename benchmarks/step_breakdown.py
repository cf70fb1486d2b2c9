"""Where one ``SlipperyBiped-v2`` step goes: inclusive wall time per step of its main parts.

Times the env's own steps in five settings: dry ground and ice with a zero residual; ice with
random residuals, drawn uniformly from the whole action box (the legs touch down often and the
feet's modes are decided again and again: the event path at its most frequent); the setting
``benchmarks/bench_train.py`` trains in, friction drawn per episode from [0.05, 1] and residuals
drawn as residual PPO's initial policy draws them (a zero mean, its initial standard deviation,
clipped to the box), whose cost per step bounds that benchmark's ratio; and the same policy on
the slippery end of that range alone, friction from [0.05, 0.1]. There the feet stick and slip
in turn under the policy's noise (mostly the stance foot in double support), a third or more of
the periods hold an event, and the event path is most of the step: the regime an agent for
low friction trains in, which the other settings do not show.

A timer goes around each part listed in :data:`PARTS`: the physics backend's advance and
snapshot, the features' call, the info, the observation and the reward, and inside the advance
the sample chain's compiled call and the transitions at events. Times are inclusive, so nested
parts overlap: the chain's call is inside the advance. Every timer adds a fraction of a
microsecond, so the parts' sum runs a little over the untimed step, which is printed beside it.
The parts are timed inside the step, where each costs more than in a loop of its own (a loop of
its own keeps its code and data in the caches).

A second table per setting replays the periods that held an event (from their saved states,
``get_state`` / ``set_state``, with their actions) and gives what such a period costs, and in
what: the impact decision, the contact decision after it and the located step.

Run: ``PYTHONPATH=. python benchmarks/step_breakdown.py [--steps 3000]``.
"""

from __future__ import annotations

import argparse
import collections
import functools
import time
from collections.abc import Callable
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from bench_env import LOW_FRICTION, initial_policy_std, policy_noise  # (this folder's)
from bench_train import AGENT as TRAINED_AGENT  # (this folder's: the training it times)
from bench_train import ENVS as TRAINED_ENVS

import slippery_biped_env  # noqa: F401  (registers the envs)
from slippery_biped_env.dynamics import CompiledFunction
from slippery_biped_env.envs import LATEST_ENV_ID
from slippery_biped_env.envs.hybrid_backend import HybridBackend
from slippery_biped_env.envs.physics import WalkerPhysics
from slippery_biped_env.envs.slippery_biped import SlipperyBipedEnv
from slippery_biped_env.envs.task import WalkingTask
from slippery_biped_env.hybrid import advancing, sample_chain, stepping, transitions

#: (label, owner, attribute) of every part timed.
PARTS: tuple[tuple[str, Any, str], ...] = (
    ("env step (unwrapped)", SlipperyBipedEnv, "step"),
    ("  backend advance", HybridBackend, "advance"),
    ("    sample chains (whole)", sample_chain.SampleChains, "run"),
    ("    compiled calls (all)", CompiledFunction, "evaluate"),
    ("    located steps", stepping.EventStepper, "advance"),
    ("    transitions", transitions.TransitionRules, "handle"),
    ("      impact decision", transitions, "choose_impact"),
    ("      contact decision", transitions.TransitionRules, "resolve_contacts"),
    ("    new-input mode checks", advancing.AdvanceLoop, "settle_contacts"),
    ("  features and task values", WalkerPhysics, "evaluate_at"),
    ("  snapshot", HybridBackend, "snapshot"),
    ("  info", SlipperyBipedEnv, "_info"),
    ("  observation", SlipperyBipedEnv, "_observation"),
    ("  reward terms", WalkingTask, "reward_terms"),
)


class Timers:
    """Accumulated seconds and calls per part, while installed (:meth:`install`)."""

    def __init__(self) -> None:
        self.seconds: collections.Counter[str] = collections.Counter()
        self.calls: collections.Counter[str] = collections.Counter()
        self._originals: list[tuple[Any, str, Callable]] = []

    def install(self) -> None:
        for label, owner, name in PARTS:
            original = getattr(owner, name)
            self._originals.append((owner, name, original))
            setattr(owner, name, self._timed(label, original))

    def remove(self) -> None:
        for owner, name, original in reversed(self._originals):
            setattr(owner, name, original)
        self._originals.clear()

    def clear(self) -> None:
        self.seconds.clear()
        self.calls.clear()

    def _timed(self, label: str, function: Callable) -> Callable:
        seconds, calls, clock = self.seconds, self.calls, time.perf_counter

        @functools.wraps(function)
        def timed(*args: Any, **kwargs: Any) -> Any:
            start = clock()
            try:
                return function(*args, **kwargs)
            finally:
                seconds[label] += clock() - start
                calls[label] += 1

        return timed  # (a plain function: on a class it binds as the method did)


def _print(title: str, timers: Timers, count: int, untimed_us: float) -> None:
    print(f"{title}: {untimed_us:.1f} us per step untimed")
    for label, *_ in PARTS:
        if timers.calls[label]:
            per = timers.seconds[label] / count * 1e6
            print(f"  {label:32s} {per:8.1f} us  ({timers.calls[label] / count:.2f} calls)")


class Setting(NamedTuple):
    """One setting timed: its label, the env's friction and the residual actions' draw."""

    label: str
    friction: float | tuple[float, float]
    draw: Callable[[np.random.Generator, int], np.ndarray]  # (generator, steps) -> actions


def _uniform(half_width: float) -> Callable[[np.random.Generator, int], np.ndarray]:
    """Residuals drawn uniformly from +-``half_width`` (a fraction of the action box)."""
    return lambda rng, steps: rng.uniform(-half_width, half_width, (steps, 4))


def _initial_policy(rng: np.random.Generator, steps: int) -> np.ndarray:
    """``bench_train.py``'s agent's actions before any update: zero mean, its initial standard
    deviation (from the agents' table), clipped to the box as SB3 clips them."""
    return policy_noise(rng, initial_policy_std(), (steps, 4))


#: The friction range of ``bench_train.py``'s env (its action mode is the default, residual).
TRAINING_FRICTION = TRAINED_ENVS[LATEST_ENV_ID]["friction"]
#: The settings timed.
SETTINGS = (
    Setting("mu = 1.0", 1.0, _uniform(0.0)),
    Setting("mu = 0.05", 0.05, _uniform(0.0)),
    Setting("mu = 0.053, random residuals (+-1.0)", 0.053, _uniform(1.0)),
    Setting(
        f"training: mu from {list(TRAINING_FRICTION)}, {TRAINED_AGENT}'s initial policy",
        TRAINING_FRICTION,
        _initial_policy,
    ),
    Setting(
        f"low-friction training: mu from {list(LOW_FRICTION)}, {TRAINED_AGENT}'s initial policy",
        LOW_FRICTION,
        _initial_policy,
    ),
)


def breakdown(setting: Setting, steps: int) -> None:
    env = gym.make(LATEST_ENV_ID, friction=setting.friction)
    walker: Any = env.unwrapped
    env.reset(seed=0)
    actions = setting.draw(np.random.default_rng(0), steps)
    zero = np.zeros(env.action_space.shape)
    for _ in range(100):  # (past the start)
        env.step(zero)
    saved, events = walker.get_state(), []
    for action in actions:  # (the periods with an event, to replay below)
        state = walker.get_state()
        *_, terminated, truncated, info = env.step(action)
        if info["events"]:
            events.append((state, action))
        if terminated or truncated:
            env.reset()
    walker.set_state(saved)
    start = time.perf_counter()
    for action in actions:
        *_, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    untimed = (time.perf_counter() - start) / steps * 1e6
    timers = Timers()
    timers.install()
    try:
        walker.set_state(saved)
        for action in actions:
            *_, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        _print(f"{setting.label}, every step", timers, steps, untimed)
        if events:
            timers.remove()
            start = time.perf_counter()
            for state, action in events:
                walker.set_state(state)
                env.step(action)
            per_event = (time.perf_counter() - start) / len(events) * 1e6
            timers.install()
            timers.clear()
            for state, action in events:
                walker.set_state(state)
                env.step(action)
            share = len(events) / steps
            _print(
                f"{setting.label}, the {len(events)} periods with an event ({share:.1%} of them)",
                timers,
                len(events),
                per_event,
            )
    finally:
        timers.remove()
        env.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000, help="env steps per setting")
    args = parser.parse_args()
    if args.steps < 1:
        parser.error("--steps must be at least 1")
    for setting in SETTINGS:
        breakdown(setting, args.steps)


if __name__ == "__main__":
    main()
