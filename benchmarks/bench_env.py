"""Simulated seconds per wall-clock second of SlipperyBiped against Gymnasium's Walker2d-v5.

``SlipperyBiped-v1`` (the reference in continuous time) and ``SlipperyBiped-v2`` (sampled at
its default rate) run on each physics backend (the exact hybrid simulator, the default, and
MuJoCo's soft contact, ``physics="mujoco"``), otherwise on its defaults (PD reference inside, the
slippery gait, friction drawn from [0.1, 1.0] per episode) with a zero residual action;
Walker2d-v5 with random actions. All run in this process, one after the other, on one core;
episodes restart when they end. The ratio above 1 means the biped simulates faster than Walker2d.
Targets: ``SlipperyBiped-v2`` on the exact backend at least 3x, on dry ground and at mu = 0.05;
on MuJoCo at least 0.5x (its backend runs each control period's blocks in one compiled call,
:mod:`slippery_biped_env.envs.mujoco_loop`).

A batched row steps ``BATCH`` robots as one Gymnasium ``VectorEnv`` (``gym.make_vec`` with
``vectorization_mode="vector_entry_point"``, in this process) and gives their simulated seconds
in all (target: at least 6x Walker2d at N = 16); beside it, the compiled floor per robot, since
every robot's sample chain is its own call.

A second line runs the env on ice (``friction=0.05``), where the reference ends up standing in
double support (both feet on the ground, the two-contact Coulomb problem solved at every stage),
so double-support stepping is reported beside single support; a third on dry ground
(``friction=1.0``: single support only, the walking hot path). One more v2 line is the regime
an agent for slippery ground trains in: friction drawn from [0.05, 0.1], the residuals drawn
as residual PPO's initial policy draws them (zero mean, its initial standard deviation). Under
that noise the feet stick and slip in turn and a third or more of the control periods hold an
event, so this line measures the event path, which the zero-residual lines hardly touch.

A last line gives the compiled floor of v2: its compiled sample chain alone (one call per control
period, which takes the period's samples: a reference evaluation and an integration step each),
timed without the simulator or the env around it, in a period of steady walking. The sample clock
restarts at every impact, so such a period holds ten samples and one interval split by the
period's end: eleven intervals.

Regression guard: ``--check`` measures the single-env ratio of v2 to Walker2d-v5 (dry ground,
mu = 0.05, and on MuJoCo) as the median of 3 alternating runs (this machine is noisy) and fails
(exit status 1) when any falls more than 20 % below the figure recorded in
``benchmarks/results/bench_env_recorded.json``; ``--record`` measures the same way and writes
that file. Run ``--check`` before merging a change to the physics or the env.

Run: ``PYTHONPATH=. python benchmarks/bench_env.py [--seconds 20] [--check | --record]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import slippery_biped_env  # (registers the envs)
from slippery_biped_env.envs import LATEST_ENV_ID, V1_ENV_ID


def rate(
    env_id: str,
    wall_budget_s: float,
    zero_action: bool,
    *,
    noise_std: float | None = None,
    **kwargs,
) -> tuple[float, int]:
    """(simulated s per wall s, episodes) over about ``wall_budget_s`` of stepping: zero
    actions, actions drawn uniformly from the box, or with ``noise_std`` drawn as a Gaussian
    policy with that standard deviation and a zero mean draws them (clipped to the box)."""
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    env.action_space.seed(0)
    dt = env.unwrapped.control_period if env_id.startswith("Slippery") else env.unwrapped.dt
    zero = np.zeros(env.action_space.shape)
    rng = np.random.default_rng(0)
    steps, episodes, start = 0, 1, time.perf_counter()
    while time.perf_counter() - start < wall_budget_s:
        if noise_std is not None:
            action = policy_noise(rng, noise_std, zero.shape)
        else:
            action = zero if zero_action else env.action_space.sample()
        _, _, terminated, truncated, _ = env.step(action)
        steps += 1
        if terminated or truncated:
            env.reset()
            episodes += 1
    elapsed = time.perf_counter() - start
    env.close()
    return steps * dt / elapsed, episodes


#: The friction of the low-friction training row: the slippery end of ``bench_train.py``'s
#: range, below mu = 0.1, where the agents for slippery ground train.
LOW_FRICTION = (0.05, 0.1)


def policy_noise(rng: np.random.Generator, std: float, shape: tuple[int, ...]) -> np.ndarray:
    """Actions of a Gaussian policy with a zero mean and ``std``, clipped to the action box
    [-1, 1] as SB3 clips them."""
    return np.clip(rng.normal(0.0, std, shape), -1.0, 1.0)


def initial_policy_std() -> float:
    """The standard deviation of ``bench_train.py``'s agent's actions before any update (its
    table's ``log_std_init``): the residuals a training run starts with."""
    # (this folder's, and torch with it: imported for this row alone, not for --check)
    from bench_train import AGENT

    from slippery_biped_env.agents.builders import hyperparameters

    return float(np.exp(hyperparameters(AGENT)["policy_kwargs"]["log_std_init"]))


#: Robots of the batched row.
BATCH = 16


def batched_rate(env_id: str, wall_budget_s: float, num_envs: int) -> tuple[float, int]:
    """(simulated s per wall s of all ``num_envs`` robots together, episodes) of the batched
    VectorEnv, with zero residual actions, over about ``wall_budget_s``."""
    envs = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point")
    envs.reset(seed=0)
    dt = envs.unwrapped.envs[0].unwrapped.control_period
    zero = np.zeros(envs.action_space.shape)
    steps, episodes, start = 0, num_envs, time.perf_counter()
    while time.perf_counter() - start < wall_budget_s:
        _, _, terminated, truncated, _ = envs.step(zero)  # (same-step autoreset)
        steps += 1
        episodes += int(np.sum(terminated | truncated))
    elapsed = time.perf_counter() - start
    envs.close()
    return steps * num_envs * dt / elapsed, episodes


def compiled_floor(wall_budget_s: float = 2.0) -> float:
    """Simulated s per wall s of v2's compiled sample chain alone on dry ground: one call per
    control period, every interval of it free of events (the least the sampled env computes),
    in a period of steady walking (two steps and a few periods in)."""
    env = gym.make(LATEST_ENV_ID, friction=1.0)
    env.reset(seed=0)
    zero, steps = np.zeros(env.action_space.shape), 0
    while steps < 2:
        steps = env.step(zero)[4]["steps_walked"]
    for _ in range(5):  # (away from the touchdown, into single support)
        env.step(zero)
    sim = env.unwrapped._backend.simulator
    chain = sim._bindings.chains._chains[(sim.stance_leg, sim.domain.kind)]
    calls, start = 0, time.perf_counter()
    while time.perf_counter() - start < wall_budget_s:
        chain.evaluate()
        calls += 1
    elapsed = time.perf_counter() - start
    covered_s = float(chain.res.time_after[0] - chain.arg.time[0])  # (intervals need not be whole)
    env.close()
    return calls * covered_s / elapsed


#: The rows the regression guard measures: (label, keyword arguments of the env).
GUARD_ROWS = (
    ("mu = 1.0", {"friction": 1.0}),
    ("mu = 0.05", {"friction": 0.05}),
    ("physics = mujoco", {"physics": "mujoco"}),
)
RECORDED = Path(__file__).parent / "results" / "bench_env_recorded.json"
#: A ratio more than this far below the recorded one fails ``--check``.
ALLOWED_DROP = 0.2


def guard_ratios(seconds: float, rounds: int = 3) -> dict[str, float]:
    """Median over ``rounds`` alternating runs of each guard row's ratio to Walker2d-v5."""
    ratios: dict[str, list[float]] = {label: [] for label, _ in GUARD_ROWS}
    for round_index in range(rounds):
        walker, _ = rate("Walker2d-v5", seconds, zero_action=False)
        for label, kwargs in GUARD_ROWS:
            value, _ = rate(LATEST_ENV_ID, seconds, zero_action=True, **kwargs)
            ratios[label].append(value / walker)
            print(f"round {round_index + 1}: {LATEST_ENV_ID} ({label}) {value / walker:.2f}x")
    return {label: statistics.median(values) for label, values in ratios.items()}


def check(seconds: float) -> int:
    recorded = json.loads(RECORDED.read_text())
    measured = guard_ratios(seconds)
    failed = False
    for label, ratio in measured.items():
        floor = (1.0 - ALLOWED_DROP) * recorded["ratios"][label]
        verdict = "ok" if ratio >= floor else "FAIL"
        failed |= ratio < floor
        print(
            f"{LATEST_ENV_ID} ({label}): {ratio:.2f}x Walker2d, recorded "
            f"{recorded['ratios'][label]:.2f}x, floor {floor:.2f}x: {verdict}"
        )
    return 1 if failed else 0


def record(seconds: float) -> None:
    measured = guard_ratios(seconds)
    RECORDED.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "env_id": LATEST_ENV_ID,
        "ratios": measured,
        "seconds_per_run": seconds,
        "rounds": 3,
        "version": slippery_biped_env.__version__,
    }
    RECORDED.write_text(json.dumps(payload, indent=2) + "\n")
    print(f"recorded {measured} in {RECORDED}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="wall time per environment")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="the regression guard (see above)")
    mode.add_argument("--record", action="store_true", help="write the guard's recorded figure")
    args = parser.parse_args()
    if args.check:
        sys.exit(check(args.seconds))
    if args.record:
        record(args.seconds)
        return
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
    noise_std = initial_policy_std()
    value, episodes = rate(
        LATEST_ENV_ID, args.seconds, False, noise_std=noise_std, friction=LOW_FRICTION
    )
    rows.append((f"{LATEST_ENV_ID} (mu {list(LOW_FRICTION)}, policy noise)", value, episodes))
    value, episodes = batched_rate(LATEST_ENV_ID, args.seconds, BATCH)
    batched_label = f"{LATEST_ENV_ID} batched, N = {BATCH} (all robots)"
    rows.append((batched_label, value, episodes))
    walker, walker_episodes = rate("Walker2d-v5", args.seconds, zero_action=False)
    rows.append(("Walker2d-v5 (random actions)", walker, walker_episodes))
    for name, value, episodes in rows:
        print(f"{name:52s} {value:7.1f} sim-s/s ({episodes} ep.), {value / walker:.2f}x Walker2d")
    floor = compiled_floor()
    print(
        f"{'compiled floor of ' + LATEST_ENV_ID + ' (its sample chain alone)':52s} "
        f"{floor:7.1f} sim-s/s, {floor / walker:.2f}x Walker2d; the batched row's floor is the"
        " same per robot, since each robot's chain is a call of its own"
    )


if __name__ == "__main__":
    main()
