"""Every class of ``agents`` with a ``predict`` is a :class:`Policy`, with SB3's signature."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

import slippery_biped_env.evaluation.policies
from slippery_biped_env.agents import ReferencePolicy, shipped_agents
from slippery_biped_env.agents.exported import ExportedPolicy, SB3Agent
from slippery_biped_env.policy import Policy
from tests.agents.helpers import tiny_model

PREDICTING = [ReferencePolicy, ExportedPolicy, SB3Agent]


def _parameters(function) -> list[tuple[str, object]]:
    return [(p.name, p.default) for p in inspect.signature(function).parameters.values()]


@pytest.mark.parametrize("cls", PREDICTING, ids=lambda cls: cls.__name__)
def test_each_predicting_class_declares_the_protocol_with_its_signature(cls):
    assert issubclass(cls, Policy)
    assert _parameters(cls.predict) == _parameters(Policy.predict)


def test_instances_satisfy_the_protocol() -> None:
    model, env = tiny_model("residual-ppo")
    try:
        policies: list[Policy] = [  # also a type check: mypy refuses a non-Policy here
            ReferencePolicy(4),
            shipped_agents()[0].load(),
            SB3Agent(model, env),
        ]
        for policy in policies:
            assert isinstance(policy, Policy)
            action, state = policy.predict(np.zeros(env.observation_space.shape))
            assert action.shape == (4,) and state is None
    finally:
        env.close()


def test_evaluation_names_the_same_protocol():
    assert slippery_biped_env.evaluation.policies.Policy is Policy
