"""Poincare stability of the shipped 0.30 gaits, continuous against sampled at 1 kHz.

For each gait and reference controller, :func:`slippery_biped_env.gait.poincare.analyse_gait`
(Newton's fixed point and its multipliers) under the continuous law and under
``SlipperyBiped-v2``'s sampled one. The sampled IO law samples the contact mode, so its return map
is only piecewise continuous (the held torque jumps when a slip-stop crosses a sample instant) and
Newton may find no fixed point; the map is then iterated from a perturbed start, which shows
whether the orbit is attracting and where it settles.

Run: ``python benchmarks/sampled_stability.py [--output sampled_stability.json]``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from slippery_biped_env.control import REFERENCE_CONTROLLERS
from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.gait import load_gait
from slippery_biped_env.gait.poincare import PoincareMap, analyse_gait
from slippery_biped_env.hybrid import HybridSimulator, SampleClock
from slippery_biped_env.hybrid.integrator import ANALYSIS_TOLERANCE

CLOCKS = {"continuous": None, "1000Hz": SampleClock(1e-3)}


def iterate(gait_name: str, controller: str, clock: SampleClock | None, steps: int = 40) -> dict:
    """The map iterated ``steps`` times from the stored pre-impact state perturbed by 1e-3."""
    gait = load_gait(gait_name)
    biped = BipedDynamics.from_robot(gait.robot)
    feedback = gait.reference_controller(controller)
    sim = HybridSimulator(
        biped, feedback, friction=gait.design_mu, tolerance=ANALYSIS_TOLERANCE, sample_clock=clock
    )
    chart = PoincareMap(sim)
    point = chart.chart(*gait.pre_impact, chart.labelling.stance_leg) + 1e-3
    chart.search_near(gait.pre_impact[0])
    gaps = []
    for _ in range(steps):
        image, _ = chart.step(point)
        gaps.append(float(np.abs(image - point).max()))
        point = image
    ratios = [gaps[k + 1] / gaps[k] for k in range(5, 20) if gaps[k] > 0]
    return {"step_gap_last10_max": max(gaps[-10:]), "median_contraction": float(np.median(ratios))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--output", type=Path, default=Path("sampled_stability.json"))
    args = parser.parse_args()
    out: dict[str, dict] = {}
    for name in ("sticky-0.30", "slippery-0.30"):
        gait = load_gait(name)
        for label, clock in CLOCKS.items():
            record = analyse_gait(gait, sample_clock=clock)
            for controller in REFERENCE_CONTROLLERS:
                result = record[controller]
                row = {
                    key: result.get(key)
                    for key in ("converged", "max_multiplier", "step_duration_s", "error")
                }
                if not row["converged"] and controller == "io":
                    row["iterated"] = iterate(name, controller, clock)
                out[f"{name}/{controller}/{label}"] = row
                print(name, controller, label, json.dumps(row), flush=True)
    args.output.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
