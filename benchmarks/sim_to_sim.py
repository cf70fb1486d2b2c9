"""Sim-to-sim: the reference gaits on the exact hybrid simulator and on MuJoCo's soft contact.

For each friction coefficient, gait (sticky-0.30, slippery-0.30) and reference controller (PD,
IO), one zero-residual episode of ``--seconds`` per physics backend, from the same seeded start;
printed as a markdown table: steps walked, stance slip per step (mm), the fall or fault that ended
the episode, mean forward speed (m/s) and MCOT+. Episodes that stop walking without falling
(standing in double support) show as ``no_progress``.

Run: ``PYTHONPATH=. python benchmarks/sim_to_sim.py [--seconds 15]`` (a few minutes on one core).
"""

from __future__ import annotations

import argparse
import math
import time

import gymnasium as gym

import slippery_biped_env  # noqa: F401  (registers SlipperyBiped-v0)
from slippery_biped_env.envs import ENV_ID
from slippery_biped_env.evaluation.episode import play_episode
from slippery_biped_env.gait.poincare import NoConsistentStart
from slippery_biped_env.policy import ReferencePolicy

FRICTIONS = (0.05, 0.1, 0.15, 0.2, 0.3, 0.5, 1.0)
GAITS = ("sticky-0.30", "slippery-0.30")
CONTROLLERS = ("pd", "io")
PHYSICS = ("hybrid", "mujoco")


def episode(
    physics: str, gait: str, mu: float, controller: str, seconds: float, env_id: str = ENV_ID
) -> dict:
    """One zero-residual episode's outcome."""
    env = gym.make(
        env_id,
        physics=physics,
        gait=gait,
        friction=mu,
        reference_controller=controller,
        max_episode_steps=None,
    )
    walked = {"steps": 0, "at": 0}  # steps walked, and the period of the last one

    def count_steps(k, observation, action, reward, terminated, truncated, info) -> None:
        if info["steps_walked"] > walked["steps"]:
            walked.update(steps=info["steps_walked"], at=k)

    try:
        played = play_episode(
            env,
            ReferencePolicy(),
            seed=0,
            max_steps=round(seconds / env.unwrapped.control_period),
            on_step=count_steps,
            watchdog=False,
        )
    except NoConsistentStart:  # the gait's start has no consistent impact on this ground
        return {
            "steps": 0,
            "slip_mm": math.nan,
            "reason": "no start",
            "speed": math.nan,
            "mcot": math.nan,
        }
    finally:
        env.close()
    steps, info = walked["steps"], played.info
    reason = played.termination_reason if played.terminated else None
    if reason is None and (played.steps - walked["at"]) * played.control_period_s > 3.0:
        reason = "no_progress"
    return {
        "steps": steps,
        "slip_mm": 1e3 * info["slip_distance"] / steps if steps else float("nan"),
        "reason": reason or "-",
        "speed": played.mean_speed_mps,
        "mcot": info["mcot_plus"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=15.0, help="simulated s per episode")
    parser.add_argument("--env-id", default=ENV_ID, help=f"env version (default: {ENV_ID})")
    args = parser.parse_args()
    print(
        "| mu | gait | ctrl | steps H / M | slip/step mm H / M | end H / M | speed m/s H / M"
        " | MCOT+ H / M |"
    )
    print("|---|---|---|---|---|---|---|---|")
    wall = time.perf_counter()
    for mu in FRICTIONS:
        for gait in GAITS:
            for controller in CONTROLLERS:
                h, m = (
                    episode(p, gait, mu, controller, args.seconds, args.env_id) for p in PHYSICS
                )
                print(
                    f"| {mu} | {gait} | {controller} | {h['steps']} / {m['steps']}"
                    f" | {h['slip_mm']:.1f} / {m['slip_mm']:.1f} | {h['reason']} / {m['reason']}"
                    f" | {h['speed']:.3f} / {m['speed']:.3f} | {h['mcot']:.3f} / {m['mcot']:.3f} |",
                    flush=True,
                )
    print(f"\n{time.perf_counter() - wall:.0f} s wall, {args.seconds:g} s per episode")


if __name__ == "__main__":
    main()
