"""Each shipped agent still does what its card says: a few of the card's episodes, re-run."""

from __future__ import annotations

import json

import pytest

from slippery_biped_env.agents import shipped_agents
from slippery_biped_env.evaluation.policies import available_agents, load_policy
from slippery_biped_env.evaluation.runner import make_env, run_episode
from slippery_biped_env.evaluation.sweep import Sweep

#: Where a card names none: the edge of the slippery-0.30 reference's range, and dry ground.
FRICTIONS = ("0.15", "1")


@pytest.mark.slow
@pytest.mark.parametrize("agent", shipped_agents(), ids=lambda agent: agent.name)
def test_a_quick_evaluation_matches_the_card(agent):
    card = json.loads((agent.path / "evaluation.json").read_text())
    sweep = Sweep(
        agents=(agent.name,),
        controllers=("pd",),
        gaits=(card.get("reference_gait", "slippery-0.30"),),
        mu_grid=tuple(float(mu) for mu in card.get("check_mu", FRICTIONS)),
        seeds=tuple(card["seeds"][:2]),
        episode_seconds=card["episode_seconds"],
    )
    candidates = [c for c in available_agents() if c.name == agent.name]
    for spec in sweep.episodes(candidates):
        stated = card["per_mu"][f"{spec.mu:g}"]
        env = make_env(dict(spec.env_kwargs), sweep.episode_seconds, spec.env_id)
        policy = load_policy(spec.agent, env.action_space)
        result = run_episode(env, policy, spec, sweep.transient_seconds)
        if stated["walk_rate"] >= 0.95:
            assert result.walked, (spec, result)
        if stated["walk_rate"] <= 0.05:
            assert not result.walked, (spec, result)
        if result.walked:
            assert stated["mcot_plus_min"] <= result.mcot_plus <= stated["mcot_plus_max"]
            assert stated["speed_mps_min"] <= result.mean_speed_mps <= stated["speed_mps_max"]
        env.close()
