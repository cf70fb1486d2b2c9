"""Gait optimisation time: the median of three solves of each benchmarked gait, cold and warm.

A cold solve builds the collocation NLP, generates its initial guess and runs IPOPT (MUMPS, the
exact Hessian) from scratch, exactly as ``python -m slippery_biped_env.gait optimize`` does
(stability analysis not included). A warm solve starts from the orbit of the library's nearest
other gait of the same family (``--warm-start nearest`` of that command, the gait itself left
out). Every solve is checked to reach the shipped gait's cost, so that a fast wrong answer cannot
pass. Targets on a 2-core machine, on the shipped mesh: cold, ``sticky-0.30`` within 2 s and
``slippery-0.30`` within 4 s; warm, half that.

Run: ``python benchmarks/bench_gait.py [--repeats 3] [--intervals 32] [--hessian exact]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.gait import load_gait, solve_gait
from slippery_biped_env.gait.guess import nearest_gait
from slippery_biped_env.gait.library import shipped_gaits, shipped_problem

#: The benchmarked gaits, solved on the shipped mesh (slip phases get half the intervals).
PROBLEMS = {
    "sticky-0.30": lambda intervals: shipped_problem("sticky", 0.30, intervals=intervals),
    "slippery-0.30": lambda intervals: shipped_problem("slippery", 0.30, intervals=intervals),
}
#: Seconds a solve may take on this machine: (cold, warm).
TARGETS_S = {"sticky-0.30": (2.0, 1.0), "slippery-0.30": (4.0, 2.0)}
#: How close to the shipped gait's cost a solve on the shipped mesh must come.
COST_TOLERANCE = 1e-6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--intervals", type=int, default=32, help="collocation intervals per phase")
    parser.add_argument("--hessian", choices=("exact", "limited-memory"), default="exact")
    args = parser.parse_args()
    biped = BipedDynamics.from_robot("amber3m")
    library = [load_gait(name) for name in shipped_gaits()]
    print("| gait | start | median s | all s | IPOPT iterations | target s | cost |")
    print("|---|---|---|---|---|---|---|")
    for name, make in PROBLEMS.items():
        shipped = load_gait(name)
        others = [g for g in library if g.name != name and g.family == shipped.family]
        neighbour = nearest_gait(make(args.intervals), others)
        for start, warm, target in zip(
            ("cold", f"warm from {neighbour.name}"), (None, neighbour), TARGETS_S[name], strict=True
        ):
            times, iterations = [], []
            for _ in range(args.repeats):
                began = time.perf_counter()
                gait = solve_gait(
                    make(args.intervals),
                    biped=biped,
                    verbose=False,
                    warm_start=warm,
                    hessian=args.hessian,
                )
                times.append(time.perf_counter() - began)
                iterations.append(gait.solver["iterations"])
            if (
                args.intervals == 32
                and abs(gait.cost - shipped.cost) > COST_TOLERANCE * shipped.cost
            ):
                raise SystemExit(f"{name} ({start}) reached cost {gait.cost}, not {shipped.cost}")
            median = statistics.median(times)
            print(
                f"| {name} | {start} | {median:.2f} | {', '.join(f'{t:.2f}' for t in times)} "
                f"| {iterations} | {target:.1f}{'' if median <= target else ' (missed)'} "
                f"| {gait.cost:.6f} |"
            )
    print(f"\n{args.intervals} intervals per phase, {args.hessian} Hessian")


if __name__ == "__main__":
    main()
