"""Several robots in one process as one Gymnasium ``VectorEnv``.

``gym.make_vec("SlipperyBiped-v2", num_envs=N, vectorization_mode="vector_entry_point")`` makes a
:class:`SlipperyBipedVectorEnv`: N robots, each a :class:`~.slippery_biped.SlipperyBipedEnv`
with the same keyword arguments and its own physics, stepped in one call. Env ``i`` behaves
exactly as a single env made with the same arguments and reset with seed ``seed + i``: the same
observations, rewards, endings and infos, bit for bit (its friction, start noise and events are
its own). It carries no checker or order-enforcing wrapper per robot.

Autoreset: Gymnasium's same-step mode (``AutoresetMode.SAME_STEP``). When an env terminates or is
truncated, it is reset within the same ``step``: the observation returned is the new episode's
first, and ``infos["final_obs"]`` and ``infos["final_info"]`` (masked by ``infos["_final_obs"]``)
hold the ended episode's last observation and info. Stable-Baselines3 expects exactly this
(``slippery_biped_env.agents.envs.VectorEnvAdapter`` turns it into its ``VecEnv``).

Infos follow Gymnasium's vector convention (a dict of arrays with ``_key`` masks), built once per
step; :meth:`SlipperyBipedVectorEnv.step_envs` returns each env's own info dict instead, which
is cheaper when the caller wants them one by one.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from gymnasium.wrappers import TimeLimit

from slippery_biped_env.envs.slippery_biped import SlipperyBipedEnv

__all__ = ["SlipperyBipedVectorEnv", "add_info"]


def add_info(
    vector_infos: dict[str, Any], env_info: dict[str, Any], env_num: int, num_envs: int
) -> dict[str, Any]:
    """Gymnasium's ``VectorEnv._add_info``, the same dict of arrays and masks for the same
    infos, without its cost: it allocates a new mask for every key of every env, even where
    the mask is there already, which made it 40 % of a robot's step with this env's infos."""
    for key, value in env_info.items():
        if key == "final_obs":  # (an object array: each env's own observation)
            array = vector_infos.get(key)
            if array is None:
                array = np.full(num_envs, fill_value=None, dtype=object)
            array[env_num] = value
        elif isinstance(value, dict):
            array = add_info(vector_infos.get(key, {}), value, env_num, num_envs)
        else:
            array = vector_infos.get(key)
            if array is None:  # (typed by the first env that has the key, as Gymnasium's)
                array = _column_for(value, num_envs)
            array[env_num] = value
        mask = vector_infos.get(f"_{key}")
        if mask is None:
            mask = np.zeros(num_envs, dtype=np.bool_)
        mask[env_num] = True
        vector_infos[key], vector_infos[f"_{key}"] = array, mask
    return vector_infos


def _kind_of(value: Any) -> str:
    """How Gymnasium's vector infos hold a value's column: ``"number"`` (an array typed as the
    value), ``"array"`` (the values stacked) or ``"object"`` (each value as it is)."""
    if type(value) in (int, float, bool) or issubclass(type(value), np.number):
        return "number"
    return "array" if isinstance(value, np.ndarray) else "object"


def _column_for(value: Any, num_envs: int) -> np.ndarray:
    """Gymnasium's empty column for an info value (:func:`_kind_of`)."""
    kind = _kind_of(value)
    if kind == "number":
        return np.zeros(num_envs, dtype=type(value))
    if kind == "array":
        return np.zeros((num_envs, *value.shape), dtype=value.dtype)
    return np.full(num_envs, fill_value=None, dtype=object)


def _same_flat_keys(infos: list[dict[str, Any]]) -> bool:
    """Whether every env's info has the same keys in the same order, none of them a nested
    dict or ``final_obs`` (a step in which no env ended)."""
    keys = list(infos[0])
    return (
        "final_obs" not in keys
        and all(list(info) == keys for info in infos)
        and not any(isinstance(value, dict) for value in infos[0].values())
    )


def _merged_by_key(infos: list[dict[str, Any]]) -> dict[str, Any]:
    """:func:`add_info` over ``infos`` that pass :func:`_same_flat_keys`, a column at a time:
    the same arrays (typed by the first env's value, as Gymnasium's), every mask all true.

    The columns are the infos' values transposed in one pass, and each array is made from
    its column at once: filling empty arrays key by key cost twice as much (260 against 140
    us for 16 robots, 5 % of their step)."""
    num_envs = len(infos)
    all_true = np.ones(num_envs, dtype=np.bool_)
    merged: dict[str, Any] = {}
    columns = zip(*[info.values() for info in infos], strict=True)
    for key, column in zip(infos[0], columns, strict=True):
        first = column[0]
        kind = _kind_of(first)
        if kind == "number":
            array = np.array(column, dtype=type(first))
        elif kind == "array":
            array = _stacked(column, first, num_envs)
        else:  # (each value as it is: an array made from tuples or lists would take rows)
            array = np.fromiter(column, dtype=object, count=num_envs)
        merged[key], merged[f"_{key}"] = array, all_true.copy()
    return merged


