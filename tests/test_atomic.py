"""Atomic writes: the content arrives whole, nothing temporary stays, a failure changes nothing."""

from __future__ import annotations

import os
import stat

import pytest

from slippery_biped_env import atomic


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_text_and_bytes_are_written_whole_and_nothing_else_stays(tmp_path):
    text = atomic.write_text(tmp_path / "a.json", '{"mu": 0.3, "name": "glissé"}\n')
    data = atomic.write_bytes(tmp_path / "b.so", bytes(range(256)) * 100)
    assert text.read_text(encoding="utf-8") == '{"mu": 0.3, "name": "glissé"}\n'
    assert data.read_bytes() == bytes(range(256)) * 100
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "b.so"]


def test_an_existing_file_is_replaced(tmp_path):
    path = atomic.write_text(tmp_path / "report.md", "old")
    atomic.write_text(path, "new")
    assert path.read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["report.md"]


def test_files_are_readable_by_all_not_private_like_a_temporary(tmp_path):
    assert _mode(atomic.write_text(tmp_path / "a.txt", "x")) == 0o644
    assert _mode(atomic.write_bytes(tmp_path / "b.bin", b"x")) == 0o644
    assert _mode(atomic.write_bytes(tmp_path / "c.so", b"x", mode=0o755)) == 0o755


def test_an_error_while_writing_leaves_the_old_file_and_no_temporary(tmp_path):
    path = atomic.write_text(tmp_path / "results.csv", "complete\n")
    with pytest.raises(RuntimeError), atomic.atomic_path(path) as temporary:
        assert temporary.parent == tmp_path and temporary.name.startswith(".results.csv.")
        assert temporary.suffix == ".csv"  # writers that choose a format by extension see it
        temporary.write_text("half a fi")
        raise RuntimeError("killed midway")
    assert path.read_text() == "complete\n"
    assert [p.name for p in tmp_path.iterdir()] == ["results.csv"]


def test_an_unencodable_text_leaves_the_old_file(tmp_path):
    path = atomic.write_text(tmp_path / "a.txt", "old")
    with pytest.raises(UnicodeEncodeError):
        atomic.write_text(path, "half \udcff")  # a lone surrogate: UTF-8 refuses it
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_a_staged_folder_replaces_the_old_one_whole(tmp_path):
    target = tmp_path / "runs" / "step_000000000100"
    with atomic.staged_folder(target) as staging:  # the parent is created
        (staging / "model.zip").write_text("first")
        (staging / "stale.pkl").write_text("only in the first")
    with atomic.staged_folder(target) as staging:
        assert staging.parent == target.parent and (target / "stale.pkl").exists()  # old intact
        (staging / "model.zip").write_text("second")
    assert sorted(p.name for p in target.iterdir()) == ["model.zip"]
    assert (target / "model.zip").read_text() == "second"
    assert [p.name for p in target.parent.iterdir()] == [target.name]


def test_an_error_while_staging_leaves_the_old_folder_and_no_staging(tmp_path):
    target = tmp_path / "agent"
    with atomic.staged_folder(target) as staging:
        (staging / "config.json").write_text("old")
    with pytest.raises(RuntimeError), atomic.staged_folder(target) as staging:
        assert staging.name.startswith(".")  # finished-folder globs skip it
        (staging / "config.json").write_text("half")
        raise RuntimeError("killed midway")
    assert (target / "config.json").read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["agent"]


def test_replace_folder_moves_a_finished_folder_onto_a_new_name(tmp_path):
    (tmp_path / "built").mkdir()
    (tmp_path / "built" / "data.h5").write_text("x")
    atomic.replace_folder(tmp_path / "built", tmp_path / "dataset")
    assert [p.name for p in tmp_path.iterdir()] == ["dataset"]
    assert (tmp_path / "dataset" / "data.h5").read_text() == "x"
