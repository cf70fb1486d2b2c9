"""Cold-start gait optimisation time: the median of three solves of each benchmarked gait.

Each solve builds the collocation NLP, generates its initial guess and runs IPOPT (MUMPS) from
scratch, exactly as ``python -m slippery_biped_env.gait optimize`` does (stability analysis not
included). Targets on a 2-core machine: ``sticky-0.30`` under 10 s; ``slippery-0.30`` under 60 s,
aiming for 15 s.

Run: ``python benchmarks/bench_gait.py [--repeats 3] [--intervals 32]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.gait import solve_gait
from slippery_biped_env.gait.library import shipped_problem

#: The benchmarked gaits, solved on the shipped mesh (slip phases get half the intervals).
PROBLEMS = {
    "sticky-0.30": lambda intervals: shipped_problem("sticky", 0.30, intervals=intervals),
    "slippery-0.30": lambda intervals: shipped_problem("slippery", 0.30, intervals=intervals),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--intervals", type=int, default=32, help="collocation intervals per phase")
    args = parser.parse_args()
    biped = BipedDynamics.from_robot("amber3m")
    for name, make in PROBLEMS.items():
        times, iterations = [], []
        for _ in range(args.repeats):
            start = time.perf_counter()
            gait = solve_gait(make(args.intervals), biped=biped, verbose=False)
            times.append(time.perf_counter() - start)
            iterations.append(gait.solver["iterations"])
        print(
            f"{name}: median {statistics.median(times):.2f} s over {args.repeats} cold starts"
            f" (all: {', '.join(f'{t:.2f}' for t in times)} s), IPOPT iterations {iterations},"
            f" {args.intervals} intervals"
        )


if __name__ == "__main__":
    main()
