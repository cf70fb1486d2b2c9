"""SB3 PPO training throughput (env steps per second) on SlipperyBiped against Walker2d-v5.

Both run residual PPO's settings from ``slippery_biped_env.agents.builders`` (n_envs, network,
n_steps, batch size, epochs), the same wrappers (SB3's Monitor, a DummyVecEnv, VecNormalize on
observations) and one torch thread, in this process. Their rollouts alternate (one of each, then
again), so a machine that other jobs share slows both alike. Each rollout is collected and learned
from, as in training; the first of each is a warm-up and not timed. SlipperyBiped runs as
``train.py`` trains it (the newest version, residual mode, friction drawn from [0.05, 1]). The ratio
at 1 means the env costs PPO no more than Walker2d does; the target is at least 1.2. SB3's own cost
per step bounds that ratio, so the env's share of PPO's step time is reported too: the same
vectorised envs stepped alone, as many steps as the timed rollouts, over PPO's time. They step
with the actions PPO's last rollout took (clipped to the action space, as SB3 clips them):
uniform actions over the whole box are another regime for the residual env, whose policy starts
near a zero residual (they drive its event path). A third row runs SlipperyBiped as ``train.py``
now steps it: one batched VectorEnv behind ``slippery_biped_env.agents.envs.VectorEnvAdapter``
(``slippery_biped_env.agents.envs.make_vec_env``, with its episode summaries). Beside the ratio of
the totals, each round's ratio (its rollouts ran back to back) gives a median and a range: on a
machine whose speed drifts, one run's ratio strays by a tenth or more.

Run: ``python benchmarks/bench_train.py [--rollouts 3] [--n-envs 4]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.vec_env import VecNormalize

import slippery_biped_env  # noqa: F401  (registers the envs)
from slippery_biped_env.agents import envs as training_envs
from slippery_biped_env.agents.builders import AGENTS, build_model
from slippery_biped_env.envs import LATEST_ENV_ID

AGENT = "residual-ppo"
BATCHED = f"{LATEST_ENV_ID} batched"
ENVS = {
    LATEST_ENV_ID: {"friction": (0.05, 1.0), "action_mode": "residual"},
    "Walker2d-v5": {},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rollouts", type=int, default=3, help="timed rollouts per env")
    parser.add_argument("--n-envs", type=int, default=AGENTS[AGENT].n_envs, help="envs per PPO")
    parser.add_argument("--n-steps", type=int, default=None, help="steps per env per rollout")
    args = parser.parse_args()
    if args.rollouts < 1 or args.n_envs < 1:
        parser.error("--rollouts and --n-envs must be at least 1")
    torch.set_num_threads(1)
    n_steps = args.n_steps or AGENTS[AGENT].hyperparameters["n_steps"]
    rollout = n_steps * args.n_envs
    models = {}
    for env_id in (*ENVS, BATCHED):
        if env_id == BATCHED:
            venv = training_envs.make_vec_env(LATEST_ENV_ID, ENVS[LATEST_ENV_ID], args.n_envs)
        else:
            venv = VecNormalize(
                make_vec_env(env_id, n_envs=args.n_envs, seed=0, env_kwargs=ENVS[env_id]),
                norm_reward=False,
            )
        model = build_model(AGENT, venv, seed=0, overrides={"n_steps": n_steps})
        model.set_logger(Logger(folder=None, output_formats=[]))  # (no SB3-<date> temp folder)
        model.learn(rollout)  # warm-up: first resets, compilation caches, allocation
        models[env_id] = model
    times: dict[str, list[float]] = {env_id: [] for env_id in models}  # s per rollout
    for _ in range(args.rollouts):
        for env_id, model in models.items():
            start = time.perf_counter()
            model.learn(rollout, reset_num_timesteps=False)
            times[env_id].append(time.perf_counter() - start)
    elapsed = {env_id: sum(seconds) for env_id, seconds in times.items()}
    rates = {env_id: args.rollouts * rollout / seconds for env_id, seconds in elapsed.items()}
    alone = {env_id: env_alone_s(model, args.rollouts) for env_id, model in models.items()}
    print(f"SB3 PPO, {args.n_envs} envs x {n_steps} steps per rollout, {args.rollouts} rollouts:")
    for env_id, rate in rates.items():
        share = alone[env_id] / elapsed[env_id]
        print(f"  {env_id:26s} {rate:7.0f} env steps/s, the env {share:.0%} of PPO's time")
    walker = rates["Walker2d-v5"]
    for env_id in (LATEST_ENV_ID, BATCHED):
        # Each round's rollouts ran back to back, so their ratio sees the machine alike; the
        # median and range over rounds show how far this noisy machine moves one run's figure.
        rounds = sorted(
            w / ours for w, ours in zip(times["Walker2d-v5"], times[env_id], strict=True)
        )
        print(
            f"ratio {env_id} / Walker2d-v5: {rates[env_id] / walker:.2f} (target >= 1.2); "
            f"per round: median {statistics.median(rounds):.2f}, "
            f"range {rounds[0]:.2f}-{rounds[-1]:.2f}"
        )


def env_alone_s(model, rollouts: int) -> float:
    """Seconds ``model``'s vectorised envs take on their own for ``rollouts`` rollouts of the
    actions its last rollout took (clipped to the action space, as SB3 clips them)."""
    venv, buffer = model.get_env(), model.rollout_buffer
    actions = buffer.actions
    if buffer.generator_ready:  # (flattened env by env for the updates: back to steps x envs)
        actions = actions.reshape(buffer.n_envs, buffer.buffer_size, -1).swapaxes(0, 1)
    actions = np.clip(actions, venv.action_space.low, venv.action_space.high)
    venv.reset()
    start = time.perf_counter()
    for _ in range(rollouts):
        for action in actions:
            venv.step(action)
    return time.perf_counter() - start


if __name__ == "__main__":
    main()
