"""Cost of one evaluation of the rigid-body terms (D, H, foot J and Jdot qd) from Python.

Measured next to MuJoCo's ``mj_forward`` on the same model in the same run, and printed as a ratio
(above 1 means faster than ``mj_forward``). Three ways to call the same compiled terms:

- ``buffers``: write the state into the bound numpy buffers and evaluate (the simulator's path);
- ``evaluate()``: the convenience API, which copies every output into a named tuple;
- ``casadi call``: an ordinary CasADi ``Function`` call from numpy, for comparison.

Run: ``python benchmarks/bench_dynamics.py [--robot amber3m] [--repeats 20000]``.
"""

from __future__ import annotations

import argparse
import timeit

import casadi as ca
import mujoco
import numpy as np

from slippery_biped_env.dynamics import BipedDynamics


def best_time_us(statement, repeats: int) -> float:
    """Best of five timings of ``repeats`` calls, in microseconds per call."""
    return min(timeit.repeat(statement, number=repeats, repeat=5)) / repeats * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="amber3m", help="shipped robot name or MJCF path")
    parser.add_argument("--repeats", type=int, default=20000, help="calls per timing")
    args = parser.parse_args()

    biped = BipedDynamics.from_robot(args.robot)
    model = biped.mjmodel
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    q, qd = rng.uniform(-1, 1, biped.n), rng.normal(0, 1, biped.n)
    data.qpos[:], data.qvel[:] = q, qd

    s = biped.symbolic
    terms = [s.D, s.H]
    for leg in biped.leg_names:
        terms += [s.feet[leg].jacobian, s.feet[leg].jacobian_dot_qd]
    plain = ca.Function("terms", [s.q, s.qd], terms)
    compiled = biped._numeric
    compiled.inputs[0][:], compiled.inputs[1][:] = q, qd

    mj_forward_us = best_time_us(lambda: mujoco.mj_forward(model, data), args.repeats)
    rows = [
        ("buffers (compiled C)", best_time_us(compiled.evaluate, args.repeats)),
        ("evaluate() (compiled C)", best_time_us(lambda: biped.evaluate(q, qd), args.repeats // 4)),
        ("casadi call (VM)", best_time_us(lambda: plain(q, qd), args.repeats // 4)),
    ]
    print(f"robot {args.robot}: n = {biped.n} dof")
    print(f"{'mj_forward':<26}{mj_forward_us:9.2f} us   (reference)")
    for name, micros in rows:
        print(f"{name:<26}{micros:9.2f} us   ratio vs mj_forward: {mj_forward_us / micros:6.2f}x")


if __name__ == "__main__":
    main()
