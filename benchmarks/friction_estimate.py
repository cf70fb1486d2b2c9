"""How well the robot's own friction estimate finds mu: its error against the true mu.

``SlipperyBiped-v2`` with ``observe_friction_estimate=True`` runs its zero-residual reference
(the shipped slippery gait, PD by default) on uniform ground over a friction grid and on the
dry-to-ice patch layout of the transitions scenario. After every walking step (a touchdown that
swaps the stance foot) the estimate is compared with the true mu under the stance foot.

Reported per mu: whether the feet slid at all; the relative error at the end of the first step
that ended after the first slide ("within one step of slipping", target 10 %), read just before
the step's last control period (see :func:`step_ends`); and the largest relative error at every
later step end on the same ground. On the patch layout: for each ground
change under the stance foot, the steps it takes until the estimate is within 10 % of the new mu
(a drop is found by the first slide; a rise only as far as the sticking foot's force ratio
bounds it, which is all that Coulomb's law lets a robot know without slipping).

The estimate reads, besides each control period's end, the sample (1 kHz) at which a foot slid
fastest in the period (the env's default); ``--period-ends`` runs it with
``friction_estimate_samples=False``, the periods' ends alone, for comparison.

Run: ``PYTHONPATH=. python benchmarks/friction_estimate.py [--seeds 3] [--seconds 10]
[--period-ends]``.
"""

from __future__ import annotations

import argparse
import math

from tqdm import tqdm

import slippery_biped_env  # noqa: F401  (registers the envs)
from slippery_biped_env.evaluation.episode import play_episode
from slippery_biped_env.evaluation.gait_ranges import MU_GRID  # the library's friction grid
from slippery_biped_env.evaluation.runner import make_env
from slippery_biped_env.policy import ReferencePolicy

#: Dry ground onto a 2 m ice patch 1.5 m ahead, then dry ground again (the transitions layout).
PATCHES = ((1.5, 3.5, 0.05),)


def step_ends(
    mu, seed: int, seconds: float, controller: str, patches=None, samples: bool = True
) -> list[dict]:
    """At every walking step's end: the true mu under the (new) stance foot and the estimate at
    the end of the control period in which the step ended (``mu``, ``estimate``), and, as they
    stood one period earlier, the estimate and whether any foot had slid since the start or
    since the ground last changed (``estimate_before``, ``slid_before``).

    The period of a touchdown also holds the first milliseconds of the next step: a slide
    there must not count as having come before the step ended, nor its reading as having been
    known then. So "the estimate one step after the first slide" reads ``estimate_before`` at
    the end of the first step that ended after a slide, and the patch layout, which asks how
    soon after landing on new ground the estimate finds it, reads ``estimate``."""
    env = make_env(
        {
            "friction": mu,
            "friction_patches": patches,
            "reference_controller": controller,
            "observe_friction_estimate": True,
            "friction_estimate_samples": samples,
        },
        seconds,
    )
    rows: list[dict] = []
    seen = {"slid": False, "ground": math.nan, "steps": 0, "estimate": math.nan}

    def at_reset(observation, info) -> None:
        seen.update(ground=info["mu"], steps=info["steps_walked"])
        seen["estimate"] = info["friction_estimate"]

    def at_step(step, observation, action, reward, terminated, truncated, info) -> None:
        before = {"estimate_before": seen["estimate"], "slid_before": seen["slid"]}
        if info["mu"] != seen["ground"]:
            seen.update(ground=info["mu"], slid=False)
        seen["slid"] = seen["slid"] or "slip" in info["foot_modes"]
        seen["estimate"] = info["friction_estimate"]
        if info["steps_walked"] > seen["steps"]:
            seen["steps"] = info["steps_walked"]
            rows.append({"mu": info["mu"], "estimate": info["friction_estimate"], **before})

    play_episode(env, ReferencePolicy(), seed=seed, on_reset=at_reset, on_step=at_step)
    env.close()
    return rows


def relative_error(row: dict, key: str = "estimate") -> float:
    return abs(row[key] - row["mu"]) / row["mu"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--controller", default="pd")
    parser.add_argument(
        "--period-ends",
        action="store_true",
        help="read the periods' ends alone, not each period's fastest-sliding sample",
    )
    args = parser.parse_args()
    samples = not args.period_ends
    print(f"friction_estimate_samples={samples}, {args.controller}, {args.seeds} seeds\n")
    print("| mu | slid | error one step after the first slide | largest later error |")
    print("|---|---|---|---|")
    for mu in tqdm(MU_GRID, desc="mu grid"):
        first, later, slid_runs = [], [], 0
        for seed in range(args.seeds):
            rows = step_ends(mu, seed, args.seconds, args.controller, samples=samples)
            after = [row for row in rows if row["slid_before"]]
            if after:
                slid_runs += 1
                first.append(relative_error(after[0], "estimate_before"))
                later += [relative_error(row, "estimate_before") for row in after[1:]]
        worst_first = max(first) if first else math.nan
        worst_later = max(later) if later else math.nan
        tqdm.write(f"| {mu:g} | {slid_runs}/{args.seeds} | {worst_first:.2%} | {worst_later:.2%} |")
    print("\nPatch layout (dry 1.0, ice 0.05 from 1.5 to 3.5 m):")
    for seed in range(args.seeds):
        rows = step_ends(1.0, seed, 3 * args.seconds, args.controller, PATCHES, samples)
        changes, previous, found_after = [], None, None
        for index, row in enumerate(rows):
            if row["mu"] != previous:
                if previous is not None:
                    changes.append(found_after)
                previous, found_after, start = row["mu"], None, index
            if found_after is None and relative_error(row) <= 0.1:
                found_after = index - start
        changes.append(found_after)
        grounds = []
        for row in rows:
            if not grounds or grounds[-1] != row["mu"]:
                grounds.append(row["mu"])
        print(f"seed {seed}: grounds {grounds}, steps until within 10 %: {changes}")


if __name__ == "__main__":
    main()
