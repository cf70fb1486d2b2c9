"""Training environments: the env with an episode summary, vectorised and observation-normalised.

Everything here goes through the registered env ids (``gym.make``, ``gym.make_vec``) and the
env's documented ``info`` keys, so it keeps working whatever physics runs underneath. Several envs
are one :class:`~slippery_biped_env.envs.vector.SlipperyBipedVectorEnv` (``vec_env="batched"``,
the default) behind :class:`VectorEnvAdapter`, SB3's ``VecEnv`` interface, or SB3's own
``DummyVecEnv``/``SubprocVecEnv`` over single envs; all three give the same episodes.
"""

from __future__ import annotations

import math
import signal
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from stable_baselines3.common.env_util import is_wrapped
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecNormalize
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

import slippery_biped_env  # noqa: F401  (registers the envs)
from slippery_biped_env.envs.task import FALL_REASONS
from slippery_biped_env.metrics import walks

__all__ = [
    "SUMMARY_KEY",
    "VEC_ENVS",
    "EpisodeSummary",
    "FrictionBands",
    "VectorEnvAdapter",
    "episode_outcome",
    "make_vec_env",
]

#: How :func:`make_vec_env` steps several envs: one batched VectorEnv in this process, SB3's
#: DummyVecEnv (single envs, this process) or SubprocVecEnv (one worker process each).
VEC_ENVS = ("batched", "dummy", "subproc")

#: The ``info`` key under which :class:`EpisodeSummary` reports a finished episode.
SUMMARY_KEY = "episode_summary"


def episode_outcome(termination_reason: str | None) -> str:
    """``"fall"`` (a reason in :data:`FALL_REASONS`), ``"fault"`` (any other reason: a physics
    fault, whatever its name) or ``"time_limit"`` (no reason: the episode was truncated)."""
    if termination_reason is None:
        return "time_limit"
    return "fall" if termination_reason in FALL_REASONS else "fault"


class FrictionBands(gym.Wrapper):
    """Draws each episode's mu from friction bands held at fixed shares of the episodes.

    Training on mu drawn from one range gives the low-friction edge, where the agent has the most
    to learn, the smallest share of the episodes, and a policy forgets what it learnt there while
    it refines dry-ground walking. Here each reset first picks a band ``(low, high, share)`` with
    probability ``share``, then mu log-uniformly inside it, and resets the env with it
    (``options={"friction": mu}``; an explicit friction in the reset's options wins). The band of
    the episode is ``info["friction_band"]`` (its index, of ``info["friction_band_count"]``), for
    logging: training logs the share each band got as ``friction_bands/share_<index>``.
    """

    def __init__(self, env: gym.Env, bands: Sequence[Sequence[float]]):
        super().__init__(env)
        self.bands = self.check(bands)
        self._shares = np.array([share for *_, share in self.bands])
        self._band = 0
        self._generator = np.random.default_rng()

    @staticmethod
    def check(bands: Sequence[Sequence[float]]) -> tuple[tuple[float, float, float], ...]:
        """The bands as floats, or a ValueError that names what is wrong with them."""
        if not bands:
            raise ValueError("FrictionBands needs at least one (low, high, share) band")
        checked = []
        for band in bands:
            if len(band) != 3:
                raise ValueError(f"a friction band is (low, high, share), not {band!r}")
            low, high, share = (float(v) for v in band)
            if not (0 < low < high and math.isfinite(high)):
                raise ValueError(f"a friction band needs 0 < low < high, not {band!r}")
            if not (share > 0 and math.isfinite(share)):
                raise ValueError(f"a friction band's share must be positive, not {band!r}")
            checked.append((low, high, share))
        total = sum(share for *_, share in checked)
        if abs(total - 1.0) > 1e-9:
            raise ValueError(f"the friction bands' shares must sum to 1, not {total:g}")
        return tuple(checked)

    def draw(self) -> tuple[int, float]:
        """The next episode's band (its index) and mu: the band with probability ``share``,
        then mu log-uniformly inside it."""
        generator = self._generator
        band = int(generator.choice(len(self.bands), p=self._shares))
        low, high, _ = self.bands[band]
        return band, float(np.exp(generator.uniform(np.log(low), np.log(high))))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        options = dict(options or {})
        if seed is not None:  # (a stream of its own, from the same seed as the env's)
            self._generator = np.random.default_rng([seed, 31337])
        self._band, mu = self.draw()
        options.setdefault("friction", mu)
        observation, info = self.env.reset(seed=seed, options=options)
        info["friction_band"], info["friction_band_count"] = self._band, len(self.bands)
        return observation, info

    def step(self, action: Any):
        observation, reward, terminated, truncated, info = self.env.step(action)
        info["friction_band"], info["friction_band_count"] = self._band, len(self.bands)
        return observation, reward, terminated, truncated, info