def _stacked(column: tuple[Any, ...], first: np.ndarray, num_envs: int) -> np.ndarray:
    """A column of arrays stacked as Gymnasium stacks it: at once when the rows stack, else row
    by row into the first's shape (rows that broadcast into it; others raise, as there)."""
    try:
        array = np.array(column, dtype=first.dtype)
    except (TypeError, ValueError):
        array = None
    if array is None or array.shape != (num_envs, *first.shape):
        array = _column_for(first, num_envs)
        for i, value in enumerate(column):
            array[i] = value
    return array


class SlipperyBipedVectorEnv(VectorEnv):
    """``num_envs`` SlipperyBiped robots (see the module docstring).

    Args:
        num_envs: robots.
        max_episode_steps: each robot's time limit (``gymnasium.wrappers.TimeLimit``; ``None``:
            none). ``gym.make_vec`` passes the registration's.
        wrapper: applied to each robot's env after its time limit (for instance a wrapper that
            draws each episode's friction, or one that summarises episodes).
        **env_kwargs: :class:`SlipperyBipedEnv`'s arguments, the same for every robot.
    """

    metadata = {  # noqa: RUF012  (Gymnasium's own declaration: an instance attribute)
        "autoreset_mode": AutoresetMode.SAME_STEP,
        "render_modes": [],
    }

    def __init__(
        self,
        num_envs: int = 1,
        *,
        max_episode_steps: int | None = None,
        wrapper: Callable[[gym.Env], gym.Env] | None = None,
        **env_kwargs: Any,
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, not {num_envs!r}")
        if env_kwargs.get("render_mode") is not None:
            raise ValueError(
                "SlipperyBipedVectorEnv does not render: make a single env to render one robot"
            )
        if max_episode_steps is not None and max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be at least 1, not {max_episode_steps}")
        self.num_envs = num_envs
        self.envs: list[gym.Env] = []
        for _ in range(num_envs):
            env: gym.Env = SlipperyBipedEnv(**env_kwargs)
            if max_episode_steps is not None:
                env = TimeLimit(env, max_episode_steps)
            self.envs.append(wrapper(env) if wrapper is not None else env)
        first = self.envs[0]
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        shape, dtype = self.single_observation_space.shape, self.single_observation_space.dtype
        assert shape is not None and dtype is not None  # (a Box)
        self._observations = np.zeros((num_envs, *shape), dtype)
        self._rewards = np.zeros(num_envs)
        self._terminations = np.zeros(num_envs, dtype=np.bool_)
        self._truncations = np.zeros(num_envs, dtype=np.bool_)
        #: Each env's info of the last reset or step (after an autoreset: the new episode's
        #: reset info, with ``final_obs`` and ``final_info`` of the one that ended).
        self.env_infos: list[dict[str, Any]] = [{} for _ in range(num_envs)]

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every env: env ``i`` with seed ``seed + i`` (or ``seed[i]`` for a sequence)."""
        if seed is None or isinstance(seed, int):
            seeds: list[int | None] = [
                None if seed is None else seed + i for i in range(self.num_envs)
            ]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed needs {self.num_envs} entries, not {len(seeds)}")
        for i, env in enumerate(self.envs):
            self._observations[i], self.env_infos[i] = env.reset(seed=seeds[i], options=options)
        return self._observations.copy(), self._merged(self.env_infos)

    def step_envs(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """:meth:`step`, with each env's own info dict (a list) instead of the merged infos."""
        actions = np.asarray(actions)
        if actions.shape != self.action_space.shape:
            raise ValueError(
                f"actions must have shape {self.action_space.shape}, not {actions.shape}"
            )
        for i, env in enumerate(self.envs):
            observation, reward, terminated, truncated, info = env.step(actions[i])
            self._rewards[i] = reward
            self._terminations[i], self._truncations[i] = terminated, truncated
            if terminated or truncated:  # same-step autoreset
                final = {"final_obs": observation, "final_info": info}
                observation, info = env.reset()
                info = {**info, **final}
            self._observations[i], self.env_infos[i] = observation, info
        return (
            self._observations.copy(),
            self._rewards.copy(),
            self._terminations.copy(),
            self._truncations.copy(),
            list(self.env_infos),
        )

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        observations, rewards, terminations, truncations, infos = self.step_envs(actions)
        return observations, rewards, terminations, truncations, self._merged(infos)

    def _merged(self, infos: list[dict[str, Any]]) -> dict[str, Any]:
        """Gymnasium's vector infos: a dict of arrays with ``_key`` masks."""
        if _same_flat_keys(infos):
            return _merged_by_key(infos)
        merged: dict[str, Any] = {}
        for i, info in enumerate(infos):
            merged = add_info(merged, info, i, self.num_envs)
        return merged

    def close_extras(self, **kwargs: Any) -> None:
        for env in self.envs:
            env.close()
