"""The behaviour-cloning term: a weighted gradient added to every actor update, and its logs."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from stable_baselines3 import SAC

import train
from slippery_biped_env.agents.regulariser import BehaviourCloningLogger, BehaviourCloningTerm
from slippery_biped_env.agents.warm_start import Demonstrations, actor_of, expert_rollouts
from slippery_biped_env.envs import LATEST_ENV_ID
from tests.agents.helpers import tiny_model


@pytest.fixture(scope="module")
def demonstrations() -> Demonstrations:
    kwargs = {"friction": (0.05, 0.12), "action_mode": "residual"}
    return expert_rollouts(LATEST_ENV_ID, kwargs, "io", 300, seed=3, progress_bar=False)


def _optimizer(model):
    return model.actor.optimizer if isinstance(model, SAC) else model.policy.optimizer


def _added_gradient(name: str, demonstrations: Demonstrations, weight: float) -> list:
    """The gradient the term adds to one update of a fresh model (the RL gradient zero)."""
    model, venv = tiny_model(name, seed=1)
    optimizer = _optimizer(model)
    seen: list = []
    optimizer.step = lambda *a, **k: seen.append(  # the RL step, as the term will call it
        [p.grad.clone() for group in optimizer.param_groups for p in group["params"]
         if p.grad is not None]
    )  # fmt: skip
    BehaviourCloningTerm(model, demonstrations, weight, seed=0)
    optimizer.zero_grad()
    optimizer.step()
    venv.close()
    return seen[0]


@pytest.mark.parametrize("name", ["residual-ppo", "residual-sac"])
def test_the_term_adds_weight_times_the_cloning_gradient(name, demonstrations):
    once, twice = (_added_gradient(name, demonstrations, w) for w in (1.0, 2.0))
    assert once and sum(float(g.abs().sum()) for g in once) > 0
    for a, b in zip(once, twice, strict=True):
        torch.testing.assert_close(b, 2.0 * a)  # linear in the weight: a term of the loss


def test_updates_with_the_term_move_the_policy_onto_the_demonstrations(demonstrations):
    model, venv = tiny_model("residual-ppo")
    term = BehaviourCloningTerm(model, demonstrations, 1.0, seed=0)
    _, predict = actor_of(model)
    inputs = torch.as_tensor(
        model.get_vec_normalize_env().normalize_obs(demonstrations.observations),
        dtype=torch.float32,
    )
    targets = torch.as_tensor(demonstrations.actions)

    def error() -> float:
        with torch.no_grad():
            return float(torch.nn.functional.mse_loss(predict(inputs), targets))

    before = error()
    optimizer = model.policy.optimizer
    for _ in range(150):  # updates whose RL loss is zero: the term alone moves the actor
        optimizer.zero_grad()
        optimizer.step()
    assert error() < 0.5 * before
    assert len(term.take_losses()) == 150 and term.take_losses() == []
    venv.close()


def test_training_logs_the_term(demonstrations):
    model, venv = tiny_model("residual-ppo")
    logger = BehaviourCloningLogger(BehaviourCloningTerm(model, demonstrations, 0.5, seed=0))
    model.learn(64 * 2 * 2, callback=logger)  # two rollouts: the second logs the first's updates
    logger.term.losses = [1.0, 3.0]
    logger.on_rollout_end()
    assert model.logger.name_to_value["regulariser/bc_mse"] == 2.0
    assert model.logger.name_to_value["regulariser/bc_weight"] == 0.5
    venv.close()


def test_bad_settings_are_named(demonstrations):
    model, venv = tiny_model("residual-ppo")
    for weight in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="weight must be positive"):
            BehaviourCloningTerm(model, demonstrations, weight)
    empty = Demonstrations(np.zeros((0, 15)), np.zeros((0, 4)))
    with pytest.raises(ValueError, match="at least one demonstration"):
        BehaviourCloningTerm(model, empty, 1.0)
    venv.close()
    with pytest.raises(ValueError, match="--bc-weight clones a residual"):
        train.resolve(train.Args(action_mode="torque", bc_weight=0.1))
    with pytest.raises(ValueError, match="--bc-weight must be a non-negative"):
        train.resolve(train.Args(bc_weight=-0.1))
    with pytest.raises(ValueError, match="--bc-friction"):
        train.resolve(train.Args(bc_weight=0.1, bc_friction=(0.2, 0.1)))
    with pytest.raises(ValueError, match="--bc-demonstrations"):
        train.resolve(train.Args(bc_weight=0.1, bc_demonstrations=0))
    assert train.resolve(train.Args())["regulariser"] is None
    config = train.resolve(train.Args(bc_weight=0.1))["regulariser"]
    assert json.loads(json.dumps(config)) == {
        "kind": "behaviour_cloning",
        "weight": 0.1,
        "expert": "io",
        "friction": [0.05, 0.12],
        "steps": 20_000,
    }


def test_the_loss_is_zero_on_the_policys_own_actions_and_positive_otherwise(demonstrations):
    model, venv = tiny_model("residual-ppo")
    _, predict = actor_of(model)
    normalised = model.get_vec_normalize_env().normalize_obs(demonstrations.observations)
    with torch.no_grad():
        own = predict(torch.as_tensor(normalised, dtype=torch.float32)).numpy()
    itself = Demonstrations(demonstrations.observations, own)
    assert BehaviourCloningTerm(model, itself, 1.0).loss().item() == pytest.approx(0.0, abs=1e-12)
    assert BehaviourCloningTerm(model, demonstrations, 1.0).loss().item() > 1e-4
    venv.close()


def test_the_pd_expert_over_the_pd_reference_holds_the_reference_itself():
    """``--bc-expert pd`` on a PD-reference env clones a zero residual: the term pulls the
    policy towards the reference's own actions at low friction, where it walks."""
    kwargs = {"friction": (0.06, 0.09), "action_mode": "residual", "reference_controller": "pd"}
    zero = expert_rollouts(LATEST_ENV_ID, kwargs, "pd", 50, seed=3, progress_bar=False)
    assert zero.actions.shape == (50, 4) and not zero.actions.any()
    config = train.resolve(train.Args(bc_weight=0.5, bc_expert="pd"))["regulariser"]
    assert config["expert"] == "pd"
