"""Shipped agents join the sweep with no code change: each on its own env, friction varied."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from slippery_biped_env.evaluation import policies
from slippery_biped_env.evaluation.harness import RunOptions, evaluate
from slippery_biped_env.evaluation.sweep import Sweep


class _Nudge:
    """A tiny constant residual on the stance hip: not the reference, but it walks."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.array([0.0, 0.05, 0.0, 0.0], dtype=np.float32), state


@dataclass
class _Shipped:
    name: str
    env_id: str
    env_kwargs: dict
    path: Path

    def load(self):
        return _Nudge()


def test_a_shipped_agent_runs_on_its_own_gait_and_controller(tmp_path, monkeypatch):
    agent = _Shipped(
        "residual-nudge",
        "SlipperyBiped-v0",
        {"gait": "slippery-0.26", "reference_controller": "io", "friction": (0.1, 1.0)},
        tmp_path,
    )
    monkeypatch.setattr(policies, "_shipped", lambda: [agent])
    assert [c.name for c in policies.available_agents()][-1] == "residual-nudge"
    sweep = Sweep(
        agents=("reference-sticky", "residual-nudge"),
        controllers=("pd",),
        gaits=("sticky-0.30",),
        mu_grid=(0.2, 1.0),
        seeds=(0,),
        episode_seconds=1.5,
        transient_seconds=0.5,
    )
    options = RunOptions(out=tmp_path / "run", workers=1, progress=False, report=False)
    outcome = evaluate(sweep, options, log=lambda message: None)
    rows = {(r.agent, r.mu): r for r in outcome.results}
    assert sorted(rows) == [
        (a, m) for a in ("reference-sticky", "residual-nudge") for m in (0.2, 1.0)
    ]
    nudge = rows[("residual-nudge", 1.0)]
    assert (nudge.gait, nudge.controller, nudge.speed_mps) == ("slippery-0.26", "io", 0.26)
    assert rows[("reference-sticky", 1.0)].gait == "sticky-0.30"
    assert nudge.distance_m != rows[("reference-sticky", 1.0)].distance_m


def test_an_exported_policy_named_by_its_folder_runs_in_its_own_env(tmp_path):
    """``--agents runs/mine/policy``: a training run's export, evaluated as a shipped agent is
    (its gait, controller and env arguments; the sweep's friction)."""
    from slippery_biped_env.agents.exported import export_policy
    from tests.agents.helpers import ENV_KWARGS, tiny_model

    model, env = tiny_model("residual-ppo")
    env.training = False
    folder = tmp_path / "run" / "policy"
    kwargs = {**ENV_KWARGS, "gait": "slippery-0.26", "reference_controller": "io"}
    export_policy(
        model,
        folder,
        name="residual-ppo",
        env_id="SlipperyBiped-v2",
        env_kwargs=kwargs,
        training={"num_timesteps": 0, "seed": 0},
        vec_normalize=env,
    )
    env.close()
    (candidate,) = policies.resolve_agents([str(folder)])
    assert (candidate.name, candidate.gait, candidate.controller) == (
        str(folder),
        "slippery-0.26",
        "io",
    )
    assert "friction" not in candidate.env_kwargs
    sweep = Sweep(
        agents=(str(folder),),
        controllers=("pd",),
        gaits=("sticky-0.30",),
        mu_grid=(1.0,),
        seeds=(0,),
        episode_seconds=1.0,
        transient_seconds=0.5,
    )
    options = RunOptions(out=tmp_path / "eval", workers=1, progress=False, report=False)
    (row,) = evaluate(sweep, options, log=lambda message: None).results
    assert (row.agent, row.gait, row.controller) == (str(folder), "slippery-0.26", "io")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ValueError, match="exported policy"):
        policies.resolve_agents([str(empty)])
