"""Gait optimisation from the command line.

    python -m slippery_biped_env.gait optimize --family sticky --speed 0.30
    python -m slippery_biped_env.gait library --family sticky
    python -m slippery_biped_env.gait optimize --family slippery --speed 0.20 --mu 0.05 \
        --candidates 3 --select-mu 0.07
    python -m slippery_biped_env.gait analyse slippery-0.20-mu0.05 --mu 0.07 --output FILE
    python -m slippery_biped_env.gait show sticky-0.30
    python -m slippery_biped_env.gait reproduce --output-dir results/reproduction

``optimize`` solves one gait from a cold start (IPOPT prints its iterations), analyses its
stability in the hybrid simulator and writes it as JSON. ``library`` rebuilds the shipped gaits of
a family at the paper's speeds, one file at a time, so an interrupted run keeps what it finished;
it writes to the user's gait directory (``--output-dir`` to choose another), never into the
installed package.
With ``--candidates N`` it solves the problem with N interval counts (N local optima) and keeps the
one whose Poincare map under the sampled reference controller (``--select-controller``, 1 kHz)
is most stable at ``--select-mu`` (:mod:`slippery_biped_env.gait.selection`). ``analyse`` adds
that sampled analysis at a friction of choice to a gait file.
``reproduce`` checks the paper's claims in simulation and writes the table (markdown and JSON).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tqdm import tqdm

from slippery_biped_env.control import REFERENCE_CONTROLLERS
from slippery_biped_env.gait.gait import Gait
from slippery_biped_env.gait.guess import nearest_gait
from slippery_biped_env.gait.library import (
    FAMILIES,
    PAPER_SPEEDS_MPS,
    load_gait,
    shipped_gaits,
    shipped_problem,
    user_gait_directory,
)
from slippery_biped_env.gait.poincare import analyse_gait
from slippery_biped_env.gait.problem import GaitProblem
from slippery_biped_env.gait.reproduction import reproduce
from slippery_biped_env.gait.selection import most_stable, sampled_stability
from slippery_biped_env.gait.solve import GaitOptimizationError, solve_gait


def optimise(
    problem: GaitProblem, *, verbose: bool, analyse: bool, warm_start: Gait | None = None
) -> Gait:
    gait = solve_gait(problem, verbose=verbose, warm_start=warm_start)
    if analyse:
        gait.analysis["stability"] = analyse_gait(gait)
    return gait


def candidate_intervals(intervals: int, count: int) -> list[int]:
    """``count`` interval counts around ``intervals`` (each a transcription, a local optimum)."""
    offsets = [0]
    for step in range(4, 8 * count + 1, 4):
        offsets += [-step, step]
    counts = [intervals + d for d in offsets if intervals + d >= 8]
    return counts[:count]


def summary(gait: Gait) -> str:
    domains = [d.value for d in gait.domains]
    solver = gait.solver
    lines = [
        f"{gait.name}: {gait.family}, domains {domains}, {gait.impact} impact",
        f"  speed {gait.speed_mps} m/s, step {gait.step_length_m:.4f} m"
        f" in {gait.step_duration_s:.4f} s, design mu {gait.design_mu}",
        f"  cost int u^T u dt = {gait.cost:.4f}, MCOT+ of the orbit {gait.mcot_plus:.5f}",
        f"  solver: {solver.get('return_status')} in {solver.get('iterations')} iterations,"
        f" {solver.get('solve_time_s')} s"
        + (f", warm from {solver['warm_start']}" if solver.get("warm_start") else ""),
    ]
    for key, label in (("stability", "continuous"), ("sampled_stability", "sampled")):
        stability = gait.analysis.get(key)
        if not stability:
            continue
        lines.append(f"  {label} reference at mu = {stability['mu']}:")
        for name in ("io", "pd"):
            result = stability[name]
            if not result.get("converged", True):
                lines.append(f"    {name}: no stable fixed point found ({result['error']})")
                continue
            lines.append(
                f"    {name}: max |multiplier| {result['max_multiplier']:.4f},"
                f" step {result['step_duration_s']:.4f} s,"
                f" peak cone usage {result['peak_cone_usage']:.4f}"
            )
    walkable = gait.analysis.get("walkable_mu")
    if walkable:
        lines.append(
            f"  walks from mu = {walkable['pd']} (PD), {walkable['io']} (IO) on "
            f"{walkable['env_id']} ({walkable['episodes_per_mu']} episodes per grid mu)"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m slippery_biped_env.gait", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    one = commands.add_parser("optimize", help="solve one gait (cold, or warm from a gait)")
    one.add_argument("--family", choices=FAMILIES, default="sticky")
    one.add_argument("--speed", type=float, required=True, help="target average speed, m/s")
    one.add_argument("--mu", type=float, default=None, help="design friction coefficient")
    one.add_argument(
        "--intervals", type=int, default=32, help="collocation intervals (slip phases get half)"
    )
    one.add_argument("--output", type=Path, default=None, help="gait file (default NAME.json)")
    one.add_argument(
        "--warm-start",
        default=None,
        metavar="GAIT",
        help="start from a solved gait with the same phases (a name or file), or 'nearest': the "
        "shipped gait of the family nearest in speed, then design mu (default: a cold start)",
    )
    one.add_argument("--no-analysis", action="store_true", help="skip the stability analysis")
    one.add_argument("--quiet", action="store_true", help="do not print IPOPT's iterations")
    one.add_argument(
        "--candidates",
        type=int,
        default=1,
        help="local optima to choose from (interval counts around --intervals): the most "
        "stable under the sampled reference at --select-mu is kept",
    )
    one.add_argument("--select-mu", type=float, default=None, help="friction of the selection")
    one.add_argument("--select-controller", choices=REFERENCE_CONTROLLERS, default="pd")
    check = commands.add_parser(
        "analyse", help="add the sampled reference's stability at a friction to a gait file"
    )
    check.add_argument("gait", help="a gait's name or file")
    check.add_argument("--mu", type=float, required=True, help="friction of the analysis")
    check.add_argument("--reference-rate", type=float, default=1000.0, help="Hz (v2: 1000)")
    check.add_argument("--output", type=Path, default=None, help="gait file (default NAME.json)")
    many = commands.add_parser("library", help="rebuild the shipped gaits of a family")
    many.add_argument("--family", choices=FAMILIES, default="sticky")
    many.add_argument("--intervals", type=int, default=32, help="as for optimize")
    many.add_argument(
        "--output-dir",
        "--out",
        type=Path,
        default=None,
        help=f"where the gait files go (default {user_gait_directory()})",
    )
    show = commands.add_parser("show", help="print a gait's summary")
    show.add_argument("gait", help="a shipped gait's name or a gait file")
    claims = commands.add_parser("reproduce", help="check the paper's claims in simulation")
    claims.add_argument("--speed", type=float, default=0.30, choices=PAPER_SPEEDS_MPS)
    claims.add_argument("--steps", type=int, default=30, help="steps each walking trial must take")
    claims.add_argument("--controller", choices=REFERENCE_CONTROLLERS, default="io")
    claims.add_argument(
        "--reference-rate",
        type=float,
        default=None,
        help="Hz: also run every experiment under the sampled controller at this rate "
        "(SlipperyBiped-v2 uses 1000) and report the claims both ways",
    )
    claims.add_argument("--output-dir", type=Path, default=Path("results/reproduction"))
    args = parser.parse_args(argv)

    try:
        if args.command == "show":
            print(summary(load_gait(args.gait)))
        elif args.command == "reproduce":
            if args.steps < 2:
                parser.error(f"--steps must be at least 2, not {args.steps}")
            if args.reference_rate is not None and not args.reference_rate > 0:
                parser.error(f"--reference-rate must be positive, not {args.reference_rate}")
            table = reproduce(
                speed=args.speed,
                steps=args.steps,
                controller=args.controller,
                reference_rate=args.reference_rate,
            )
            markdown, data = table.save(args.output_dir)
            print(table.markdown())
            print(f"saved {markdown} and {data}")
            if not table.all_hold:
                print("some claims do not hold in simulation: see the table", file=sys.stderr)
        elif args.command == "analyse":
            if not args.mu > 0 or not args.reference_rate > 0:
                parser.error("--mu and --reference-rate must be positive")
            gait = load_gait(args.gait)
            gait.analysis["sampled_stability"] = sampled_stability(
                gait, args.mu, args.reference_rate
            )
            path = gait.save(args.output or Path(f"{gait.name}.json"))
            print(summary(gait))
            print(f"saved {path}")
        elif args.command == "optimize":
            if not args.speed > 0:
                parser.error(f"--speed must be positive, not {args.speed}")
            if args.candidates < 1:
                parser.error(f"--candidates must be at least 1, not {args.candidates}")
            if args.candidates > 1 and args.warm_start is not None:
                parser.error("--warm-start starts one solve: give it without --candidates")
            if args.candidates > 1:
                if args.select_mu is None or not args.select_mu > 0:
                    parser.error("--candidates needs a positive --select-mu")
                counts = candidate_intervals(args.intervals, args.candidates)
                problems = [
                    (f"{n} intervals", shipped_problem(args.family, args.speed, args.mu, n))
                    for n in counts
                ]
                gait, _ = most_stable(
                    problems, mu=args.select_mu, controller=args.select_controller
                )
                if not args.no_analysis:
                    gait.analysis["stability"] = analyse_gait(gait)
            else:
                problem = shipped_problem(args.family, args.speed, args.mu, args.intervals)
                warm = None
                if args.warm_start == "nearest":
                    warm = nearest_gait(problem, [load_gait(name) for name in shipped_gaits()])
                elif args.warm_start is not None:
                    warm = load_gait(args.warm_start)
                gait = optimise(
                    problem,
                    verbose=not args.quiet,
                    analyse=not args.no_analysis,
                    warm_start=warm,
                )
            path = gait.save(args.output or Path(f"{gait.name}.json"))
            print(summary(gait))
            print(f"saved {path}")
        else:
            output_dir = args.output_dir or user_gait_directory()
            for speed in tqdm(PAPER_SPEEDS_MPS, desc=f"{args.family} gaits", unit="gait"):
                problem = shipped_problem(args.family, speed, None, args.intervals)
                gait = optimise(problem, verbose=False, analyse=True)
                path = gait.save(output_dir / f"{gait.name}.json")
                tqdm.write(summary(gait))
                if gait.name in shipped_gaits():
                    tqdm.write(f"saved {path} (a shipped gait has this name: load it by path)")
                else:
                    tqdm.write(f"saved {path}")
    except (ValueError, GaitOptimizationError, OSError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted: gaits finished so far are saved", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
