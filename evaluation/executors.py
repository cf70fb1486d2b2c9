"""Where episodes run: a pool of local processes (the default) or Ray tasks (``--executor ray``).

Both run the same function, :func:`evaluation.runner.run_chunk`, on the same chunks, so their
results are identical; only the scheduling differs. A chunk is every seed of one env config, so a
worker builds an env once and resets it per episode. Chunks are handed out highest friction
first: those episodes survive longest, and starting them early keeps the cores busy to the end.
No distribution layer is built here: Ray schedules across a cluster when given ``--address``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from itertools import groupby
from multiprocessing import get_context
from pathlib import Path
from typing import Protocol

from evaluation.results import EpisodeResult
from evaluation.runner import run_chunk
from evaluation.sweep import EpisodeSpec

__all__ = [
    "Executor",
    "LocalExecutor",
    "RayExecutor",
    "SerialExecutor",
    "chunks",
    "ray_available",
]

OnChunk = Callable[[list[EpisodeResult]], None]


def chunks(specs: list[EpisodeSpec]) -> list[list[EpisodeSpec]]:
    """Episodes grouped by env config (each group one unit of work), highest friction first."""
    ordered = sorted(specs, key=lambda s: (-s.mu, s.key))
    return [list(group) for _, group in groupby(ordered, key=lambda s: s.config)]


class Executor(Protocol):
    workers: int

    def run(
        self,
        work: list[list[EpisodeSpec]],
        episode_seconds: float,
        transient_seconds: float,
        on_chunk: OnChunk,
    ) -> None:
        """Run every chunk, calling ``on_chunk`` with each chunk's results as it finishes."""


def _single_threaded() -> None:
    """Worker start-up: one thread per process for the numeric libraries (torch, BLAS), since
    the processes themselves fill the cores."""
    for variable in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[variable] = "1"


@dataclass
class SerialExecutor:
    """This process, one chunk after the other (``--workers 1``: no start-up of other processes,
    and what a debugger or profiler sees)."""

    workers: int = 1

    def run(self, work, episode_seconds, transient_seconds, on_chunk) -> None:
        for chunk in work:
            on_chunk(run_chunk(chunk, episode_seconds, transient_seconds))


@dataclass
class LocalExecutor:
    """A pool of ``workers`` processes on this machine (spawned: no state shared by forking)."""

    workers: int

    def run(self, work, episode_seconds, transient_seconds, on_chunk) -> None:
        if not work:
            return
        context = get_context("spawn")
        workers = min(self.workers, len(work))
        with ProcessPoolExecutor(workers, mp_context=context, initializer=_single_threaded) as pool:
            pending = {
                pool.submit(run_chunk, chunk, episode_seconds, transient_seconds) for chunk in work
            }
            try:
                while pending:
                    done, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for future in done:
                        on_chunk(future.result())
            except BaseException:
                pool.shutdown(wait=False, cancel_futures=True)
                raise


def ray_available() -> bool:
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass
class RayExecutor:
    """Ray tasks, one per chunk: a local Ray instance of ``workers`` CPUs, or the cluster at
    ``address`` (whose nodes must have this package installed)."""

    workers: int
    address: str | None = None

    def run(self, work, episode_seconds, transient_seconds, on_chunk) -> None:
        import ray

        if not work:
            return
        started_here = not ray.is_initialized()
        if started_here:
            options: dict = {"include_dashboard": False, "log_to_driver": False}
            if self.address is None:
                # Local workers import this checkout's packages, whether installed or not.
                root = str(Path(__file__).resolve().parent.parent)
                path = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)
                options |= {
                    "num_cpus": self.workers,
                    "runtime_env": {"env_vars": {"PYTHONPATH": path, "OMP_NUM_THREADS": "1"}},
                }
            ray.init(address=self.address, **options)
        try:
            task = ray.remote(num_cpus=1)(run_chunk)
            pending = [task.remote(chunk, episode_seconds, transient_seconds) for chunk in work]
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for reference in done:
                    on_chunk(ray.get(reference))
        finally:
            if started_here:
                ray.shutdown()
