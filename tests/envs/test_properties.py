"""Property-based checks of the newest SlipperyBiped over keyword arguments, actions and seeds.

* Every construction either succeeds or raises ``ValueError``/``TypeError`` naming the argument.
* Every episode terminates with a documented reason or is truncated by the time limit.
* Observations always lie in the observation space; rewards and info values are finite.
* No step takes longer than a wall-clock budget (enforced with a timer, so a hang fails too).

The examples are few and the episodes short so that this runs in CI; constructed envs are kept and
reused (construction loads compiled code), and the friction range (0.01, 2) drawn per episode
puts mu under the seed's control. Set ``SLIPPERY_BIPED_FUZZ_EXAMPLES`` for a longer, random run.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import threading
import time
from collections.abc import Iterator

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import slippery_biped_env  # noqa: F401  (registers the env)
from slippery_biped_env.envs import LATEST_ENV_ID
from slippery_biped_env.envs.slippery_biped import SlipperyBipedEnv
from slippery_biped_env.envs.task import FALL_REASONS, REWARD_KEYS
from slippery_biped_env.gait import shipped_gaits
from slippery_biped_env.hybrid import FAULT_REASONS

EXAMPLES = int(os.environ.get("SLIPPERY_BIPED_FUZZ_EXAMPLES", "0"))
FUZZ = settings(
    max_examples=EXAMPLES or 25,
    deadline=None,  # the per-step budget below is the timing check
    derandomize=not EXAMPLES,  # CI runs the same examples every time
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
#: Wall-clock budget of one env step, s (a step takes ~0.2 ms; 30 ms at the stiffest PD gains).
STEP_BUDGET_S = 2.0
EPISODE_STEPS = 120
NAN, INF = float("nan"), float("inf")

# ----------------------------------------------------------------- construction

#: For each argument: values the env must take and values it must refuse.
GOOD = {
    "friction": st.one_of(
        st.floats(0.01, 10.0),
        st.tuples(st.floats(0.01, 1.0), st.floats(1.0, 10.0)),
        st.just(np.array(0.5)),
        st.just([0.2, 0.8]),
    ),
    "friction_patches": st.sampled_from(
        [None, [], [(0.0, 0.5, 0.05)], np.array([[0.2, 0.4, 2.0], [1.0, 2.0, 0.1]])]
    ),
    "gait": st.sampled_from(shipped_gaits()),
    "action_mode": st.sampled_from(["residual", "torque"]),
    "residual_scale": st.floats(1e-3, 1e3),
    "reference_controller": st.sampled_from(["pd", "io"]),
    "pd_gains": st.tuples(st.floats(0.0, 1e6), st.floats(0.0, 1e4)),
    "io_epsilon": st.floats(1e-3, 1e150),
    "control_period": st.floats(1e-3, 0.05),
    "reset_noise_scale": st.floats(0.0, 0.1),
    "observe_friction": st.booleans(),
    "progress_reward_weight": st.floats(-1e6, 1e6),
    "survival_reward_weight": st.floats(-1e6, 1e6),
    "energy_cost_weight": st.floats(-1e6, 1e6),
    "render_mode": st.sampled_from([None, "rgb_array"]),
    "width": st.integers(1, 1280),
    "height": st.integers(1, 960),
    "physics": st.just("hybrid"),
}
_JUNK = st.one_of(st.none(), st.text(max_size=3), st.booleans(), st.just(NAN), st.just(INF))
BAD = {
    "friction": st.one_of(
        _JUNK, st.floats(max_value=0.0), st.floats(10.001, 1e300), st.just((0.9, 0.1))
    ),
    "friction_patches": st.sampled_from(
        [
            (0.0, 1.0, 0.1),
            [(0.0, 1.0)],
            [(1.0, 0.0, 0.1)],
            [(0.0, 1.0, 11.0)],
            "strip",
            [(0.0, 1.0, 0.1), (0.5, 2.0, 0.2)],
            np.zeros(3),
            [(0.0, NAN, 0.1)],
            7,
        ]
    ),
    "gait": st.sampled_from(["moonwalk", "", 3, None]),
    "action_mode": st.sampled_from(["velocity", None, 1]),
    "residual_scale": st.one_of(_JUNK, st.floats(max_value=0.0)),
    "reference_controller": st.sampled_from(["mpc", None]),
    "pd_gains": st.one_of(
        _JUNK,
        st.tuples(st.floats(1e6 + 1, 1e300), st.floats(0.0, 40.0)),
        st.tuples(st.floats(0.0, 600.0), st.floats(-1e3, -1e-9)),
        st.just((600.0,)),
        st.just((600.0, 40.0, 1.0)),
    ),
    "io_epsilon": st.one_of(_JUNK, st.floats(max_value=0.0)),
    "control_period": st.one_of(_JUNK, st.floats(max_value=0.0)),
    "reset_noise_scale": st.one_of(_JUNK, st.floats(max_value=-1e-9)),
    "observe_friction": st.sampled_from(["yes", None, 1]),
    "progress_reward_weight": _JUNK,
    "survival_reward_weight": _JUNK,
    "energy_cost_weight": _JUNK,
    "render_mode": st.sampled_from(["window", 0]),
    "width": st.one_of(st.integers(max_value=0), st.floats(1.0, 100.0), st.text(max_size=2)),
    "height": st.one_of(st.integers(9000, 10**6), st.none()),
    "physics": st.sampled_from(["mujoco", None]),
}
#: How a message may name an argument besides its own name.
ALIASES = {"friction_patches": ("friction patch",)}


@st.composite
def kwargs_with_some_bad(draw) -> tuple[dict, set[str]]:
    """Some arguments drawn, each good or bad; returns them and the names of the bad ones."""
    names = draw(st.lists(st.sampled_from(sorted(GOOD)), min_size=1, max_size=4, unique=True))
    kwargs, bad = {}, set()
    for name in names:
        if draw(st.booleans()):
            kwargs[name] = draw(BAD[name])
            bad.add(name)
        else:
            kwargs[name] = draw(GOOD[name])
    return kwargs, bad


def _named(message: str, names: set[str]) -> bool:
    return any(alias in message for name in names for alias in (name, *ALIASES.get(name, ())))


@FUZZ
@given(kwargs_with_some_bad())
def test_every_construction_succeeds_or_names_the_bad_argument(drawn):
    kwargs, bad = drawn
    try:  # the class itself: gym.make trips over some bad render modes before the env sees them
        env = SlipperyBipedEnv(**kwargs)
    except (ValueError, TypeError) as error:
        assert bad, f"refused good arguments {kwargs}: {error}"
        assert _named(str(error), bad), f"{kwargs}: {error}"
        return
    assert not bad, f"accepted bad arguments {sorted(bad)}: {kwargs}"
    env.close()


# ----------------------------------------------------------------- episodes

#: Constructor arguments of the episode suite: each combination is built once, then reused.
EPISODE_KWARGS = {
    "gait": st.sampled_from(shipped_gaits()),
    "reference_controller": st.sampled_from(["pd", "io"]),
    "action_mode": st.sampled_from(["residual", "torque"]),
    "reset_noise_scale": st.sampled_from([0.005, 0.1]),
    "friction_patches": st.sampled_from(
        [None, ((0.1, 0.5, 0.03),), ((-0.3, 0.2, 0.02), (0.4, 1.0, 1.5))]
    ),
    "observe_friction": st.booleans(),
}
_envs: dict[tuple, gym.Env] = {}


def _env(kwargs: dict) -> gym.Env:
    key = tuple(sorted(kwargs.items()))
    if key not in _envs:
        _envs[key] = gym.make(
            LATEST_ENV_ID, friction=(0.01, 2.0), max_episode_steps=EPISODE_STEPS, **kwargs
        )
    return _envs[key]


@pytest.fixture(scope="module", autouse=True)
def _close_envs() -> Iterator[None]:
    yield
    for env in _envs.values():
        env.close()
    _envs.clear()


class StepOverBudget(Exception):
    """A step ran past :data:`STEP_BUDGET_S`."""


@contextlib.contextmanager
def _wall_budget(seconds: float) -> Iterator[None]:
    """Interrupt the block after ``seconds`` (a timer signal in the main thread, else a check)."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(
        signal, "setitimer"
    ):
        start = time.perf_counter()
        yield
        if time.perf_counter() - start > seconds:
            raise StepOverBudget(f"took {time.perf_counter() - start:.2f} s")
        return

    def expire(signum, frame):
        raise StepOverBudget(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def _finite_leaves(value, path: str = "info") -> Iterator[tuple[str, float]]:
    """Every number inside an info value, with where it sits."""
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _finite_leaves(item, f"{path}[{key!r}]")
    elif isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            yield from _finite_leaves(item, f"{path}[{i}]")
    elif isinstance(value, np.ndarray):
        for i, item in enumerate(value.ravel()):
            yield f"{path}[{i}]", float(item)
    elif isinstance(value, (int, float, np.number)) and not isinstance(value, bool):
        yield path, float(value)


ACTIONS = st.sampled_from(["zero", "constant", "uniform", "bang_bang", "out_of_range"])


def _action(style: str, rng: np.random.Generator, constant: np.ndarray) -> np.ndarray:
    if style == "zero":
        return np.zeros(4)
    if style == "constant":
        return constant
    if style == "uniform":
        return rng.uniform(-1.0, 1.0, 4)
    if style == "bang_bang":
        return rng.choice([-1.0, 1.0], 4)
    return rng.normal(0.0, 5.0, 4)  # clipped to [-1, 1] by the env


@FUZZ
@given(
    kwargs=st.fixed_dictionaries(EPISODE_KWARGS),
    seed=st.integers(0, 2**31 - 1),
    style=ACTIONS,
    constant=st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).map(np.array),
)
def test_every_episode_ends_by_a_named_reason_or_the_time_limit(kwargs, seed, style, constant):
    env = _env(kwargs)
    rng = np.random.default_rng(seed)
    with _wall_budget(STEP_BUDGET_S):
        observation, info = env.reset(seed=seed)
    assert env.observation_space.contains(observation), observation
    start_x = info["x_position"]
    assert 0.01 <= info["mu"] <= 2.0 or kwargs["friction_patches"]
    for step in range(1, EPISODE_STEPS + 1):
        with _wall_budget(STEP_BUDGET_S):
            observation, reward, terminated, truncated, info = env.step(
                _action(style, rng, constant)
            )
        assert env.observation_space.contains(observation), (step, observation)
        assert math.isfinite(reward), (step, reward)
        assert reward == sum(info[key] for key in REWARD_KEYS)  # (summed as the env sums them)
        for where, number in _finite_leaves(info):
            if where == "info['mcot_plus']" and math.isnan(number):  # no progress: undefined
                assert info["x_position"] <= start_x
                continue
            assert math.isfinite(number), (step, where, number)
        reason = info["termination_reason"]
        if terminated:
            assert reason in FALL_REASONS or reason in FAULT_REASONS, reason
            assert not truncated
            return
        assert reason is None
        if truncated:
            assert step == EPISODE_STEPS  # only the time limit truncates
            return
    raise AssertionError(f"the episode neither ended nor was truncated in {EPISODE_STEPS} steps")
