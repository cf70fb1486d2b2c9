"""SB3 on the batched VectorEnv: what DummyVecEnv over Monitor-wrapped envs gives, and the same
learning."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from slippery_biped_env.agents.builders import build_model
from slippery_biped_env.agents.envs import SUMMARY_KEY, VectorEnvAdapter, make_vec_env
from slippery_biped_env.envs import LATEST_ENV_ID
from tests.agents.helpers import TINY

#: Short episodes (a time limit of 40 periods) on frictions where some robots fall, with bands.
KWARGS = {"friction": (0.01, 0.3), "gait": "sticky-0.30", "max_episode_steps": 40}
BANDS = [[0.01, 0.08, 0.5], [0.08, 0.3, 0.5]]


def _pair(n: int = 3):
    made = [
        make_vec_env(LATEST_ENV_ID, KWARGS, n, vec_env=kind, friction_bands=BANDS)
        for kind in ("batched", "dummy")
    ]
    assert isinstance(made[0].venv, VectorEnvAdapter)
    for venv in made:
        venv.seed(7)
    return made


def test_the_adapter_gives_what_dummy_vec_env_and_monitor_give():
    batched, dummy = _pair()
    observations = [venv.reset() for venv in (batched, dummy)]
    np.testing.assert_array_equal(*observations)
    rng, ends = np.random.default_rng(0), 0
    for _ in range(100):
        actions = rng.uniform(-0.3, 0.3, (3, 4)).astype(np.float32)
        (obs_b, rew_b, done_b, info_b), (obs_d, rew_d, done_d, info_d) = (
            venv.step(actions) for venv in (batched, dummy)
        )
        np.testing.assert_array_equal(obs_b, obs_d)  # (normalised alike: the same statistics)
        np.testing.assert_array_equal(rew_b, rew_d)
        np.testing.assert_array_equal(done_b, done_d)
        for b, d in zip(info_b, info_d, strict=True):
            assert b["TimeLimit.truncated"] == d["TimeLimit.truncated"]
            assert b["x_position"] == d["x_position"] and b["mu"] == d["mu"]
            assert ("episode" in b) == ("episode" in d) == ("terminal_observation" in d)
            if "episode" in d:
                ends += 1
                assert (b["episode"]["r"], b["episode"]["l"]) == (
                    d["episode"]["r"],
                    d["episode"]["l"],
                )
                np.testing.assert_array_equal(b["terminal_observation"], d["terminal_observation"])
                assert b[SUMMARY_KEY] == pytest.approx(d[SUMMARY_KEY], nan_ok=True)
                assert b[SUMMARY_KEY]["friction_band"] == d[SUMMARY_KEY]["friction_band"]
        for b, d in zip(batched.venv.reset_infos, dummy.venv.reset_infos, strict=True):
            assert b.get("mu") == d.get("mu")
    assert ends >= 6  # time limits and falls
    for venv in (batched, dummy):
        venv.close()


def test_ppo_learns_the_same_on_either():
    """A tiny PPO run on each: the same rollouts, so the same parameters."""
    parameters = []
    for venv in _pair(2):
        model = build_model("residual-ppo", venv, seed=0, overrides=TINY["ppo"])
        model.learn(64 * 2 * 2)
        parameters.append([p.detach().clone() for p in model.policy.parameters()])
        assert len(model.ep_info_buffer) > 0  # Monitor's episode statistics reached SB3
        venv.close()
    for a, b in zip(*parameters, strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
