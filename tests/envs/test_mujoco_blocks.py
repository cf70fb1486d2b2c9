"""The MuJoCo backend's compiled blocks against its Python blocks: the same numbers, bit for bit."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.envs.backend import make_backend
from slippery_biped_env.envs.mujoco_loop import CompiledBlocks
from slippery_biped_env.gait import load_gait
from slippery_biped_env.hybrid import FrictionField
from slippery_biped_env.hybrid.sampling import SampleClock

CONTROL_PERIOD_S = 0.01


@pytest.fixture(scope="module")
def biped() -> BipedDynamics:
    return BipedDynamics.from_robot("amber3m")


def backend_pair(biped, field: FrictionField, controller: str = "pd", rate_hz: float | None = 1e3):
    """A compiled and a Python backend on ``field``, started at the gait's touchdown; the
    reference sampled at ``rate_hz`` (None: continuous, at every mj_step)."""
    gait = load_gait("slippery-0.30")
    made = []
    for compiled in (True, False):
        backend = make_backend(
            "mujoco",
            biped,
            gait.reference_controller(controller),
            sample_clock=None if rate_hz is None else SampleClock.from_rate(rate_hz),
            compiled_blocks=compiled,
        )
        backend.set_ground(field)
        backend.start_at_touchdown(*gait.pre_impact, gait.stance_leg)
        made.append(backend)
    return made


def same(a, b) -> bool:
    """Equal, with NaN equal to NaN and arrays compared entry by entry, bit for bit."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return a == b


def assert_same_episode(compiled, python, periods: int, seed: int, scale: float) -> dict:
    """Step both with the same random residuals; every report, snapshot and state is equal."""
    rng = np.random.default_rng(seed)
    counts: dict = {"steps": 0, "events": 0, "mu": set()}
    for period in range(periods):
        held = scale * rng.uniform(-1.0, 1.0, 4)
        first = compiled.advance(CONTROL_PERIOD_S, held)
        second = python.advance(CONTROL_PERIOD_S, held)
        assert same(dataclasses.asdict(first), dataclasses.asdict(second)), f"period {period}"
        assert same(dataclasses.asdict(compiled.snapshot()), dataclasses.asdict(python.snapshot()))
        state, reference = compiled.get_state(), python.get_state()
        state.pop("field"), reference.pop("field")
        assert same(state, reference), f"period {period}"
        counts["steps"] += first.steps
        counts["events"] += len(first.events)
        counts["mu"].add(compiled.snapshot().mu)
        if first.termination:
            break
    return counts


def test_the_compiled_blocks_are_built_here(biped):
    compiled, python = backend_pair(biped, FrictionField(1.0))
    assert isinstance(compiled._blocks, CompiledBlocks) and python._blocks is None


@pytest.mark.parametrize(
    ("mu", "scale", "controller", "rate_hz"),
    [
        (1.0, 0.0, "pd", 1e3),
        (1.0, 3.0, "pd", 1e3),
        (0.05, 0.0, "pd", 1e3),
        (0.2, 2.0, "io", 1e3),
        (1.0, 3.0, "pd", None),
        (0.1, 2.0, "io", None),
    ],
    ids=[
        "dry",
        "dry-random-residual",
        "ice",
        "io-random-residual",
        "continuous-random-residual",
        "continuous-io",
    ],
)
def test_same_periods_as_the_python_blocks(biped, mu, scale, controller, rate_hz):
    compiled, python = backend_pair(biped, FrictionField(mu), controller, rate_hz)
    counts = assert_same_episode(compiled, python, periods=200, seed=3, scale=scale)
    assert counts["events"] > 0
    if mu == 1.0 and scale == 0.0:
        assert counts["steps"] >= 3  # it walks: touchdowns were found and made steps


def test_same_periods_across_a_patch(biped):
    """Friction read under each foot at every block: a 2 m patch of mu 0.05 ahead."""
    field = FrictionField(1.0, patches=((0.5, 2.5, 0.05),))
    compiled, python = backend_pair(biped, field)
    counts = assert_same_episode(compiled, python, periods=250, seed=4, scale=0.0)
    assert counts["mu"] == {1.0, 0.05}  # the stance foot reached the patch


def test_a_saved_state_continues_the_compiled_episode(biped):
    """(The env's deepcopy, which rebuilds the env and sets its state, is tested with the
    backend's other state tests.)"""
    compiled, _ = backend_pair(biped, FrictionField(0.3))

    def periods(backend, count: int = 40) -> list[dict]:
        return [
            dataclasses.asdict(backend.advance(CONTROL_PERIOD_S, np.zeros(4))) for _ in range(count)
        ]

    periods(compiled, 30)
    saved = compiled.get_state()
    reports = periods(compiled)
    compiled.set_state(saved)
    assert same(periods(compiled), reports)


def test_compiled_blocks_asked_for_where_none_can_be_built_are_an_error(biped, monkeypatch):
    monkeypatch.setenv("SLIPPERY_BIPED_COMPILE", "0")
    gait = load_gait("slippery-0.30")
    with pytest.raises(RuntimeError, match="the compiled blocks cannot be built here"):
        make_backend("mujoco", biped, gait.reference_controller("pd"), compiled_blocks=True)
    backend = make_backend("mujoco", biped, gait.reference_controller("pd"))
    assert backend._blocks is None  # (the default falls back to the Python blocks)


def test_a_mujoco_package_without_headers_warns_and_falls_back(biped, monkeypatch, tmp_path):
    from slippery_biped_env.envs import mujoco_loop

    monkeypatch.setattr(mujoco_loop, "_MUJOCO", tmp_path)  # no include/, no libmujoco
    monkeypatch.setattr(mujoco_loop, "_missing_warned", [])
    gait = load_gait("slippery-0.30")
    with pytest.warns(RuntimeWarning, match="ships no headers or no libmujoco"):
        backend = make_backend("mujoco", biped, gait.reference_controller("pd"))
    assert backend._blocks is None
