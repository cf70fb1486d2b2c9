"""The adaptive references in the harness: ``--gaits adaptive-<speed>`` and who runs it."""

from __future__ import annotations

from slippery_biped_env.evaluation import cli
from slippery_biped_env.evaluation.policies import available_agents, resolve_agents
from slippery_biped_env.evaluation.sweep import Sweep


def _sweep(**change):
    grid = dict(
        agents=("reference-adaptive", "reference-adaptive-oracle", "reference-slippery"),
        controllers=("pd", "io"),
        gaits=("adaptive-0.30", "slippery-0.30"),
        mu_grid=(0.1, 1.0),
        seeds=(0,),
        episode_seconds=2.0,
        transient_seconds=0.5,
    )
    return Sweep(**(grid | change))


def test_the_adaptive_references_run_the_adaptive_gaits_and_the_oracle_is_told():
    sweep = _sweep()
    specs = sweep.episodes(resolve_agents(list(sweep.agents)))
    by_agent = {}
    for spec in specs:
        kwargs = dict(spec.env_kwargs)
        by_agent.setdefault(spec.agent, set()).add(kwargs["gait"])
        assert kwargs.get("adaptive_oracle", False) == (spec.agent == "reference-adaptive-oracle")
        assert spec.speed_mps == 0.3
    assert by_agent == {
        "reference-adaptive": {"adaptive-0.30"},
        "reference-adaptive-oracle": {"adaptive-0.30"},
        "reference-slippery": {"slippery-0.30"},
    }
    assert len(specs) == 3 * 2 * 2


def test_by_default_a_reference_without_a_gait_of_its_family_sits_out():
    candidates = available_agents()
    chosen = cli._default_agents(candidates, ["sticky-0.30", "slippery-0.30"])
    assert "reference-sticky" in chosen and "reference-slippery" in chosen
    assert not {"reference-adaptive", "reference-adaptive-oracle"} & set(chosen)
    with_adaptive = cli._default_agents(candidates, ["adaptive-0.20"])
    assert {"reference-adaptive", "reference-adaptive-oracle"} <= set(with_adaptive)
    assert "reference-sticky" not in with_adaptive
