"""Soak test of SlipperyBiped (the newest version by default): random-residual steps over the
whole range of its settings.

Every episode draws its settings: a shipped gait (all of them), the PD or the IO-linearising
reference, a friction patch layout, mu uniform in [0.01, 2] (drawn by the env), a reset noise up
to 0.1, and a residual amplitude; each step's action is that amplitude times a uniform draw in
[-1, 1]^4. Episodes run until they terminate or reach ``--episode-steps``. The report counts:

* uncaught exceptions (any exception out of ``reset`` or ``step``; the soak goes on after one);
* NaN or infinite values in observations, rewards and info (MCOT+ is NaN by definition when the
  robot has made no forward progress, and is not counted then);
* termination reasons, and any that is not one of the documented ones;
* physics faults apart from falls: their share of the episodes, and every ``painleve`` ending
  with its mu and its Painleve quantity (a non-positive ``J_z D^-1 Jt^T`` or ``det A`` in the
  fault's evidence proves a genuine Painleve configuration; forward slip on dry ground can be
  one, above mu of about 0.4-0.5, and the soak draws mu up to 2);
* the largest energy-balance error of one step,
  ``|dE - (motor_work - friction_work - impact_loss)|``, in J and relative to the energy.

It passes (exit status 0) with zero exceptions, zero non-finite values and every termination named
(status 1 otherwise). Ctrl-C stops it early and still prints the report of the steps done (status
130). Not part of CI: 100,000 steps
take about 2-4 minutes on one free core.

Run: ``python benchmarks/soak.py [--steps 100000] [--seed 0] [--output soak.json]``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import traceback
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import slippery_biped_env  # noqa: F401  (registers the envs)
from slippery_biped_env.atomic import write_text
from slippery_biped_env.envs import LATEST_ENV_ID
from slippery_biped_env.envs.task import FALL_REASONS
from slippery_biped_env.evaluation.episode import play_episode
from slippery_biped_env.gait import shipped_gaits
from slippery_biped_env.hybrid import FAULT_REASONS

CONTROLLERS = ("pd", "io")
#: Friction patch layouts (x_start, x_end, mu), x in m from the first stance foot.
PATCH_LAYOUTS: dict[str, tuple[tuple[float, float, float], ...]] = {
    "none": (),
    "ice_ahead": ((0.3, 0.8, 0.03),),
    "alternating": ((0.2, 0.5, 0.05), (0.8, 1.2, 1.5), (1.5, 2.5, 0.02)),
}
MU_RANGE = (0.01, 2.0)
NAMED_REASONS = frozenset(FALL_REASONS) | frozenset(FAULT_REASONS)


@dataclass
class Report:
    """What the soak saw (JSON-ready)."""

    steps: int = 0
    episodes: int = 0
    truncated: int = 0  # episodes that reached --episode-steps (the time limit)
    exceptions: list[dict[str, Any]] = field(default_factory=list)
    non_finite: Counter = field(default_factory=Counter)  # where -> count
    terminations: Counter = field(default_factory=Counter)
    unnamed_terminations: Counter = field(default_factory=Counter)
    max_energy_error_j: float = 0.0
    max_energy_error_relative: float = 0.0
    max_energy_error_at: dict[str, Any] = field(default_factory=dict)
    #: Every painleve ending: mu, the Painleve quantity of its evidence, and whether it proves it.
    painleve: list[dict[str, Any]] = field(default_factory=list)
    #: Every other fault ending: its reason, settings and detail.
    other_faults: list[dict[str, Any]] = field(default_factory=list)
    wall_s: float = 0.0
    interrupted: bool = False

    @property
    def passed(self) -> bool:
        return not self.exceptions and not self.non_finite and not self.unnamed_terminations

    @property
    def faults(self) -> int:
        return sum(n for reason, n in self.terminations.items() if reason in FAULT_REASONS)

    @property
    def proven_painleve(self) -> int:
        return sum(1 for ending in self.painleve if ending["proven"])

    def as_dict(self) -> dict[str, Any]:
        episodes = max(self.episodes, 1)
        return {
            "passed": self.passed,
            "steps": self.steps,
            "episodes": self.episodes,
            "truncated_episodes": self.truncated,
            "unfinished_episodes": self.episodes - self.truncated - sum(self.terminations.values()),
            "uncaught_exceptions": len(self.exceptions),
            "exceptions": self.exceptions[:20],
            "non_finite_values": sum(self.non_finite.values()),
            "non_finite_where": dict(self.non_finite),
            "terminations": dict(self.terminations.most_common()),
            "unnamed_terminations": dict(self.unnamed_terminations),
            "fault_share": self.faults / episodes,
            "fault_share_without_proven_painleve": (self.faults - self.proven_painleve) / episodes,
            "painleve_endings": self.painleve,
            "other_fault_endings": self.other_faults,
            "max_energy_error_j": self.max_energy_error_j,
            "max_energy_error_relative": self.max_energy_error_relative,
            "max_energy_error_at": self.max_energy_error_at,
            "wall_s": round(self.wall_s, 1),
            "steps_per_s": round(self.steps / self.wall_s, 1) if self.wall_s else None,
            "interrupted": self.interrupted,
        }


class _Uniform:
    """Residual actions drawn uniformly from the box scaled by ``amplitude``, from the soak's own
    generator (so a soak is one random stream, episode after episode)."""

    def __init__(self, rng: np.random.Generator, amplitude: float):
        self._rng, self.amplitude = rng, amplitude

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self.amplitude * self._rng.uniform(-1.0, 1.0, 4), state


def _painleve_ending(env: gym.Env, config: dict[str, Any]) -> dict[str, Any]:
    """A painleve ending's mu and Painleve quantity, from the fault's evidence."""
    fault = getattr(env.unwrapped._backend, "simulator", None)
    fault = None if fault is None else fault.fault
    evidence = {} if fault is None else fault.evidence
    quantity = evidence.get("painleve_quantity")
    return {
        "mu": config.get("mu"),
        "layout": config["layout"],
        "painleve_quantity": quantity,
        "feet_on_ground": len(evidence.get("feet", [])),
        "mu_painleve": [foot["mu_painleve"] for foot in evidence.get("feet", [])],
        "proven": quantity is not None and quantity <= 0,
    }


def _non_finite(info: dict[str, Any], start_x: float) -> list[str]:
    """The info keys holding NaN or infinite numbers (MCOT+ without progress excepted)."""
    bad = []
    for key, value in info.items():
        if key == "events":
            numbers = [event["time"] for event in value]
        elif isinstance(value, (bool, str)) or value is None:
            continue
        elif isinstance(value, tuple) and all(isinstance(item, str) for item in value):
            continue  # names, e.g. foot_modes
        else:
            numbers = np.asarray(value, dtype=float).ravel().tolist()
        if key == "mcot_plus" and math.isnan(numbers[0]) and info["x_position"] <= start_x:
            continue
        if not all(math.isfinite(n) for n in numbers):
            bad.append(f"info[{key!r}]")
    return bad


class Soak:
    """Builds each env configuration once and runs episodes on them."""

    def __init__(self, args: argparse.Namespace):
        self.args = args
        self.rng = np.random.default_rng(args.seed)
        self.gaits = shipped_gaits()
        self.envs: dict[tuple[str, str, str], gym.Env] = {}
        self.report = Report()

    def env(self, gait: str, controller: str, layout: str) -> gym.Env:
        key = (gait, controller, layout)
        if key not in self.envs:
            self.envs[key] = gym.make(
                self.args.env_id,
                gait=gait,
                reference_controller=controller,
                friction=MU_RANGE,
                friction_patches=PATCH_LAYOUTS[layout] or None,
                max_episode_steps=self.args.episode_steps,
                disable_env_checker=True,
            )
        return self.envs[key]

    def episode(self, progress: tqdm) -> None:
        rng, args, report = self.rng, self.args, self.report
        config = {
            "gait": str(rng.choice(self.gaits)),
            "controller": str(rng.choice(CONTROLLERS)),
            "layout": str(rng.choice(list(PATCH_LAYOUTS))),
            "reset_noise_scale": float(rng.uniform(0.0, args.max_noise)),
            "amplitude": float(rng.uniform(0.0, 1.0)),
            "seed": int(rng.integers(2**31)),
        }
        env = self.env(config["gait"], config["controller"], config["layout"])
        env.unwrapped.reset_noise_scale = config["reset_noise_scale"]
        report.episodes += 1
        seen = {"step": 0, "start_x": 0.0, "energy": 0.0}

        def at_reset(observation, info) -> None:
            config["mu"] = info["mu"]
            seen.update(start_x=info["x_position"], energy=info["energy"])
            self._check(observation, 0.0, info, seen["start_x"], "reset")

        def at_step(step, observation, action, reward, terminated, truncated, info) -> None:
            seen["step"] = step
            report.steps += 1
            progress.update()
            self._check(observation, reward, info, seen["start_x"], "step")
            self._energy(info, seen["energy"], {**config, "step": step})
            seen["energy"] = info["energy"]

        try:
            played = play_episode(
                env,
                _Uniform(rng, config["amplitude"]),
                seed=config["seed"],
                max_steps=max(0, args.steps - report.steps),
                on_reset=at_reset,
                on_step=at_step,
                watchdog=False,
            )
            if played.terminated:
                reason = played.info["termination_reason"]
                report.terminations[reason] += 1
                if reason == "painleve":
                    report.painleve.append(_painleve_ending(env, config))
                elif reason in FAULT_REASONS:
                    fault = getattr(env.unwrapped._backend, "simulator", None)
                    detail = None if fault is None or fault.fault is None else fault.fault
                    report.other_faults.append(
                        {
                            **config,
                            "reason": reason,
                            "step": played.steps,
                            "detail": str(detail)[:400],
                        }
                    )
                if reason not in NAMED_REASONS:
                    report.unnamed_terminations[str(reason)] += 1
            elif played.truncated:
                report.truncated += 1
        except KeyboardInterrupt:
            raise
        except Exception as error:  # the soak's purpose: count what escapes, then go on
            report.exceptions.append(
                {
                    "type": type(error).__name__,
                    "message": str(error)[:300],
                    "config": config,
                    "step": seen["step"],
                    "where": traceback.format_exc(limit=-3)[-600:],
                }
            )

    def _check(self, observation, reward, info, start_x: float, when: str) -> None:
        report = self.report
        if not np.all(np.isfinite(observation)):
            report.non_finite[f"{when}: observation"] += 1
        if not math.isfinite(reward):
            report.non_finite[f"{when}: reward"] += 1
        for where in _non_finite(info, start_x):
            report.non_finite[f"{when}: {where}"] += 1

    def _energy(self, info: dict[str, Any], energy_before: float, where: dict) -> None:
        expected = info["motor_work"] - info["friction_work"] - info["impact_loss"]
        error = abs(info["energy"] - energy_before - expected)
        if not math.isfinite(error):
            return  # counted as non-finite already
        report = self.report
        relative = error / max(abs(info["energy"]), abs(energy_before), 1.0)
        report.max_energy_error_relative = max(report.max_energy_error_relative, relative)
        if error > report.max_energy_error_j:
            report.max_energy_error_j = error
            report.max_energy_error_at = {**where, "events": [e["edge"] for e in info["events"]]}

    def run(self) -> Report:
        start = time.perf_counter()
        with tqdm(total=self.args.steps, unit="step", desc="soak", smoothing=0.05) as progress:
            try:
                while self.report.steps < self.args.steps:
                    self.episode(progress)
                    progress.set_postfix(
                        exceptions=len(self.report.exceptions),
                        nan=sum(self.report.non_finite.values()),
                        episodes=self.report.episodes,
                        refresh=False,
                    )
            except KeyboardInterrupt:
                self.report.interrupted = True
        self.report.wall_s = time.perf_counter() - start
        for env in self.envs.values():
            env.close()
        return self.report


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000, help="env steps in all")
    parser.add_argument("--seed", type=int, default=0, help="seed of every random draw")
    parser.add_argument("--env-id", default=LATEST_ENV_ID, help="the env version to soak")
    parser.add_argument("--max-noise", type=float, default=0.1, help="largest reset noise, rad")
    parser.add_argument(
        "--episode-steps", type=int, default=1000, help="longest episode, env steps (10 s)"
    )
    parser.add_argument("--output", type=Path, default=None, help="also write the report (JSON)")
    args = parser.parse_args()
    if args.steps < 1 or args.episode_steps < 1:
        parser.error("--steps and --episode-steps must be at least 1")
    if not 0.0 <= args.max_noise <= 0.5:
        parser.error(f"--max-noise must lie in [0, 0.5], not {args.max_noise}")

    report = Soak(args).run()
    summary = report.as_dict()
    text = json.dumps(summary, indent=1)
    print(text)
    if args.output is not None:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        write_text(args.output, text + "\n")
        print(f"saved {args.output}", file=sys.stderr)
    print(
        f"{'PASS' if report.passed else 'FAIL'}: {report.steps} steps in {report.episodes}"
        f" episodes, {len(report.exceptions)} uncaught exceptions,"
        f" {sum(report.non_finite.values())} non-finite values,"
        f" {sum(report.unnamed_terminations.values())} unnamed terminations,"
        f" {report.faults} faults ({report.proven_painleve} proven painleve),"
        f" largest energy-balance error {report.max_energy_error_j:.3g} J"
        f" ({report.max_energy_error_relative:.3g} relative)"
        + (" [interrupted]" if report.interrupted else ""),
        file=sys.stderr,
    )
    if report.interrupted:
        return 130
    return 0 if report.passed else 1


if __name__ == "__main__":
    sys.exit(main())
