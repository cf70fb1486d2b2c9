"""How well the robot's own friction estimate finds mu: its error against the true mu.

``SlipperyBiped-v2`` with ``observe_friction_estimate=True`` runs its zero-residual reference
(the shipped slippery gait, PD by default) on uniform ground over a friction grid and on the
dry-to-ice patch layout of the transitions scenario. After every walking step (a touchdown that
swaps the stance foot) the estimate is compared with the true mu under the stance foot.

Reported per mu: whether the feet slid at all; the relative error at the end of the first step
that follows the first slide ("within one step of slipping", target 10 %); and the largest
relative error at every later step end on the same ground. On the patch layout: for each ground
change under the stance foot, the steps it takes until the estimate is within 10 % of the new mu
(a drop is found by the first slide; a rise only as far as the sticking foot's force ratio
bounds it, which is all that Coulomb's law lets a robot know without slipping).

Run: ``PYTHONPATH=. python benchmarks/friction_estimate.py [--seeds 3] [--seconds 10]``.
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


def step_ends(mu, seed: int, seconds: float, controller: str, patches=None) -> list[dict]:
    """At every walking step's end: the true mu under the stance foot, the estimate, and
    whether any foot has slid since the start or since the ground last changed."""
    env = make_env(
        {
            "friction": mu,
            "friction_patches": patches,
            "reference_controller": controller,
            "observe_friction_estimate": True,
        },
        seconds,
    )
    rows: list[dict] = []
    seen = {"slid": False, "ground": math.nan, "steps": 0}

    def at_reset(observation, info) -> None:
        seen.update(ground=info["mu"], steps=info["steps_walked"])

    def at_step(step, observation, action, reward, terminated, truncated, info) -> None:
        if info["mu"] != seen["ground"]:
            seen.update(ground=info["mu"], slid=False)
        seen["slid"] = seen["slid"] or "slip" in info["foot_modes"]
        if info["steps_walked"] > seen["steps"]:
            seen["steps"] = info["steps_walked"]
            rows.append(
                {"mu": info["mu"], "estimate": info["friction_estimate"], "slid": seen["slid"]}
            )

    play_episode(env, ReferencePolicy(), seed=seed, on_reset=at_reset, on_step=at_step)
    env.close()
    return rows


def relative_error(row: dict) -> float:
    return abs(row["estimate"] - row["mu"]) / row["mu"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--controller", default="pd")
    args = parser.parse_args()
    print("| mu | slid | error one step after the first slide | largest later error |")
    print("|---|---|---|---|")
    for mu in tqdm(MU_GRID, desc="mu grid"):
        first, later, slid_runs = [], [], 0
        for seed in range(args.seeds):
            rows = step_ends(mu, seed, args.seconds, args.controller)
            after = [row for row in rows if row["slid"]]
            if after:
                slid_runs += 1
                first.append(relative_error(after[0]))
                later += [relative_error(row) for row in after[1:]]
        worst_first = max(first) if first else math.nan
        worst_later = max(later) if later else math.nan
        tqdm.write(f"| {mu:g} | {slid_runs}/{args.seeds} | {worst_first:.2%} | {worst_later:.2%} |")
    print("\nPatch layout (dry 1.0, ice 0.05 from 1.5 to 3.5 m):")
    for seed in range(args.seeds):
        rows = step_ends(1.0, seed, 3 * args.seconds, args.controller, PATCHES)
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
