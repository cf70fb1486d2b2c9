"""Atomic writes: a file or a folder is replaced whole, or left as it was.

Everything the package and its tools save (gaits, run folders, results tables, the compile cache,
checkpoints, exported agents) is written through here, so that a crash, a kill or a full disk at
any instant never leaves half a file: a reader sees the old content or the new, never a mix, and
two writers racing for one name leave one complete version. The content goes to a temporary name
in the target's own folder (so the final move stays on one filesystem, where ``os.replace`` is
atomic) and is moved onto the target only once it is complete and flushed to disk.

Temporary names start with a dot and contain ``.tmp`` (``.NAME.XXXXXXXX.tmp.EXT``), so globs for
finished files skip them and a cleaner can find what a killed writer left behind
(``slippery_biped_env.evaluation.harness`` removes ``.*.tmp*``).

This module imports nothing of the package, so every layer may use it.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = [
    "FILE_MODE",
    "atomic_path",
    "replace_folder",
    "staged_folder",
    "write_bytes",
    "write_text",
]

FILE_MODE = 0o644
"""Permissions of a written file: readable by everyone, as an ordinary ``open`` would leave it
(a temporary file is created private, 0o600, which would otherwise stick to the target)."""


@contextmanager
def atomic_path(path: str | Path, *, mode: int = FILE_MODE) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; moved onto ``path`` if the block succeeds.

    For writers that want a file name rather than bytes (matplotlib's ``savefig``, a video
    writer): the temporary name keeps the file's extension, since such writers choose their
    format by it. When the block returns, the file is flushed to disk, given ``mode`` and moved
    onto ``path``; when it raises, the temporary is removed and ``path`` is untouched. The folder
    must exist.
    """
    path = Path(path)
    descriptor, name = tempfile.mkstemp(
        dir=path.parent, prefix=f".{path.name}.", suffix=f".tmp{path.suffix}"
    )
    os.close(descriptor)
    temporary = Path(name)
    try:
        yield temporary
        with open(temporary, "r+b") as file:  # on disk before the rename makes it visible
            os.fsync(file.fileno())
        temporary.chmod(mode)
        os.replace(temporary, path)
    finally:
        if temporary.exists():
            temporary.unlink()


def write_bytes(path: str | Path, data: bytes, *, mode: int = FILE_MODE) -> Path:
    """Replace the file ``path`` with ``data`` atomically (see the module); returns ``path``."""
    with atomic_path(path, mode=mode) as temporary:
        temporary.write_bytes(data)
    return Path(path)


def write_text(path: str | Path, text: str, *, mode: int = FILE_MODE) -> Path:
    """Replace the file ``path`` with ``text`` (UTF-8) atomically (see the module)."""
    with atomic_path(path, mode=mode) as temporary:
        temporary.write_text(text, encoding="utf-8")
    return Path(path)


def replace_folder(source: str | Path, target: str | Path) -> Path:
    """Move the finished folder ``source`` onto ``target``, replacing any folder there whole.

    A folder cannot be renamed onto a non-empty one, so an old ``target`` is first renamed aside
    (to a dot name) and removed after the new one is in place: a reader finds the old folder,
    then for an instant none, then the new one, never a half-deleted or half-filled folder.
    ``source`` must be on the same filesystem as ``target`` (best: in the same parent folder).
    """
    target = Path(target)
    old = target.with_name(f".{target.name}.{uuid.uuid4().hex}.old.tmp")
    if target.exists():
        os.replace(target, old)
    os.replace(source, target)
    shutil.rmtree(old, ignore_errors=True)
    return target


@contextmanager
def staged_folder(target: str | Path) -> Iterator[Path]:
    """A new empty folder beside ``target`` to fill; it replaces ``target`` if the block succeeds.

    On success the staging folder is moved onto ``target`` with :func:`replace_folder`; when the
    block raises it is removed and ``target`` is untouched. The parent folder is created.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp"))
    try:
        yield staging
        replace_folder(staging, target)
    finally:
        if staging.exists():
            shutil.rmtree(staging)
