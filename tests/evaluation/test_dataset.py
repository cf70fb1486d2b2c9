"""The Minari export: it loads, carries each episode's friction, and replays exactly."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("minari")
pytest.importorskip("h5py")

from slippery_biped_env.evaluation.dataset import _minari_root, dataset_id, save_reference_dataset


def test_dataset_loads_and_replaying_its_actions_reproduces_its_observations(tmp_path):
    import minari

    root = tmp_path / "datasets"
    identifier = save_reference_dataset(
        root,
        "reference-slippery",
        "slippery-0.30",
        "pd",
        [0.1, 1.0],
        episodes=3,
        episode_seconds=1.0,
    )
    assert (
        identifier
        == dataset_id("slippery-0.30", "pd")
        == ("slippery-biped/reference/slippery-0p30-pd-v0")
    )
    assert not [p for p in root.iterdir() if p.name.startswith(".staging")]
    with _minari_root(root):
        dataset = minari.load_dataset(identifier)
        assert dataset.total_episodes == 3
        metadata = list(dataset.storage.get_episode_metadata(range(3)))
        assert [float(m["options"]["friction"]) for m in metadata] == [0.1, 1.0, 0.1]
        env = dataset.recover_environment()
        for episode, meta in zip(dataset.iterate_episodes(), metadata, strict=True):
            observation, info = env.reset(seed=int(meta["seed"]), options=dict(meta["options"]))
            assert info["mu"] == float(meta["options"]["friction"])
            replayed = [observation]
            for action in episode.actions:
                observation, *_ = env.step(action)
                replayed.append(observation)
            np.testing.assert_array_equal(np.array(replayed), episode.observations)
        env.close()


def test_a_relative_dataset_folder_works(tmp_path, monkeypatch):
    """``eval.py --save-dataset`` with a relative ``--out`` (the default ``runs/...`` is one):
    Minari must not join the relative path a second time."""
    import minari

    monkeypatch.chdir(tmp_path)
    identifier = save_reference_dataset(
        Path("runs/eval/datasets"),
        "reference-slippery",
        "slippery-0.30",
        "pd",
        [1.0],
        episodes=1,
        episode_seconds=0.2,
    )
    with _minari_root(tmp_path / "runs/eval/datasets"):
        assert minari.load_dataset(identifier).total_episodes == 1
