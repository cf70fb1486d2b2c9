"""The results table and every file of a run folder, written atomically.

Every file is written to a temporary file in the same folder and moved into place with
``os.replace``, so a run killed at any instant leaves each file either as it was or complete,
never half written (:mod:`slippery_biped_env.atomic`, whose ``atomic_path`` and ``write_text``
this module re-exports). ``results.csv`` is rewritten whole as episodes finish (it is small),
which is what lets a rerun into the same folder pick up exactly the episodes still missing.

``results.csv`` has one row per episode and exactly the columns of :data:`COLUMNS`, in order:

| column | meaning |
|---|---|
| ``agent`` | ``reference-sticky``, ``reference-slippery`` or a shipped agent's name |
| ``controller`` | the env's reference controller: ``pd``, ``io`` (``none`` in torque mode) |
| ``gait`` | the gait's name (e.g. ``slippery-0.30``) |
| ``physics`` | the env's physics backend (``hybrid``: the exact stick/slip simulator) |
| ``mu`` | the ground's friction coefficient, fixed for the episode |
| ``speed_mps`` | the gait's nominal speed, m/s |
| ``seed`` | the episode's reset seed |
| ``walked`` | survived with a mean speed of at least half the nominal (``metrics.walks``) |
| ``fell`` | ended by a fall (a reason of ``envs.task.FALL_REASONS``), not by a physics fault |
| ``termination_reason`` | ``time_limit`` (survived), a fall reason, a physics fault's name, or |
| | the harness's ``no_consistent_start`` / ``step_timeout`` (an env step hung: a fault) |
| ``steps_walked`` | touchdowns that swapped the stance leg |
| ``distance_m`` | hip's forward displacement over the episode, m |
| ``mean_speed_mps`` | ``distance_m`` over the episode's duration, m/s |
| ``mcot_plus`` | MCOT+ over the steady window (after the transient); NaN without progress there |
| ``slip_per_step_m`` | stance-foot slip per step over the steady window, m; NaN without a step |
| ``patch_start_m`` | the transitions scenario: where the ice patch of friction ``mu`` starts, m |
| | from the first stance foot, on dry ground (the patch is |
| | ``slippery_biped_env.evaluation.sweep.PATCH_LENGTH_M`` long); |
| | NaN on uniform ground |
| ``patch_speed_mps`` | the hip's mean speed from the patch's start to its far end, m/s; NaN if |
| | it did not get there |
| ``walked_through`` | survived, crossed the patch's far end, and kept at least half the |
| | nominal speed over the patch (false on uniform ground) |
| ``wall_time_s`` | wall-clock seconds the episode took (the only column that varies run to run) |
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable
from dataclasses import astuple, dataclass, fields
from pathlib import Path
from typing import Any

from slippery_biped_env.atomic import atomic_path, write_text

__all__ = [
    "COLUMNS",
    "TIME_LIMIT",
    "EpisodeResult",
    "ResultsFileError",
    "atomic_path",
    "read_results",
    "write_json",
    "write_results",
    "write_text",
]

#: ``termination_reason`` of an episode that ran its full length.
TIME_LIMIT = "time_limit"


class ResultsFileError(ValueError):
    """A results file that cannot be read back: the message names the file and the problem."""


@dataclass(frozen=True)
class EpisodeResult:
    """One row of ``results.csv`` (see the module docstring for each field)."""

    agent: str
    controller: str
    gait: str
    physics: str
    mu: float
    speed_mps: float
    seed: int
    walked: bool
    fell: bool
    termination_reason: str
    steps_walked: int
    distance_m: float
    mean_speed_mps: float
    mcot_plus: float
    slip_per_step_m: float
    patch_start_m: float = math.nan
    patch_speed_mps: float = math.nan
    walked_through: bool = False
    wall_time_s: float = math.nan

    @property
    def key(self) -> tuple[str, str, str, float, int]:
        """What identifies the episode in a sweep (see :attr:`EpisodeSpec.key`)."""
        return (self.agent, self.controller, self.gait, self.mu, self.seed)

    @property
    def survived(self) -> bool:
        return self.termination_reason == TIME_LIMIT

    @property
    def faulted(self) -> bool:
        """Ended by a physics fault of the model (neither survived nor fell)."""
        return not self.survived and not self.fell


#: The columns of ``results.csv``, in order.
COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(EpisodeResult))
_TYPES = {f.name: f.type for f in fields(EpisodeResult)}


def _format(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else repr(value)  # repr: exact round trip
    return str(value)


def _parse(column: str, text: str) -> Any:
    kind = _TYPES[column]
    if kind == "bool":
        if text not in ("true", "false"):
            raise ValueError(f"{text!r} is not true/false")
        return text == "true"
    if kind == "int":
        return int(text)
    if kind == "float":
        return float(text)
    return text


def write_json(path: str | Path, data: Any) -> Path:
    """JSON with NaN written as null (strict JSON has no NaN)."""
    return write_text(path, json.dumps(_strict(data), indent=1, allow_nan=False) + "\n")


def _strict(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): _strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strict(v) for v in value]
    return value


def write_results(path: str | Path, results: Iterable[EpisodeResult]) -> Path:
    """Write the table sorted by episode key, so the file does not depend on finishing order."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(COLUMNS)
    for result in sorted(results, key=lambda r: r.key):
        writer.writerow([_format(v) for v in astuple(result)])
    return write_text(path, buffer.getvalue())


def read_results(path: str | Path) -> list[EpisodeResult]:
    """Read ``results.csv`` back, checking its header and every value."""
    path = Path(path)
    with path.open(newline="", encoding="utf-8") as file:
        rows = list(csv.reader(file))
    if not rows or tuple(rows[0]) != COLUMNS:
        raise ResultsFileError(f"{path}: the header is not {','.join(COLUMNS)}")
    results = []
    for number, row in enumerate(rows[1:], start=2):
        if len(row) != len(COLUMNS):
            raise ResultsFileError(f"{path}, line {number}: {len(row)} values, not {len(COLUMNS)}")
        try:
            values = [_parse(c, t) for c, t in zip(COLUMNS, row, strict=True)]
        except ValueError as error:
            raise ResultsFileError(f"{path}, line {number}: {error}") from None
        results.append(EpisodeResult(*values))
    return results
