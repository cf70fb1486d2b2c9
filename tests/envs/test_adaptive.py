"""The adaptive reference in the env: it switches gaits only after steps, by its stated rule."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest

import slippery_biped_env  # noqa: F401  (registers the envs)
from slippery_biped_env.envs import LATEST_ENV_ID


def _make(**kwargs):
    kwargs = {"gait": "adaptive-0.30", "disable_env_checker": True, **kwargs}
    return gym.make(LATEST_ENV_ID, **kwargs).unwrapped


def _measured(env) -> bool:
    return env._estimator is not None and env._estimator.last_measurement is not None


def _run(env, seconds, seed=0):
    """Zero-residual rollout: per control period, (info, gait index after it, whether a slide
    had measured mu by its start)."""
    _, info = env.reset(seed=seed)
    periods = [(info, env._gait_index, False, env._climbed_mu)]
    for _ in range(round(seconds / env.control_period)):
        measured = _measured(env)
        _, _, terminated, _, info = env.step(np.zeros(4))
        periods.append((info, env._gait_index, measured or _measured(env), env._climbed_mu))
        if terminated:
            break
    return periods


def test_on_dry_ground_it_climbs_one_walkable_mu_per_step_and_switches_only_after_steps():
    env = _make(reference_controller="pd", friction=1.0)
    periods = _run(env, 3.0)
    levels = env.adaptive.levels
    assert periods[0][1] == env.adaptive.select(levels[0])  # the ground is unknown: ice first
    assert periods[-1][0]["termination_reason"] is None
    for (before, index_before, _, climbed_before), (
        after,
        index_after,
        measured,
        climbed,
    ) in itertools.pairwise(periods):
        assert not measured  # nothing slides on dry ground
        stepped = after["steps_walked"] > before["steps_walked"]
        if index_after != index_before or climbed != climbed_before:
            assert stepped  # only after a step
            assert after["gait"] == env.adaptive.names[index_after]
        if stepped and climbed_before != levels[-1]:
            assert climbed == levels[levels.index(climbed_before) + 1]
            assert index_after == env.adaptive.select(climbed)
    assert env._climbed_mu == levels[-1]  # (3 s: more steps than rungs)


def test_the_oracle_starts_on_the_gait_for_the_ground():
    dry, ice = _make(adaptive_oracle=True, friction=1.0), _make(adaptive_oracle=True, friction=0.05)
    _, dry_info = dry.reset(seed=1)
    _, ice_info = ice.reset(seed=1)
    assert dry_info["gait"] == dry.adaptive.names[dry.adaptive.select(1.0)]
    assert ice_info["gait"] == ice.adaptive.names[ice.adaptive.select(0.05)]
    assert "friction_estimate" not in dry_info  # the oracle needs no estimate


def test_on_a_patch_the_gait_follows_the_estimate_across_the_bins():
    """Dry ground, then a patch of mu = 0.1 from x = 1 m: the first slide on it measures mu, and
    from then on the gait is one that walks there: the current gait if it walks there already
    (never a switch down while it does), else the nearest gait down that does."""
    env = _make(reference_controller="pd", friction=1.0, friction_patches=[(1.0, 3.0, 0.1)])
    periods = _run(env, 4.5)
    estimates = []
    for (before, index_before, _, _), (after, index_after, measured, climbed) in itertools.pairwise(
        periods
    ):
        if measured:
            estimates.append(after["friction_estimate"])
        if index_after == index_before:
            continue
        assert after["steps_walked"] > before["steps_walked"]
        if measured:  # the estimate's gait; before any slide, the climb's
            assert index_after == env.adaptive.select_from(index_before, after["friction_estimate"])
        else:
            assert index_after == env.adaptive.select(climbed)
    assert estimates and abs(estimates[-1] - 0.1) < 1e-9  # a slide on the patch measured it
    assert env.adaptive.walkable_mu[env._gait_index] <= 0.1 * 1.02


def test_state_restores_a_blended_step_bit_for_bit():
    env = _make(reference_controller="io", friction=1.0)  # (under PD one gait serves all mu)
    env.reset(seed=2)
    while not env._blending:  # right after the first switch, in its blended step
        env.step(np.zeros(4))
    state = env.get_state()
    other = _make(reference_controller="io", friction=1.0)
    other.reset(seed=5)
    other.set_state(state)
    for _ in range(120):  # across the next step, where the blend ends
        a = env.step(np.zeros(4))
        b = other.step(np.zeros(4))
        np.testing.assert_array_equal(a[0], b[0])
        assert a[4]["gait"] == b[4]["gait"]
    assert env._blending == other._blending


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"action_mode": "torque"}, "has no reference controller"),
        ({"gait": "slippery-0.30", "adaptive_oracle": True}, "needs an adaptive gait"),
        ({"gait": "adaptive-0.99"}, "at least two shipped gaits"),
        ({"gait": "adaptive-x"}, "must be a positive number"),
        ({"adaptive_oracle": 1}, "adaptive_oracle"),
    ],
)
def test_bad_adaptive_arguments_are_named(kwargs, message):
    with pytest.raises((ValueError, TypeError), match=message):
        _make(**kwargs)


def test_a_measured_mu_between_the_bins_does_not_switch_io_down_to_a_fall():
    """On mu = 0.12 the climb reaches the gait for 0.1 and a slide then measures 0.12, where the
    ice gait would settle nearer the nominal speed; switched to it, IO fell every time (20 of 20
    seeds), so the gait that walks is kept."""
    env = _make(reference_controller="io", friction=0.12)
    periods = _run(env, 6.0, seed=7000)
    assert periods[-1][0]["termination_reason"] is None and len(periods) == 601
    measured = [index for _, index, was_measured, _ in periods if was_measured]
    assert measured and all(b >= a for a, b in itertools.pairwise(measured))
