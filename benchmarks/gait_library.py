"""Where each gait walks: zero-residual rollouts of the reference over a friction grid.

For every gait file (or shipped gait name) given, under the PD and the IO reference of
``SlipperyBiped-v2`` (sampled at its default rate), every grid mu and every seed: one episode
of ``--seconds`` simulated seconds with a zero residual. A run *walks* as
:func:`slippery_biped_env.metrics.walks` defines it: it survives and keeps at least half the
gait's nominal speed. The table gives per (gait, controller) the walk rate at each mu, the lowest
mu from which every grid point up to 1.0 walks in at least 95 % of episodes, and the mean speed
and MCOT+ of the walking runs.

Each episode is one line of the JSONL ``--output`` (resumable: a rerun skips what is there, and
Ctrl-C loses at most the episode in progress); ``--report`` prints the table from the file alone.
``--index PATH`` also writes the library index: per gait, controller and mu, the walk rate and
the median speed and MCOT+ of the walking runs, with the package version, env id and reference
rate they were measured with (figures of a simulator version, kept next to the gait files rather
than inside them).

Run: ``PYTHONPATH=. python benchmarks/gait_library.py GAIT [GAIT ...] [--seeds 20]
[--seconds 30] [--output lib.jsonl]``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from tqdm import tqdm

from slippery_biped_env.envs import EPISODE_SECONDS
from slippery_biped_env.evaluation.gait_ranges import (
    CONTROLLERS,
    FIRST_SEED,
    MU_GRID,
    WALKABLE_RATE,
    episode,
    index,
    record,
    report,
)
from slippery_biped_env.gait.library import INDEX_PATH


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gaits", nargs="*", help="gait files or shipped names")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--seconds", type=float, default=EPISODE_SECONDS)
    parser.add_argument("--mus", default=",".join(map(str, MU_GRID)), help="comma-separated")
    parser.add_argument("--controllers", default=",".join(CONTROLLERS))
    parser.add_argument("--output", type=Path, default=Path("gait_library.jsonl"))
    parser.add_argument("--report", action="store_true", help="print the table from --output")
    parser.add_argument("--index", type=Path, help="also write the library index (JSON) here")
    parser.add_argument(
        "--record",
        action="store_true",
        help="write each gait's walkable mu per controller into its file, and the index to the "
        f"library's ({INDEX_PATH.name}) unless --index says where",
    )
    parser.add_argument(
        "--down-to-first-miss",
        action="store_true",
        help="per gait and controller, measure from the highest mu down and stop at the first "
        "mu that cannot reach the walk rate (its remaining seeds and every lower mu are left "
        "out: they cannot change the walkable mu)",
    )
    args = parser.parse_args()
    done = []
    if args.output.exists():
        done = [json.loads(line) for line in args.output.read_text().splitlines() if line]
    if not args.report:
        measured = {(r["gait"], r["controller"], r["mu"], r["seed"]): r for r in done}
        mus = sorted((float(mu) for mu in args.mus.split(",")), reverse=True)
        cells = [(g, c) for g in args.gaits for c in args.controllers.split(",")]
        allowed_misses = args.seeds * (1 - WALKABLE_RATE)
        progress = tqdm(total=len(cells) * len(mus) * args.seeds, desc="episodes")
        with args.output.open("a") as output:
            for gait, controller in cells:
                for mu in mus:  # from dry ground down
                    misses = 0
                    for seed in range(FIRST_SEED, FIRST_SEED + args.seeds):
                        row = measured.get((gait, controller, mu, seed))
                        if row is None:
                            row = episode(gait, controller, mu, seed, seconds=args.seconds)
                            output.write(json.dumps(row) + "\n")
                            output.flush()
                            done.append(row)
                        progress.update()
                        misses += not row["walks"]
                        if args.down_to_first_miss and misses > allowed_misses:
                            break
                    if args.down_to_first_miss and misses > allowed_misses:
                        break  # no lower mu can change where it walks from
        progress.close()
    print(report(done))
    if args.record:
        for path in record(done, args.seeds, args.seconds):
            print(f"recorded the walkable mu in {path}")
        args.index = args.index or INDEX_PATH
    if args.index is not None:
        args.index.write_text(json.dumps(index(done, args.seconds), indent=1) + "\n")


if __name__ == "__main__":
    main()
