"""Simulated seconds per wall-clock second of the exact hybrid simulator.

The workload is AMBER-3M on one stance foot under a joint PD controller evaluated inside the
integration, advanced in 10 ms control periods: it tips over, its swing foot strikes the ground
(sticking and slipping impacts, leg relabelling), slips and re-sticks, until a fault (usually double
support) or 1.5 s, then starts again. The peer, measured in the same run on the same core, is raw
``mj_step`` of Gymnasium's Walker2d-v5 model (and, for orientation, the Walker2d-v5 environment
stepped with random actions). Ratios above 1 mean faster than the peer.

Run: ``python benchmarks/bench_simulator.py [--seconds 30] [--friction 0.6]``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.hybrid import HybridSimulator, JointPD

POSTURE = np.array([0.05, 0.05, -0.3, 0.7])  # stance order: sk, sh, nsh, nsk (rad)
CONTROL_PERIOD_S = 0.01


def stance_start(biped: BipedDynamics, pitch: float) -> tuple[np.ndarray, np.ndarray]:
    labelling = biped.labellings["left"]
    q = labelling.to_mujoco(np.array([0.0, 0.0, pitch, *POSTURE]))
    q[:2] -= biped.evaluate(q, np.zeros(biped.n)).feet["left"].position
    return q, np.zeros(biped.n)


def hybrid_rate(wall_budget_s: float, friction: float) -> tuple[float, int, int]:
    """(simulated s per wall s, events, episodes) over about ``wall_budget_s`` of wall time."""
    biped = BipedDynamics.from_robot("amber3m")
    sim = HybridSimulator(biped, JointPD(POSTURE, kp=300.0, kd=30.0), friction=friction)
    rng = np.random.default_rng(0)
    simulated, events, episodes = 0.0, 0, 0
    start = time.perf_counter()
    while time.perf_counter() - start < wall_budget_s:
        sim.reset(*stance_start(biped, rng.uniform(-0.1, 0.1)), "left")
        episodes += 1
        while sim.time < 1.5 and sim.fault is None:
            events += len(sim.advance(CONTROL_PERIOD_S).events)
        simulated += sim.time
    return simulated / (time.perf_counter() - start), events, episodes


def mj_step_rate(wall_budget_s: float) -> float:
    """Simulated s per wall s of raw mj_step on the Walker2d-v5 model, random controls."""
    path = Path(gym.__file__).parent / "envs" / "mujoco" / "assets" / "walker2d_v5.xml"
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < wall_budget_s:
        data.ctrl[:] = rng.uniform(-1, 1, model.nu)
        for _ in range(1000):
            mujoco.mj_step(model, data)
        steps += 1000
        if not np.isfinite(data.qpos).all() or data.qpos[1] < 0.5:
            mujoco.mj_resetData(model, data)
    return steps * model.opt.timestep / (time.perf_counter() - start)


def walker_env_rate(wall_budget_s: float) -> float:
    """Simulated s per wall s of the Walker2d-v5 environment under random actions."""
    env = gym.make("Walker2d-v5")
    env.reset(seed=0)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < wall_budget_s:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        steps += 1
        if terminated or truncated:
            env.reset()
    return steps * env.unwrapped.dt / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="wall time per measurement")
    parser.add_argument("--friction", type=float, default=0.6, help="ground friction mu")
    args = parser.parse_args()

    hybrid, events, episodes = hybrid_rate(args.seconds, args.friction)
    raw = mj_step_rate(args.seconds)
    walker = walker_env_rate(args.seconds)
    print(f"hybrid simulator (AMBER-3M, PD, mu = {args.friction}): {hybrid:8.1f} sim-s/s")
    print(f"  {episodes} episodes, {events} events")
    print(f"raw mj_step, Walker2d-v5 model:              {raw:8.1f} sim-s/s")
    print(f"Walker2d-v5 environment, random actions:     {walker:8.1f} sim-s/s")
    print(f"ratio hybrid / raw mj_step:   {hybrid / raw:5.2f}")
    print(f"ratio hybrid / Walker2d-v5:   {hybrid / walker:5.2f}")


if __name__ == "__main__":
    main()
