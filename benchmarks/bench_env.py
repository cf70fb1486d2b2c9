"""Simulated seconds per wall-clock second of SlipperyBiped-v0 against Gymnasium's Walker2d-v5.

``SlipperyBiped-v0`` runs on each physics backend (the exact hybrid simulator, the default, and
MuJoCo's soft contact, ``physics="mujoco"``), otherwise on its defaults (PD reference inside, the
slippery gait, friction drawn from [0.1, 1.0] per episode) with a zero residual action;
Walker2d-v5 with random actions. All run in this process, one after the other, on one core;
episodes restart when they end. The ratio above 1 means the biped simulates faster than Walker2d.
Target: at least 1 for the exact backend (MuJoCo's steps the controller in Python at every 0.5 ms
``mj_step``, so it is slower).

A second line runs the env on ice (``friction=0.05``), where the reference ends up standing in
double support (both feet on the ground, the two-contact Coulomb problem solved at every stage),
so double-support stepping is reported beside single support; a third on dry ground
(``friction=1.0``: single support only, the walking hot path).

Run: ``PYTHONPATH=. python benchmarks/bench_env.py [--seconds 20]``.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import slippery_biped_env  # noqa: F401  (registers SlipperyBiped-v0)


def rate(env_id: str, wall_budget_s: float, zero_action: bool, **kwargs) -> tuple[float, int]:
    """(simulated s per wall s, episodes) over about ``wall_budget_s`` of stepping."""
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    env.action_space.seed(0)
    dt = env.unwrapped.control_period if env_id.startswith("Slippery") else env.unwrapped.dt
    zero = np.zeros(env.action_space.shape)
    steps, episodes, start = 0, 1, time.perf_counter()
    while time.perf_counter() - start < wall_budget_s:
        action = zero if zero_action else env.action_space.sample()
        _, _, terminated, truncated, _ = env.step(action)
        steps += 1
        if terminated or truncated:
            env.reset()
            episodes += 1
    elapsed = time.perf_counter() - start
    env.close()
    return steps * dt / elapsed, episodes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="wall time per environment")
    args = parser.parse_args()
    biped, biped_episodes = rate("SlipperyBiped-v0", args.seconds, zero_action=True)
    dry, dry_episodes = rate("SlipperyBiped-v0", args.seconds, zero_action=True, friction=1.0)
    ice, ice_episodes = rate("SlipperyBiped-v0", args.seconds, zero_action=True, friction=0.05)
    mujoco, mujoco_episodes = rate(
        "SlipperyBiped-v0", args.seconds, zero_action=True, physics="mujoco"
    )
    walker, walker_episodes = rate("Walker2d-v5", args.seconds, zero_action=False)
    rows = [
        ("SlipperyBiped-v0 (defaults, zero residual)", biped, biped_episodes),
        ("SlipperyBiped-v0 (mu = 1.0: single support)", dry, dry_episodes),
        ("SlipperyBiped-v0 (mu = 0.05: double support)", ice, ice_episodes),
        ("SlipperyBiped-v0 physics='mujoco'", mujoco, mujoco_episodes),
        ("Walker2d-v5 (random actions)", walker, walker_episodes),
    ]
    for name, value, episodes in rows:
        print(f"{name:46s} {value:7.1f} sim-s/s ({episodes} ep.), {value / walker:.2f}x Walker2d")


if __name__ == "__main__":
    main()