class EpisodeSummary(gym.Wrapper):
    """Adds ``info["episode_summary"]`` to an episode's last step: how it walked, in SI units.

    Keys: ``termination_reason`` (None at the time limit), ``outcome`` (see
    :func:`episode_outcome`), ``walking`` (survived with a mean speed of at least half the gait's
    nominal speed), ``duration_s``, ``distance_m`` (hip, from the reset), ``speed_mps``,
    ``mcot_plus`` (the whole episode; NaN without forward progress), ``steps_walked``,
    ``slip_per_step_m`` (NaN before the first step) and ``mu`` (under the first stance foot);
    under :class:`FrictionBands`, also ``friction_band`` and ``friction_band_count``.
    """

    def __init__(self, env: gym.Env):
        super().__init__(env)
        walker: Any = env.unwrapped
        self._period_s = float(walker.control_period)
        self._nominal_speed_mps = float(walker.gait.speed_mps)
        self._start_x_m, self._start_mu, self._steps = 0.0, math.nan, 0

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        observation, info = self.env.reset(**kwargs)
        self._start_x_m, self._start_mu, self._steps = info["x_position"], info["mu"], 0
        return observation, info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        observation, reward, terminated, truncated, info = self.env.step(action)
        self._steps += 1
        if terminated or truncated:
            summary = self._summary(info, terminated)
            if "friction_band" in info:
                summary["friction_band"] = info["friction_band"]
                summary["friction_band_count"] = info["friction_band_count"]
            info = {**info, SUMMARY_KEY: summary}
        return observation, reward, terminated, truncated, info

    def _summary(self, info: dict[str, Any], terminated: bool) -> dict[str, Any]:
        reason = info["termination_reason"] if terminated else None
        duration_s = self._steps * self._period_s
        distance_m = float(info["x_position"]) - self._start_x_m
        speed_mps = distance_m / duration_s
        steps = int(info["steps_walked"])
        return {
            "termination_reason": reason,
            "outcome": episode_outcome(reason),
            "walking": walks(not terminated, speed_mps, self._nominal_speed_mps),
            "duration_s": duration_s,
            "distance_m": distance_m,
            "speed_mps": speed_mps,
            "mcot_plus": float(info["mcot_plus"]) if distance_m > 0 else math.nan,
            "steps_walked": steps,
            "slip_per_step_m": float(info["slip_distance"]) / steps if steps else math.nan,
            "mu": self._start_mu,
        }


