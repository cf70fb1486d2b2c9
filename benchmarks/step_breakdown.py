"""Where one ``SlipperyBiped-v2`` step goes: inclusive wall time per step of its main parts.

Times the env's own steps in three settings: dry ground and ice with a zero residual, and ice
with random residuals. The last draws them uniformly from the whole action box, as an untrained
policy acts: the legs touch down often and the feet's modes are decided again and again, the
event path that dominates training on slippery ground. A timer goes around each part listed in
:data:`PARTS`: the physics backend's advance and snapshot, the features' call, the info, the
observation and the reward, and inside the advance the sample chain's compiled call and the
transitions at events. Times are inclusive, so nested parts overlap: the chain's call is inside
the advance. Every timer adds a fraction of a microsecond, so the parts' sum runs a little over
the untimed step, which is printed beside it. The parts are timed inside the step, where each
costs more than in a loop of its own (a loop of its own keeps its code and data in the caches).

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
from typing import Any

import gymnasium as gym
import numpy as np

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
    ("  features and task values", WalkerPhysics, "evaluate"),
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


#: The settings timed: (mu, residual actions drawn from +-this part of the action box).
SETTINGS = ((1.0, 0.0), (0.05, 0.0), (0.053, 1.0))


def breakdown(mu: float, residual: float, steps: int) -> None:
    env = gym.make(LATEST_ENV_ID, friction=mu)
    walker: Any = env.unwrapped
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-residual, residual, (steps, 4))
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
    setting = f"mu = {mu}" + (f", random residuals (+-{residual})" if residual else "")
    timers = Timers()
    timers.install()
    try:
        walker.set_state(saved)
        for action in actions:
            *_, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        _print(f"{setting}, every step", timers, steps, untimed)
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
                f"{setting}, the {len(events)} periods with an event ({share:.1%} of them)",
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
    for mu, residual in SETTINGS:
        breakdown(mu, residual, args.steps)


if __name__ == "__main__":
    main()
