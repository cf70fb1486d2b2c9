"""One episode in, one result row out; and the per-process caches that make that cheap.

The env compiles its physics to C on first construction (cached on disk), and building one still
costs a few tenths of a second, so each worker process keeps the envs and policies it has built
and reuses them, resetting with the episode's seed and friction
(``reset(seed=..., options={"friction": mu})``). Everything an episode measures comes from the
env's public API: ``gym.make`` keyword arguments, observations and ``info`` keys.

Steady window: MCOT+ and slip per step are taken from ``transient_seconds`` after the start to the
episode's end (the start's transient left out, as the paper reports its steady state); walking,
distance and mean speed are over the whole episode.
"""

from __future__ import annotations

import math
import time
import warnings
from collections import OrderedDict
from typing import Any

import gymnasium as gym
import numpy as np

import slippery_biped_env  # noqa: F401  (registers the env)
from slippery_biped_env.envs import DEFAULT_CONTROL_PERIOD_S, LATEST_ENV_ID
from slippery_biped_env.envs.task import FALL_REASONS
from slippery_biped_env.evaluation.episode import (
    STEP_TIMEOUT,
    STEP_TIMEOUT_S,
    StepTimeout,
    play_episode,
    step_alarm,
)
from slippery_biped_env.evaluation.policies import Policy, load_policy
from slippery_biped_env.evaluation.results import TIME_LIMIT, EpisodeResult
from slippery_biped_env.evaluation.sweep import EpisodeSpec
from slippery_biped_env.gait.poincare import NoConsistentStart
from slippery_biped_env.metrics import mcot_plus, walks

__all__ = [
    "NO_CONSISTENT_START",
    "STEP_TIMEOUT",
    "STEP_TIMEOUT_S",
    "StepTimeout",
    "make_env",
    "run_chunk",
    "run_episode",
    "step_alarm",
]

#: ``termination_reason`` of an episode whose start the env could not make consistent with mu.
NO_CONSISTENT_START = "no_consistent_start"
_CACHE_SIZE = 24  # envs kept per worker process (the default sweep has 16 reference configs)
_envs: OrderedDict[tuple[Any, ...], gym.Env] = OrderedDict()
_policies: dict[tuple[str, tuple[Any, ...]], Policy] = {}


def make_env(
    kwargs: dict[str, Any], episode_seconds: float, env_id: str = LATEST_ENV_ID, **extra: Any
) -> gym.Env:
    """The env (the newest version by default) with these keyword arguments, truncated after
    ``episode_seconds``."""
    period = float(kwargs.get("control_period", DEFAULT_CONTROL_PERIOD_S))
    steps = max(1, round(episode_seconds / period))
    with warnings.catch_warnings():  # an older env version is evaluated on purpose
        warnings.filterwarnings("ignore", message=".*is out of date.*")
        return gym.make(
            env_id, max_episode_steps=steps, disable_env_checker=True, **kwargs, **extra
        )


def _cached(spec: EpisodeSpec, episode_seconds: float) -> tuple[gym.Env, Policy]:
    key = (spec.env_id, spec.env_kwargs, episode_seconds)
    env = _envs.pop(key, None)
    if env is None:
        env = make_env(dict(spec.env_kwargs), episode_seconds, spec.env_id)
        while len(_envs) >= _CACHE_SIZE:
            _envs.popitem(last=False)[1].close()
    _envs[key] = env  # most recently used last
    policy_key = (spec.agent, spec.env_kwargs)
    if policy_key not in _policies:
        _policies[policy_key] = load_policy(spec.agent, env.action_space)
    return env, _policies[policy_key]


