"""Reference-controller rollouts as Farama Minari datasets, for offline RL.

One dataset per reference policy and gait, e.g. ``slippery-biped/reference/slippery-0p30-pd-v0``
(Minari ids allow no dots in names), written under ``<run>/datasets`` (a Minari root: point
``MINARI_DATASETS_PATH`` at it). The env of a dataset draws friction from a range; each episode
fixes its own with ``reset(seed=..., options={"friction": mu})``, and Minari keeps both seed and
options in the episode's metadata, so the friction of every episode is there and replaying it is
exact::

    import minari
    dataset = minari.load_dataset("slippery-biped/reference/slippery-0p30-pd-v0")
    env = dataset.recover_environment()
    meta = next(iter(dataset.storage.get_episode_metadata([0])))
    observation, _ = env.reset(seed=int(meta["seed"]), options=dict(meta["options"]))

Episodes are recorded with plain lists into Minari's ``EpisodeBuffer`` (its ``DataCollector``
would need JAX only to append steps). A dataset is built in a temporary root and moved into place,
so an interrupted export leaves no half-written dataset.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import warnings
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from slippery_biped_env.atomic import replace_folder
from slippery_biped_env.evaluation.episode import play_episode
from slippery_biped_env.evaluation.policies import load_policy
from slippery_biped_env.evaluation.runner import make_env

__all__ = ["NAMESPACE", "dataset_id", "minari_available", "save_reference_dataset"]

NAMESPACE = "slippery-biped/reference"


@dataclass
class _Transitions:
    """One episode's columns, as Minari's ``EpisodeBuffer`` takes them (the start's observation
    first, then one row per step)."""

    observations: list[np.ndarray] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    terminations: list[bool] = field(default_factory=list)
    truncations: list[bool] = field(default_factory=list)

    def reset(self, observation: np.ndarray, info: dict[str, Any]) -> None:
        self.observations.append(observation)

    def step(self, step, observation, action, reward, terminated, truncated, info) -> None:
        self.observations.append(observation)
        self.actions.append(action)
        self.rewards.append(float(reward))
        self.terminations.append(bool(terminated))
        self.truncations.append(bool(truncated))


def minari_available() -> bool:
    try:
        import h5py  # noqa: F401
        import minari  # noqa: F401
    except ImportError:
        return False
    return True


def dataset_id(gait: str, controller: str) -> str:
    return f"{NAMESPACE}/{gait.replace('.', 'p')}-{controller}-v0"


@contextmanager
def _minari_root(root: Path):
    previous = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        yield
    finally:
        if previous is None:
            del os.environ["MINARI_DATASETS_PATH"]
        else:
            os.environ["MINARI_DATASETS_PATH"] = previous


def save_reference_dataset(
    root: Path,
    agent: str,
    gait: str,
    controller: str,
    frictions: Sequence[float],
    episodes: int,
    episode_seconds: float,
) -> str:
    """Record ``episodes`` episodes of a reference (seeds 0, 1, ...; friction cycling through
    ``frictions``) and write them as a Minari dataset under ``root``; returns the dataset id.

    An episode whose simulation hangs (a step past ``runner.STEP_TIMEOUT_S``) is left out, so
    the ids of the episodes kept need not be consecutive seeds: each keeps its seed."""
    import minari
    from minari.data_collector.episode_buffer import EpisodeBuffer

    if episodes < 1:
        raise ValueError(f"--dataset-episodes must be at least 1, not {episodes}")
    # Minari joins a relative MINARI_DATASETS_PATH to the data path a second time: absolute only.
    root = Path(root).resolve()
    identifier = dataset_id(gait, controller)
    kwargs = {
        "gait": gait,
        "reference_controller": controller,
        "friction": (min(frictions), max(frictions)),
    }
    env = make_env(kwargs, episode_seconds)
    policy = load_policy(agent, env.action_space)
    buffers: list[EpisodeBuffer] = []
    for episode in range(episodes):
        mu = float(frictions[episode % len(frictions)])
        options = {"friction": mu}
        recorded = _Transitions()
        played = play_episode(
            env,
            policy,
            seed=episode,
            options=options,
            on_reset=recorded.reset,
            on_step=recorded.step,
            action_dtype=env.action_space.dtype,
        )
        if played.timed_out:  # the simulator hung: leave the episode out, start a fresh env
            env.close()
            env = make_env(kwargs, episode_seconds)
            continue
        buffers.append(
            EpisodeBuffer(
                id=len(buffers),
                seed=episode,
                options=options,
                observations=recorded.observations,
                actions=recorded.actions,
                rewards=recorded.rewards,
                terminations=recorded.terminations,
                truncations=recorded.truncations,
                infos={},
            )
        )
    root.mkdir(parents=True, exist_ok=True)
    # Minari writes a whole root (namespace files beside the dataset's folder), not one folder, so
    # the staging is a root of its own rather than a staged_folder: the dataset's folder moves in
    # whole (replace_folder), the namespace files one by one (each os.replace is atomic).
    staging = Path(tempfile.mkdtemp(dir=root, prefix=".staging-"))
    try:
        with _minari_root(staging), warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*is set to None.*", category=UserWarning)
            minari.create_dataset_from_buffers(
                identifier,
                buffers,
                env=env,
                eval_env=env.spec,
                algorithm_name=f"{agent} ({controller} reference controller, zero residual)",
                description=(
                    f"{episodes} episodes of the HZD reference controller ({controller}) on the "
                    f"{gait} gait of {getattr(env.spec, 'id', 'SlipperyBiped')}, "
                    f"{episode_seconds:g} s each; friction per "
                    "episode in the episode metadata's options (reset(seed, options) replays it)."
                ),
            )
        target = root / identifier.rsplit("/", 1)[0]
        target.mkdir(parents=True, exist_ok=True)
        name = identifier.rsplit("/", 1)[1]
        for level in (NAMESPACE.split("/")[0], NAMESPACE):  # the namespace files Minari writes
            source = staging / level / "namespace_metadata.json"
            if source.exists():
                (root / level).mkdir(parents=True, exist_ok=True)
                os.replace(source, root / level / "namespace_metadata.json")
        replace_folder(staging / identifier, target / name)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
        env.close()
    return identifier
