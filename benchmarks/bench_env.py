"""Simulated seconds per wall-clock second of SlipperyBiped against Gymnasium's Walker2d-v5.

``SlipperyBiped-v1`` (the reference in continuous time) and ``SlipperyBiped-v2`` (sampled at
its default rate) run on each physics backend (the exact hybrid simulator, the default, and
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

A last line gives the compiled floor of v2: the compiled calls a sampled controller cannot do
without (one reference evaluation and one integration step per sample), timed alone.

Run: ``PYTHONPATH=. python benchmarks/bench_env.py [--seconds 20]``.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import slippery_biped_env  # noqa: F401  (registers the envs)
from slippery_biped_env.envs import LATEST_ENV_ID, V1_ENV_ID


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


def compiled_floor(wall_budget_s: float = 2.0) -> float:
    """Simulated s per wall s of the compiled calls alone in v2's single support: per sample one
    reference-torque evaluation and one error-controlled step of the held-input dynamics (the
    least a sampled controller needs: at least one substep per sample)."""
    env = gym.make(LATEST_ENV_ID, friction=1.0)
    env.reset(seed=0)
    sim = env.unwrapped._backend.simulator
    stance = sim.stance_leg
    step = sim._functions[(stance, "stick")].step
    sim._load_inputs(step, sim._x, sim.sample_clock.period_s)
    q, qd, mu = sim.q, sim.qd, sim.mu
    calls, start = 0, time.perf_counter()
    while time.perf_counter() - start < wall_budget_s:
        sim._reference(stance, q, qd, mu, "stick", 1.0)
        step.evaluate()
        calls += 1
    elapsed = time.perf_counter() - start
    env.close()
    return calls * sim.sample_clock.period_s / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="wall time per environment")
    args = parser.parse_args()
    rows = []
    for env_id in (V1_ENV_ID, LATEST_ENV_ID):
        for label, kwargs in (
            ("defaults, zero residual", {}),
            ("mu = 1.0: single support", {"friction": 1.0}),
            ("mu = 0.05: double support", {"friction": 0.05}),
            ("physics='mujoco'", {"physics": "mujoco"}),
        ):
            value, episodes = rate(env_id, args.seconds, zero_action=True, **kwargs)
            rows.append((f"{env_id} ({label})", value, episodes))
    walker, walker_episodes = rate("Walker2d-v5", args.seconds, zero_action=False)
    rows.append(("Walker2d-v5 (random actions)", walker, walker_episodes))
    for name, value, episodes in rows:
        print(f"{name:52s} {value:7.1f} sim-s/s ({episodes} ep.), {value / walker:.2f}x Walker2d")
    floor = compiled_floor()
    print(
        f"{'compiled floor of ' + LATEST_ENV_ID + ' (reference + one step per sample)':52s} "
        f"{floor:7.1f} sim-s/s, {floor / walker:.2f}x Walker2d"
    )


if __name__ == "__main__":
    main()
