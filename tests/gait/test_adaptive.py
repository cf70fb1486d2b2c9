"""The adaptive reference's library: its bins, its choice, the one-step blend into a gait."""

from __future__ import annotations

import copy

import casadi as ca
import numpy as np
import pytest

from slippery_biped_env.control import GaitBlend
from slippery_biped_env.control.bezier import bezier
from slippery_biped_env.control.virtual_constraints import phase_position
from slippery_biped_env.gait import load_gait
from slippery_biped_env.gait.adaptive import (
    BIN_TOLERANCE,
    AdaptiveGaits,
    adaptive_speed,
    family_and_speed,
    walkable_mu,
)


def _with_range(gait, pd, io, name):
    """A copy of ``gait`` named ``name`` whose file says it walks from ``pd`` / ``io``."""
    other = copy.deepcopy(gait)
    other.analysis["walkable_mu"] = {"pd": pd, "io": io}
    object.__setattr__(other, "name", name)
    return other


@pytest.fixture(scope="module")
def slippery():
    return load_gait("slippery-0.30")


def test_of_the_gaits_that_walk_it_takes_the_one_settling_nearest_the_nominal_speed(slippery):
    """Nearest, that is, within SPEED_TIE_FRACTION of the nominal speed (0.075 m/s here) of the
    nearest one; of those, the one that needs the least friction."""
    ice, wet, dry = (
        _with_range(slippery, 0.08, None, "ice"),
        _with_range(slippery, 0.12, 0.1, "wet"),
        _with_range(slippery, 0.3, 0.3, "dry"),
    )
    for gait, design in zip((ice, wet, dry), (0.05, 0.1, 1.0), strict=True):
        object.__setattr__(gait, "design_mu", design)
    speeds = {  # grid mu -> settled speed (m/s); the nominal speed is 0.30
        "dry": {0.3: 0.40, 1.0: 0.42},
        "ice": {0.08: 0.15, 0.12: 0.18, 0.3: 0.29, 1.0: 0.29},
        "wet": {0.12: 0.33, 0.3: 0.45, 1.0: 0.47},
    }
    gaits = [dry, ice, wet]
    pd = AdaptiveGaits.of("adaptive-0.30", "pd", gaits, [speeds[g.name] for g in gaits])
    assert pd.names == ("ice", "wet", "dry") and pd.walkable_mu == (0.08, 0.12, 0.3)
    assert pd.levels == (0.08, 0.12, 0.3)
    assert pd.select(0.01) == 0  # below every walkable mu: the lowest gait
    assert pd.select(0.1) == 0  # only the ice gait walks
    assert pd.select(0.15) == 1  # wet: 0.33 at 0.12; ice's 0.18 is 0.09 further from 0.30
    assert pd.select(0.5) == 0  # ice: 0.29 at 0.3, nearer than 0.40 and 0.45

    def at_dry(ice_mps: float) -> int:
        tables = [{0.3: 0.31}, {0.08: 0.15, 0.3: ice_mps}, speeds["wet"]]
        return AdaptiveGaits.of("adaptive-0.30", "pd", gaits, tables).select(0.5)

    assert at_dry(0.22) == 0  # 0.08 from nominal, within 0.075 of dry's 0.01: ice, for margin
    assert at_dry(0.20) == 2  # 0.10 from nominal: too far beyond dry's
    # a measured mu a round-off below a walkable mu reaches it; one further below does not
    assert pd.select(0.12 * (1 - BIN_TOLERANCE / 2)) == 1
    assert pd.select(0.12 * (1 - 2 * BIN_TOLERANCE)) == 0
    with pytest.raises(ValueError, match="ice has no walkable mu under 'io'"):
        AdaptiveGaits.of("adaptive-0.30", "io", gaits, [{}, {}, {}])


