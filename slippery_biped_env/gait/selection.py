"""Stability as a design criterion: among local optima of a gait problem, the most stable one.

Collocation finds *a* local optimum of the torque cost, and which one depends on the
transcription (the number of intervals) and the initial guess. The cost says nothing about
stability, and at low friction that is what decides whether a gait walks: the low-friction
gaits' continuous-time multipliers are above 1 under IO, and at 0.20 m/s the PD map has no
fixed point at the design mu at all. Under the sampled reference of ``SlipperyBiped-v2`` they
walk, at a slightly higher friction. So the criterion is measured where the gait is used: each
candidate's Poincare map under the sampled reference controller, at a friction where it should
walk, and the candidate with the smallest largest multiplier is kept (a candidate whose map has
no fixed point ranks last). This is a selection, not a term of the optimiser's cost: it leaves
the transcription alone, and costs one solve and one map analysis per candidate.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from tqdm import tqdm

from slippery_biped_env.gait.gait import Gait
from slippery_biped_env.gait.poincare import analyse_gait
from slippery_biped_env.gait.problem import GaitProblem
from slippery_biped_env.gait.solve import GaitOptimizationError, solve_gait
from slippery_biped_env.hybrid.sampling import SampleClock

__all__ = ["Candidate", "most_stable", "sampled_stability"]


def sampled_stability(gait: Gait, mu: float, reference_rate_hz: float = 1000.0) -> dict:
    """The gait's Poincare analysis under both reference controllers sampled at
    ``reference_rate_hz``, at friction ``mu``: the record stored as
    ``analysis["sampled_stability"]``."""
    record = analyse_gait(gait, mu=mu, sample_clock=SampleClock.from_rate(reference_rate_hz))
    return {**record, "reference_rate_hz": float(reference_rate_hz)}


@dataclass(frozen=True)
class Candidate:
    """One local optimum and how stable it is (``max_multiplier``: inf without a fixed point)."""

    label: str
    gait: Gait | None
    max_multiplier: float
    note: str = ""


def most_stable(
    problems: Iterable[tuple[str, GaitProblem]],
    *,
    mu: float,
    controller: str = "pd",
    reference_rate_hz: float = 1000.0,
) -> tuple[Gait, list[Candidate]]:
    """Solve each labelled problem, analyse each solution (:func:`sampled_stability` at ``mu``)
    and return the one whose map under ``controller`` has the smallest largest multiplier, with
    every candidate for the record. Raises ValueError when no candidate has a fixed point."""
    candidates = []
    for label, problem in tqdm(list(problems), desc="candidates", unit="gait"):
        try:
            gait = solve_gait(problem, verbose=False)
        except GaitOptimizationError as error:
            candidates.append(Candidate(label, None, math.inf, f"not solved: {error}"))
            continue
        gait.analysis["sampled_stability"] = sampled_stability(gait, mu, reference_rate_hz)
        result = gait.analysis["sampled_stability"][controller]
        if not result.get("converged", True):
            candidates.append(Candidate(label, gait, math.inf, result["error"]))
        else:
            candidates.append(Candidate(label, gait, float(result["max_multiplier"])))
        tqdm.write(f"{label}: max |multiplier| {candidates[-1].max_multiplier:.4f}")
    best = min(candidates, key=lambda c: c.max_multiplier, default=None)
    if best is None or best.gait is None or not math.isfinite(best.max_multiplier):
        raise ValueError(f"no candidate has a fixed point under {controller} at mu = {mu}")
    best.gait.solver["selection"] = {
        "criterion": f"smallest max |multiplier| under sampled {controller} at mu = {mu}",
        "reference_rate_hz": reference_rate_hz,
        "candidates": {
            c.label: c.max_multiplier if math.isfinite(c.max_multiplier) else None
            for c in candidates
        },
        "chosen": best.label,
    }
    return best.gait, candidates
