"""Each shipped card's training command runs from a fresh clone and resolves to what shipped.

The command is parsed by ``train.py`` itself and resolved without training (a dry run): the
agent, env, friction bands, regulariser, budget and hyperparameters it would train with must be
those recorded beside the weights, and so must the recipe in
``slippery_biped_env.agents.builders.AGENTS``.
"""

from __future__ import annotations

import re
import shlex

import pytest
import tyro

import train
from slippery_biped_env.agents import shipped_agents
from slippery_biped_env.agents.builders import AGENTS, hyperparameters

SHIPPED = shipped_agents()


def _commands(agent) -> list[list[str]]:
    training = agent.load().config["training"]
    return [shlex.split(command) for command in training["commands"]]


@pytest.mark.parametrize("agent", SHIPPED, ids=lambda agent: agent.name)
def test_the_card_command_is_relative_and_resolves_to_the_shipped_training(agent):
    config = agent.load().config
    training = config["training"]
    first, *later = _commands(agent)
    for argv in (first, *later):
        assert argv[:2] == ["python", "train.py"], argv
        assert not any(token.startswith("/") for token in argv), f"an absolute path: {argv}"
        tyro.cli(train.Args, args=argv[2:])  # every command parses
    assert all("--resume" in argv for argv in later)  # later commands go on with the same run

    args = tyro.cli(train.Args, args=first[2:])
    args.run_dir = None  # (resolving must not depend on a run folder of this machine)
    resolved = train.resolve(args)
    assert resolved["env_id"] == config["env_id"]
    assert resolved["env_kwargs"] == config["env_kwargs"]
    assert resolved["hyperparameters"] == training["hyperparameters"]
    assert resolved["n_envs"] == training["n_envs"]
    assert resolved["normalize_reward"] == training["normalize_reward"]
    assert resolved["seed"] == training["seed"]
    assert resolved["total_timesteps"] == training["num_timesteps"]
    assert resolved["regulariser"] == training.get("regulariser")
    assert resolved["friction_bands"] == training.get("friction_bands")


@pytest.mark.parametrize("agent", SHIPPED, ids=lambda agent: agent.name)
def test_the_recipe_table_is_what_shipped(agent):
    training = agent.load().config["training"]
    recipe_name = resolved_agent = train.resolve(
        tyro.cli(train.Args, args=_commands(agent)[0][2:])
    )["agent"]
    recipe = AGENTS[recipe_name]
    assert resolved_agent in agent.name  # the agent, or a variant named after it
    assert hyperparameters(recipe_name) == training["hyperparameters"]
    assert recipe.n_envs == training["n_envs"]
    assert recipe.total_timesteps == training["num_timesteps"]


_LINK = re.compile(r"\]\(([^)\s]+)\)")


@pytest.mark.parametrize("agent", SHIPPED, ids=lambda agent: agent.name)
def test_every_relative_link_of_the_card_resolves(agent):
    """A card's pictures and links point at files of the checkout (the sample-efficiency
    figure lives in ``benchmarks/``), relative to the card, so they must follow the card when
    it moves."""
    card = agent.path / "card.md"
    targets = [t for t in _LINK.findall(card.read_text()) if "://" not in t and "#" not in t]
    missing = [t for t in targets if not (card.parent / t).exists()]
    assert not missing, f"{card}: links to missing files {missing}"