class VectorEnvAdapter(VecEnv):
    """A Gymnasium ``VectorEnv`` with same-step autoreset, as stable-baselines3's ``VecEnv``.

    What SB3's ``DummyVecEnv`` over ``Monitor``-wrapped single envs gives, from one
    :class:`~slippery_biped_env.envs.vector.SlipperyBipedVectorEnv`: ``dones`` (terminated or
    truncated), each env's info of the step with ``TimeLimit.truncated``, and at an episode's end
    its last info with ``terminal_observation`` and Monitor's ``episode`` (return ``r``, length
    ``l``, wall time ``t`` since the adapter was made); the new episode's first info goes to
    ``reset_infos``. Infos are fresh dicts every step, so they are not deep-copied.
    """

    def __init__(self, vector_env: Any):
        self.vector_env = vector_env
        n = vector_env.num_envs
        super().__init__(n, vector_env.single_observation_space, vector_env.single_action_space)
        self._actions: np.ndarray | None = None
        self._returns = np.zeros(n)
        self._lengths = np.zeros(n, dtype=int)
        self._started = time.time()

    def reset(self) -> np.ndarray:
        options = self._options[0] or None
        if any((other or None) != options for other in self._options):
            raise ValueError("a batched env resets every env with the same options")
        observations, _ = self.vector_env.reset(seed=list(self._seeds), options=options)
        self.reset_infos = list(self.vector_env.env_infos)
        self._returns[:], self._lengths[:] = 0.0, 0
        self._reset_seeds()
        self._reset_options()
        return observations

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        observations, rewards, terminations, truncations, env_infos = self.vector_env.step_envs(
            self._actions
        )
        self._returns += rewards
        self._lengths += 1
        dones = terminations | truncations
        infos: list[dict[str, Any]] = []
        for i, info in enumerate(env_infos):
            if dones[i]:
                self.reset_infos[i] = {
                    k: v for k, v in info.items() if k not in ("final_obs", "final_info")
                }
                info = dict(info["final_info"])
                info["terminal_observation"] = env_infos[i]["final_obs"]
                info["episode"] = {
                    "r": round(float(self._returns[i]), 6),
                    "l": int(self._lengths[i]),
                    "t": round(time.time() - self._started, 6),
                }
                self._returns[i], self._lengths[i] = 0.0, 0
            else:
                info = dict(info)
            info["TimeLimit.truncated"] = bool(truncations[i] and not terminations[i])
            infos.append(info)
        return observations, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self.vector_env.close()

    def _targets(self, indices: VecEnvIndices) -> list[gym.Env]:
        return [self.vector_env.envs[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [env.get_wrapper_attr(attr_name) for env in self._targets(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for env in self._targets(indices):
            setattr(env, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        return [
            env.get_wrapper_attr(method_name)(*method_args, **kwargs)
            for env in self._targets(indices)
        ]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        # The adapter gives Monitor's episode statistics itself.
        targets = self._targets(indices)
        return [wrapper_class is Monitor or is_wrapped(env, wrapper_class) for env in targets]


def _env_factory(
    env_id: str,
    env_kwargs: Mapping[str, Any],
    in_worker: bool,
    friction_bands: Sequence[Sequence[float]] | None = None,
) -> Callable[[], gym.Env]:
    def make() -> gym.Env:
        # Ctrl-C reaches every process of the terminal's group; only the trainer may act on it
        # (it checkpoints first), so worker processes ignore it.
        if in_worker:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        env = gym.make(env_id, **env_kwargs)
        if friction_bands:
            env = FrictionBands(env, friction_bands)
        return Monitor(EpisodeSummary(env))

    return make


def make_vec_env(
    env_id: str,
    env_kwargs: Mapping[str, Any],
    n_envs: int,
    *,
    vec_env: Literal["batched", "dummy", "subproc"] = "batched",
    normalize_reward: bool = False,
    gamma: float = 0.99,
    clip_obs: float = 10.0,
    friction_bands: Sequence[Sequence[float]] | None = None,
) -> VecNormalize:
    """``n_envs`` envs of ``env_id`` with ``env_kwargs``, each with an :class:`EpisodeSummary`
    and SB3's ``Monitor`` statistics, under a ``VecNormalize`` that normalises observations (and
    rewards, if asked, by the running std of the ``gamma``-discounted return). ``"batched"``: one
    ``gym.make_vec`` VectorEnv in this process (:class:`VectorEnvAdapter`); ``"dummy"``: single
    envs in this process; ``"subproc"``: one worker process each. With ``friction_bands``, each
    env draws its episodes' mu through :class:`FrictionBands`."""
    if n_envs < 1:
        raise ValueError(f"n_envs must be at least 1, not {n_envs}")
    if vec_env not in VEC_ENVS:
        raise ValueError(f"vec_env must be one of {VEC_ENVS}, not {vec_env!r}")
    envs: VecEnv
    if vec_env == "batched":

        def wrap(env: gym.Env) -> gym.Env:
            return EpisodeSummary(FrictionBands(env, friction_bands) if friction_bands else env)

        vector = gym.make_vec(
            env_id, n_envs, vectorization_mode="vector_entry_point", wrapper=wrap, **env_kwargs
        )
        envs = VectorEnvAdapter(vector)
        return VecNormalize(
            envs, norm_obs=True, norm_reward=normalize_reward, clip_obs=clip_obs, gamma=gamma
        )
    factories = [
        _env_factory(env_id, env_kwargs, vec_env == "subproc", friction_bands)
        for _ in range(n_envs)
    ]
    envs = DummyVecEnv(factories) if vec_env == "dummy" else SubprocVecEnv(factories)
    return VecNormalize(
        envs, norm_obs=True, norm_reward=normalize_reward, clip_obs=clip_obs, gamma=gamma
    )