def test_without_speeds_a_tie_goes_to_the_gait_needing_the_least_friction(slippery):
    low, high = (_with_range(slippery, 0.1, 0.1, name) for name in ("low", "high"))
    object.__setattr__(low, "design_mu", 0.07)
    dry = _with_range(slippery, 0.3, 0.3, "dry")
    adaptive = AdaptiveGaits.of("adaptive-0.30", "pd", [high, low, dry], [{}, {}, {}])
    assert adaptive.names == ("low", "high", "dry")
    assert adaptive.select(0.2) == 0  # (no figures: the widest margin, then the library order)
    assert adaptive.select(1.0) == 0


def test_names_are_checked():
    assert adaptive_speed("adaptive-0.30") == 0.3
    assert family_and_speed("adaptive-0.20") == ("adaptive", 0.2)
    assert family_and_speed("sticky-0.30") == ("sticky", 0.3)
    for bad, message in [
        ("adaptive-fast", "must be a positive number"),
        ("adaptive--1", "must be a positive number"),
        ("slippery-0.30", "is not an adaptive reference"),
    ]:
        with pytest.raises(ValueError, match=message):
            adaptive_speed(bad)
    with pytest.raises(ValueError, match=r"at least two shipped gaits at 0\.99 m/s"):
        AdaptiveGaits.named("adaptive-0.99", "pd")


def test_the_shipped_adaptive_references_span_sticky_and_slippery_gaits():
    for controller in ("pd", "io"):
        adaptive = AdaptiveGaits.named("adaptive-0.30", controller)
        assert {gait.family for gait in adaptive.gaits} == {"sticky", "slippery"}
        assert list(adaptive.walkable_mu) == sorted(adaptive.walkable_mu)
        for gait, mu, speeds in zip(
            adaptive.gaits, adaptive.walkable_mu, adaptive.settled_speed_mps, strict=True
        ):
            assert walkable_mu(gait, controller) == mu
            assert speeds and min(speeds) == mu  # the index has it walking from there


def test_the_blend_starts_the_new_gait_with_zero_output(amber):
    """At the post-impact state of one gait, the blended constraints of another give y = 0 at
    tau = 0, and keep the rest of the new gait's polynomial and its end of step."""
    old, new = load_gait("sticky-0.30"), load_gait("slippery-0.30")
    q, _ = old.post_impact
    stance = old.stance_leg  # the leg down in the post-impact state
    blend = GaitBlend(amber, new.phase_variable)
    alpha, p0, p1 = blend(*new.controller_gait(), stance, q)
    assert p1 == new.p1 and np.array_equal(alpha[:, 1:], new.alpha[:, 1:])
    sym = amber.symbolic
    position = phase_position(sym, amber.labellings[stance], new.phase_variable)
    p = float(ca.Function("p", [sym.q], [position])(q))
    tau = (p - p0) / (p1 - p0)
    actuated = amber.labellings[stance].actuated_dofs
    assert tau == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(q[actuated] - bezier(alpha, tau), 0.0, atol=1e-12)
    # the unblended gait would start with an error of its own
    assert np.max(np.abs(q[actuated] - bezier(new.alpha, (p - new.p0) / (new.p1 - new.p0)))) > 1e-3
    # late in a step (past the first half of the phase range) nothing is reshaped
    late = new.pre_impact[0]
    assert blend(*new.controller_gait(), new.stance_leg, late)[1] == new.p0


def test_from_a_gait_that_walks_it_switches_up_or_when_forced_to_the_nearest_gait_down():
    adaptive = AdaptiveGaits.named("adaptive-0.30", "io")
    need = adaptive.walkable_mu
    fastest = max(range(len(need)), key=lambda i: need[i])  # the gait for dry ground
    slide = max((i for i in range(len(need)) if need[i] <= 0.1), key=lambda i: need[i])
    lower = adaptive.select(0.12)
    assert need[lower] < need[slide]  # select alone would switch down at 0.12 ...
    assert adaptive.select_from(slide, 0.12) == slide  # ... while this gait walks there
    assert adaptive.select_from(slide, 1.0) == adaptive.select(1.0) == fastest  # up: taken
    forced = adaptive.select_from(fastest, 0.08)  # forced down: to the nearest gait that walks
    assert need[forced] == max(n for n in need if n <= 0.08 * (1 + BIN_TOLERANCE))
