"""The evaluation harness behind ``eval.py``: sweeps of agents x controllers x gaits x friction x
seeds, run in parallel, summarised in tables, figures and a report.

One job per module: :mod:`.sweep` (the grid, expanded into episode specs), :mod:`.policies` (the
references and the shipped agents, by name), :mod:`.runner` (one episode -> one result row),
:mod:`.executors` (local processes or Ray), :mod:`.results` (the results table and atomic files),
:mod:`.stats` (Wilson intervals, median and IQR), :mod:`.summary` (cells and verdicts),
:mod:`.rollouts` (recorded episodes for figures), :mod:`.plots`, :mod:`.report`, :mod:`.video`,
:mod:`.dataset` (Minari export) and :mod:`.harness` (the whole run); :mod:`.cli` is ``eval.py``.
Dependencies point one way: the simulation layers <- :mod:`slippery_biped_env.agents` <- this
package.
"""

from typing import Any

from slippery_biped_env.evaluation.results import COLUMNS, EpisodeResult, read_results
from slippery_biped_env.evaluation.sweep import EpisodeSpec, Sweep

_HARNESS = ("RunOptions", "RunOutcome", "evaluate")


def __getattr__(name: str) -> Any:
    """The harness on first use: worker processes import this package for the runner only, and
    should not pay for the plotting and report modules."""
    if name in _HARNESS:
        from slippery_biped_env.evaluation import harness

        return getattr(harness, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "COLUMNS",
    "EpisodeResult",
    "EpisodeSpec",
    "RunOptions",
    "RunOutcome",
    "Sweep",
    "evaluate",
    "read_results",
]
