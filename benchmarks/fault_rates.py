"""How often episodes end in a physics fault rather than in walking or falling.

Two fixed scenarios, each run on any env version and reference rate:

* ``exploration``: the slippery-0.30 gait in residual mode with Gaussian residual actions
  N(0, s), s = 0.22 (PPO's initial exploration, exp(-1.5)) and 0.5, redrawn every control period;
  PD and IO references; mu in {0.05, 0.08, 0.1, 0.15, 0.3, 1.0}; 10 s episodes.
* ``zero-residual``: sticky-0.30 and slippery-0.30 with zero residual, PD and IO, mu in
  {0.03, 0.05, 0.08, 0.1, 0.15, 0.2}, 30 s episodes (the low-friction sweep of the double-support
  work).

Every episode's ending is one of ``survived``, ``fall:<reason>`` or ``fault:<reason>``, with the
fault's detail. Episodes run in a process pool; each finished episode is appended to
``--output`` (JSON lines) at once, so Ctrl-C loses nothing and a rerun with the same output
skips what is done. The summary table is printed at the end.

Run: ``python benchmarks/fault_rates.py exploration --seeds 5 [--env-id SlipperyBiped-v2]
[--reference-rate 1000 | none] [--output faults.jsonl] [--workers 2]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import warnings
from collections import Counter, defaultdict
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import slippery_biped_env  # noqa: F401  (registers the envs)
from slippery_biped_env.control import REFERENCE_CONTROLLERS
from slippery_biped_env.envs import DEFAULT_CONTROL_PERIOD_S, EPISODE_SECONDS, LATEST_ENV_ID
from slippery_biped_env.envs.task import FALL_REASONS
from slippery_biped_env.evaluation.episode import play_episode

SCENARIOS: dict[str, dict[str, Any]] = {
    "exploration": {
        "gaits": ("slippery-0.30",),
        "stds": (0.22, 0.5),
        "mus": (0.05, 0.08, 0.1, 0.15, 0.3, 1.0),
        "seconds": 10.0,
    },
    "zero-residual": {
        "gaits": ("sticky-0.30", "slippery-0.30"),
        "stds": (0.0,),
        "mus": (0.03, 0.05, 0.08, 0.1, 0.15, 0.2),
        "seconds": EPISODE_SECONDS,
    },
}
CONTROLLERS = REFERENCE_CONTROLLERS


class _Exploration:
    """Residual actions as PPO explores them: Gaussian with ``std``, clipped to the box."""

    def __init__(self, std: float, seed: int):
        self.std, self._rng = std, np.random.default_rng(seed)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.clip(self._rng.normal(0.0, self.std, 4), -1, 1).astype(np.float32), state


def episode(task: dict[str, Any]) -> dict[str, Any]:
    """One episode of ``task``; its ending, speed and fault detail."""
    kwargs: dict[str, Any] = {
        "friction": task["mu"],
        "gait": task["gait"],
        "reference_controller": task["controller"],
    }
    if task["reference_rate"] != "default":
        kwargs["reference_rate"] = task["reference_rate"]
    steps = round(task["seconds"] / DEFAULT_CONTROL_PERIOD_S)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*is out of date.*")
        env = gym.make(task["env_id"], max_episode_steps=steps, **kwargs)
    played = play_episode(
        env, _Exploration(task["std"], task["seed"]), seed=9000 + task["seed"], watchdog=False
    )
    terminated, info = played.terminated, played.info
    reason = info["termination_reason"]
    if not terminated:
        ending = "survived"
    elif reason in FALL_REASONS:
        ending = f"fall:{reason}"
    else:
        ending = f"fault:{reason}"
    detail = None
    if ending.startswith("fault"):
        fault = env.unwrapped._backend.simulator.fault
        detail = None if fault is None else fault.detail
    env.close()
    return {
        **task,
        "ending": ending,
        "detail": detail,
        "seconds_run": played.duration_s,
        "speed_mps": played.mean_speed_mps,
    }


def tasks(args: argparse.Namespace) -> list[dict[str, Any]]:
    scenario = SCENARIOS[args.scenario]
    rate: Any = args.reference_rate
    if rate not in ("default", None):
        rate = None if str(rate).lower() == "none" else float(rate)
    return [
        {
            "scenario": args.scenario,
            "env_id": args.env_id,
            "reference_rate": rate,
            "gait": gait,
            "controller": controller,
            "std": std,
            "mu": mu,
            "seed": seed,
            "seconds": scenario["seconds"],
        }
        for gait in scenario["gaits"]
        for controller in CONTROLLERS
        for std in scenario["stds"]
        for mu in scenario["mus"]
        for seed in range(args.seeds)
    ]


def _key(row: dict[str, Any]) -> tuple[Any, ...]:
    return tuple(
        row[k]
        for k in ("scenario", "env_id", "reference_rate", "gait", "controller", "std", "mu", "seed")
    )


def summarise(rows: list[dict[str, Any]]) -> str:
    groups: dict[tuple[Any, ...], Counter[str]] = defaultdict(Counter)
    for row in rows:
        groups[(row["gait"], row["controller"], row["std"])][row["ending"]] += 1
    lines = ["| gait | reference | s | faults | falls | survived | fault reasons |"]
    lines.append("|---|---|---|---|---|---|---|")
    total = faults = 0
    for (gait, controller, std), tally in sorted(groups.items()):
        n = sum(tally.values())
        bad = sum(v for k, v in tally.items() if k.startswith("fault:"))
        fell = sum(v for k, v in tally.items() if k.startswith("fall:"))
        reasons = ", ".join(f"{k[6:]} {v}" for k, v in sorted(tally.items()) if k[:6] == "fault:")
        lines.append(
            f"| {gait} | {controller} | {std} | {bad}/{n} | {fell} | {tally['survived']} | "
            f"{reasons or '-'} |"
        )
        total, faults = total + n, faults + bad
    lines.append(f"\nall: {faults}/{total} episodes end in a fault ({100 * faults / total:.1f} %)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", choices=tuple(SCENARIOS))
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--env-id", default=LATEST_ENV_ID)
    parser.add_argument(
        "--reference-rate",
        default="default",
        help="Hz, or 'none' for the continuous controller (default: the env's own)",
    )
    parser.add_argument("--output", type=Path, default=Path("fault_rates.jsonl"))
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = parser.parse_args(argv)
    todo = tasks(args)
    done: dict[tuple[Any, ...], dict[str, Any]] = {}
    if args.output.exists():
        for line in args.output.read_text().splitlines():
            if line.strip():
                row = json.loads(line)
                done[_key(row)] = row
    wanted = {_key(t) for t in todo}
    remaining = [t for t in todo if _key(t) not in done]
    try:
        with (
            ProcessPoolExecutor(args.workers) as pool,
            args.output.open("a") as out,
            tqdm(total=len(todo), initial=len(todo) - len(remaining), desc=args.scenario) as bar,
        ):
            futures = [pool.submit(episode, task) for task in remaining]
            for future in as_completed(futures):
                row = future.result()
                out.write(json.dumps(row) + "\n")
                out.flush()
                done[_key(row)] = row
                bar.update()
    except KeyboardInterrupt:
        print("interrupted: the finished episodes are kept", file=sys.stderr)
        return 130
    print(summarise([row for key, row in done.items() if key in wanted]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
