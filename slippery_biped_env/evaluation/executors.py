"""Where work runs: this process, a pool of local processes (the default) or Ray tasks.

Each executor runs one picklable function on a list of items and hands every result back as it
finishes (:meth:`Executor.map`); where it runs changes the scheduling only, never the results.
``eval.py`` runs :func:`slippery_biped_env.evaluation.runner.run_chunk` on chunks of episodes
(:meth:`Executor.run`: a chunk is every seed of one env config, so a worker builds an env once and
resets it per episode; chunks are handed out highest friction first, since those episodes survive
longest and starting them early keeps the cores busy to the end). ``train.py --seeds`` runs one
training per seed the same way. No distribution layer is built here: Ray schedules across a cluster
when given ``--address``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from functools import partial
from itertools import groupby
from multiprocessing import get_context
from pathlib import Path
from typing import Any, Protocol

from slippery_biped_env.evaluation.results import EpisodeResult
from slippery_biped_env.evaluation.runner import run_chunk
from slippery_biped_env.evaluation.sweep import EpisodeSpec

__all__ = [
    "EXECUTORS",
    "Executor",
    "LocalExecutor",
    "RayExecutor",
    "SerialExecutor",
    "chunks",
    "executor_for",
    "ray_available",
]

OnChunk = Callable[[list[EpisodeResult]], None]
#: The executors by their command-line name (``--executor``).
EXECUTORS = ("local", "ray")


def chunks(specs: list[EpisodeSpec]) -> list[list[EpisodeSpec]]:
    """Episodes grouped by env config (each group one unit of work), highest friction first."""
    ordered = sorted(specs, key=lambda s: (-s.mu, s.key))
    return [list(group) for _, group in groupby(ordered, key=lambda s: s.config)]


class Executor(Protocol):
    workers: int

    def map(
        self, function: Callable[[Any], Any], items: Sequence[Any], on_result: Callable[[Any], None]
    ) -> None:
        """``function(item)`` for every item, calling ``on_result`` with each result as it
        finishes (in the order they finish). ``function`` must be picklable (a module-level
        function, or a ``functools.partial`` of one)."""

    def run(
        self,
        work: list[list[EpisodeSpec]],
        episode_seconds: float,
        transient_seconds: float,
        on_chunk: OnChunk,
    ) -> None:
        """Run every chunk, calling ``on_chunk`` with each chunk's results as it finishes."""


def executor_for(name: str, workers: int, address: str | None = None) -> Executor:
    """The executor ``--executor name`` asks for: Ray tasks, this process for a single local
    worker (no start-up of other processes, and what a debugger or profiler sees), else a pool
    of ``workers`` local processes."""
    if name not in EXECUTORS:
        raise ValueError(f"--executor must be 'local' or 'ray', not {name!r}")
    if workers < 1:
        raise ValueError(f"--workers must be at least 1, not {workers}")
    if address is not None and name != "ray":
        raise ValueError("--address is for --executor ray")
    if name == "ray":
        if not ray_available():
            raise ValueError("--executor ray needs Ray: pip install -e '.[ray]'")
        return RayExecutor(workers, address)
    return SerialExecutor() if workers == 1 else LocalExecutor(workers)


def _run_chunks(executor: Executor, work, episode_seconds, transient_seconds, on_chunk) -> None:
    task = partial(run_chunk, episode_seconds=episode_seconds, transient_seconds=transient_seconds)
    executor.map(task, work, on_chunk)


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

    def map(self, function, items, on_result) -> None:
        for item in items:
            on_result(function(item))

    def run(self, work, episode_seconds, transient_seconds, on_chunk) -> None:
        _run_chunks(self, work, episode_seconds, transient_seconds, on_chunk)


@dataclass
class LocalExecutor:
    """A pool of ``workers`` processes on this machine (spawned: no state shared by forking)."""

    workers: int

    def map(self, function, items, on_result) -> None:
        if not items:
            return
        context = get_context("spawn")
        workers = min(self.workers, len(items))
        with ProcessPoolExecutor(workers, mp_context=context, initializer=_single_threaded) as pool:
            pending = {pool.submit(function, item) for item in items}
            try:
                while pending:
                    done, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for future in done:
                        on_result(future.result())
            except BaseException:
                pool.shutdown(wait=False, cancel_futures=True)
                raise

    def run(self, work, episode_seconds, transient_seconds, on_chunk) -> None:
        _run_chunks(self, work, episode_seconds, transient_seconds, on_chunk)


def _call(function: Callable[[Any], Any], item: Any) -> Any:
    return function(item)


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
        _run_chunks(self, work, episode_seconds, transient_seconds, on_chunk)

    def map(self, function, items, on_result) -> None:
        import ray

        if not items:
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
            task = ray.remote(num_cpus=1)(_call)  # (Ray takes functions, not partials)
            pending = [task.remote(function, item) for item in items]
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for reference in done:
                    on_result(ray.get(reference))
        finally:
            if started_here:
                ray.shutdown()
