"""The evaluation harness behind ``eval.py``: sweeps of agents x controllers x gaits x friction x
seeds, run in parallel, summarised in tables, figures and a report.

One job per module: :mod:`.sweep` (the grid, expanded into episode specs), :mod:`.policies` (the
references and the shipped agents, by name), :mod:`.runner` (one episode -> one result row),
:mod:`.executors` (local processes or Ray), :mod:`.results` (the results table and atomic files),
:mod:`.stats` (Wilson intervals, median and IQR), :mod:`.summary` (cells and verdicts),
:mod:`.rollouts` (recorded episodes for figures), :mod:`.plots`, :mod:`.report`, :mod:`.video`,
:mod:`.dataset` (Minari export) and :mod:`.harness` (the whole run); :mod:`.cli` is ``eval.py``.
Dependencies point one way: ``slippery_biped_env`` <- ``agents`` <- ``evaluation``.
"""

from evaluation.harness import RunOptions, RunOutcome, evaluate
from evaluation.results import COLUMNS, EpisodeResult, read_results
from evaluation.sweep import EpisodeSpec, Sweep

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