def run_episode(
    env: gym.Env, policy: Policy, spec: EpisodeSpec, transient_seconds: float
) -> EpisodeResult:
    """Run one episode of ``spec`` in ``env`` (made for it) and measure it."""
    started = time.perf_counter()
    kwargs = dict(spec.env_kwargs)
    base: Any = env.unwrapped  # SlipperyBipedEnv: control_period, gait
    period = float(base.control_period)
    transient_steps = round(transient_seconds / period)
    gait = base.gait
    mass_kg, gravity = gait.analysis["total_mass_kg"], gait.analysis["gravity_mps2"]

    patch = spec.patch
    patch_times: list[float] = []  # s: when the hip reached the patch's start, then its end

    def row(reason: str, steps: int, distance: float, mcot: float, slip: float) -> EpisodeResult:
        survived = reason == TIME_LIMIT
        speed = distance / (steps * period) if steps else math.nan
        patch_speed = math.nan
        if patch is not None and len(patch_times) == 2:
            patch_speed = (patch[1] - patch[0]) / max(patch_times[1] - patch_times[0], period)
        return EpisodeResult(
            agent=spec.agent,
            controller=spec.controller,
            gait=spec.gait,
            physics=str(kwargs.get("physics", "hybrid")),
            mu=spec.mu,
            speed_mps=spec.speed_mps,
            seed=spec.seed,
            walked=walks(survived, speed, spec.speed_mps),
            fell=reason in FALL_REASONS,
            termination_reason=reason,
            steps_walked=walked_steps,
            distance_m=distance,
            mean_speed_mps=speed,
            mcot_plus=mcot,
            slip_per_step_m=slip,
            wall_time_s=time.perf_counter() - started,
            patch_start_m=math.nan if patch is None else patch[0],
            patch_speed_mps=patch_speed,
            walked_through=survived and walks(True, patch_speed, spec.speed_mps),
        )

    walked_steps = 0
    window = (0.0, 0.0, 0)  # hip x, slip, steps at the steady window's start
    steady_work_j = 0.0

    def start(observation: np.ndarray, info: dict[str, Any]) -> None:
        """Check the episode's friction; the steady window starts here until the transient ends."""
        nonlocal window
        if info["mu"] != spec.mu and not kwargs.get("friction_patches"):
            raise RuntimeError(f"{spec.env_id} did not take the episode's friction {spec.mu}")
        window = (info["x_position"], info["slip_distance"], 0)

    def account(steps: int, observation, action, reward, terminated, truncated, info) -> None:
        nonlocal walked_steps, window, steady_work_j
        walked_steps = info["steps_walked"]
        edge = None if patch is None or len(patch_times) == 2 else patch[len(patch_times)]
        if edge is not None and info["x_position"] >= edge:  # the patch's start, then end
            patch_times.append(steps * period)
        if steps > transient_steps:
            steady_work_j += info["positive_work"]
        elif steps == transient_steps:
            window = (info["x_position"], info["slip_distance"], walked_steps)

    try:
        record = play_episode(
            env,
            policy,
            seed=spec.seed,
            options={"friction": spec.reset_mu},
            on_reset=start,
            on_step=account,
        )
    except NoConsistentStart:  # the env found no start consistent with this friction
        return row(NO_CONSISTENT_START, 0, 0.0, math.nan, math.nan)
    info, steps = record.info, record.steps
    if steps <= transient_steps:  # ended inside the transient: no steady window
        mcot, slip = math.nan, math.nan
    else:
        mcot = mcot_plus(steady_work_j, mass_kg, gravity, info["x_position"] - window[0])
        window_steps = walked_steps - window[2]
        slip = (info["slip_distance"] - window[1]) / window_steps if window_steps else math.nan
    return row(record.termination_reason, steps, record.distance_m, mcot, slip)


def run_chunk(specs: list[EpisodeSpec], episode_seconds: float, transient_seconds: float):
    """Run these episodes in this process (the unit of work of every executor)."""
    results = []
    for spec in specs:
        env, policy = _cached(spec, episode_seconds)
        result = run_episode(env, policy, spec, transient_seconds)
        if result.termination_reason == STEP_TIMEOUT:  # its simulator is stuck mid-step
            _envs.pop((spec.env_id, spec.env_kwargs, episode_seconds)).close()
        results.append(result)
    return results
