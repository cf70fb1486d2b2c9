"""The shipped format: safetensors + JSON, loaded without unpickling, acting as the SB3 model."""

from __future__ import annotations

import json
import pickle

import gymnasium as gym
import numpy as np
import pytest
import torch

from slippery_biped_env.agents import ShippedAgent, shipped_agents
from slippery_biped_env.agents.exported import (
    CONFIG_FILE,
    WEIGHTS_FILE,
    SB3Agent,
    UnsafeCheckpointError,
    export_policy,
    is_pickle_bearing,
    load_agent,
    load_policy,
    load_sb3,
)
from slippery_biped_env.envs import LATEST_ENV_ID
from tests.agents.helpers import ENV_KWARGS, tiny_model


def _observations(env, count: int = 40) -> np.ndarray:
    """Observations the policy meets (a short rollout) and some it does not (random ones)."""
    walked = [env.get_original_obs()]
    for _ in range(count // 4):
        env.step(np.zeros((env.num_envs, 4)))
        walked.append(env.get_original_obs())
    rng = np.random.default_rng(0)
    random = rng.normal(0.0, 1.0, (count // 2, env.observation_space.shape[0]))
    return np.concatenate([*walked, random])


def _forbid_unpickling(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("something was unpickled")

    for name in ("load", "loads", "Unpickler"):
        monkeypatch.setattr(pickle, name, refuse)
    monkeypatch.setattr(torch, "load", refuse)


@pytest.fixture(scope="module", params=["residual-ppo", "residual-sac", "torque-ppo"])
def trained(request, tmp_path_factory):
    """A model trained a little (so its weights are not at their start), exported."""
    model, env = tiny_model(request.param, steps=300 if "sac" in request.param else 256)
    env.training = False  # the statistics stay those exported while the tests step the env
    folder = tmp_path_factory.mktemp("export") / request.param
    export_policy(
        model,
        folder,
        name=request.param,
        env_id=LATEST_ENV_ID,
        env_kwargs=ENV_KWARGS,
        training={"num_timesteps": model.num_timesteps, "seed": 0},
        vec_normalize=env,
    )
    yield request.param, model, env, folder
    env.close()


def test_exported_actions_equal_the_sb3_models_and_load_without_unpickling(trained, monkeypatch):
    name, model, env, folder = trained
    observations = _observations(env)
    expected, _ = SB3Agent(model, env).predict(observations)
    assert np.abs(expected).max() > 1e-3  # trained away from the zero start
    expected_single, _ = SB3Agent(model, env).predict(observations[0])
    _forbid_unpickling(monkeypatch)
    policy = load_policy(folder)
    actions, state = policy.predict(observations)
    np.testing.assert_array_equal(actions, expected)
    single, _ = policy.predict(observations[0])  # a batch of one: SB3's matmul of one row
    np.testing.assert_array_equal(single, expected_single)
    assert state is None and actions.dtype == np.float32
    config = json.loads((folder / CONFIG_FILE).read_text())
    assert config["name"] == name and config["algorithm"] == name.split("-")[1]
    assert config["env_kwargs"] == {"friction": [0.05, 1.0]}
    statistics = config["observation_normalization"]
    np.testing.assert_array_equal(statistics["mean"], env.obs_rms.mean)
    np.testing.assert_array_equal(statistics["var"], env.obs_rms.var)
    assert statistics["clip"] == env.clip_obs


def test_an_exported_policy_walks_in_the_env_it_names(trained):
    folder = trained[3]
    policy = load_policy(folder)
    config = policy.config
    walker = gym.make(config["env_id"], **{**config["env_kwargs"], "friction": 1.0})
    observation, _ = walker.reset(seed=0)
    for _ in range(20):
        action, _ = policy.predict(observation)
        assert walker.action_space.contains(action)
        observation, *_ = walker.step(action)
    walker.close()
    with pytest.raises(ValueError, match="deterministically"):
        policy.predict(observation, deterministic=False)
    with pytest.raises(ValueError, match="observation must have shape"):
        policy.predict(np.zeros(7))


def test_pickle_bearing_files_are_refused_unless_allowed(trained, tmp_path):
    _, model, env, folder = trained
    model.save(tmp_path / "model.zip")
    env.save(str(tmp_path / "vecnormalize.pkl"))
    (tmp_path / "renamed.bin").write_bytes((tmp_path / "model.zip").read_bytes())
    for path in ("model.zip", "vecnormalize.pkl", "renamed.bin"):
        assert is_pickle_bearing(tmp_path / path)
    assert not is_pickle_bearing(folder / WEIGHTS_FILE)
    assert not is_pickle_bearing(folder / CONFIG_FILE)
    with pytest.raises(UnsafeCheckpointError, match="allow_pickle=True"):
        load_agent(tmp_path / "model.zip")
    with pytest.raises(UnsafeCheckpointError):
        load_agent(tmp_path / "renamed.bin")
    with pytest.raises(UnsafeCheckpointError):
        load_sb3(tmp_path / "model.zip", tmp_path / "vecnormalize.pkl")
    with pytest.raises(UnsafeCheckpointError):
        load_policy(tmp_path / "model.zip")
    agent = load_agent(tmp_path / "model.zip", allow_pickle=True)
    observations = _observations(env, 8)
    np.testing.assert_array_equal(
        agent.predict(observations)[0], SB3Agent(model, env).predict(observations)[0]
    )
    assert isinstance(load_agent(folder), type(load_policy(folder)))


def test_a_folder_that_is_not_an_export_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match=CONFIG_FILE):
        load_policy(tmp_path)
    (tmp_path / CONFIG_FILE).write_text(json.dumps({"format": "other"}))
    (tmp_path / WEIGHTS_FILE).write_bytes(b"")
    with pytest.raises(ValueError, match="not a slippery-biped-policy config"):
        load_policy(tmp_path)


def test_shipped_agents_lists_the_exported_folders(trained, tmp_path):
    name, model, env, folder = trained
    assert shipped_agents(tmp_path) == []
    export_policy(
        model,
        tmp_path / name,
        name=name,
        env_id=LATEST_ENV_ID,
        env_kwargs=ENV_KWARGS,
        training={},
        vec_normalize=env,
    )
    (tmp_path / "notes").mkdir()  # a folder without a config is not an agent
    [agent] = shipped_agents(tmp_path)
    assert agent == ShippedAgent(name, LATEST_ENV_ID, {"friction": [0.05, 1.0]}, tmp_path / name)
    observations = _observations(env, 8)
    np.testing.assert_array_equal(
        agent.load().predict(observations)[0], load_policy(folder).predict(observations)[0]
    )


@pytest.mark.parametrize("agent", shipped_agents(), ids=lambda agent: agent.name)
def test_the_shipped_agents_load_without_unpickling_and_act_in_their_env(agent, monkeypatch):
    assert (agent.path / "card.md").is_file()
    _forbid_unpickling(monkeypatch)
    policy = agent.load()
    env = gym.make(agent.env_id, **{**agent.env_kwargs, "friction": 1.0})
    observation, _ = env.reset(seed=123)
    for _ in range(100):
        action, _ = policy.predict(observation)
        assert env.action_space.contains(action)
        observation, _, terminated, _, _ = env.step(action)
        assert not terminated
    env.close()
