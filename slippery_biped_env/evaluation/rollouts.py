"""Recorded episodes for the figures and the video: every control period's state and info.

The sweep keeps one row per episode; the figures need trajectories (phase portraits, snapshots,
the domain timeline), so they rerun a few episodes here with a recorder on, through the env's
public API (observations, ``info`` keys, ``qpos``). Observation indices follow the table of the
env's docstring: joint angles (stance order) at 2-5, their rates at 9-12, the phase tau at 13.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from slippery_biped_env.evaluation.episode import play_episode
from slippery_biped_env.evaluation.policies import load_policy
from slippery_biped_env.evaluation.runner import make_env

__all__ = ["JOINTS", "Rollout", "record"]

#: Actuated joints in stance order, as the observation and the gait's Bezier rows list them.
JOINTS = ("stance knee", "stance hip", "swing hip", "swing knee")
_ANGLES, _RATES, _PHASE = slice(2, 6), slice(9, 13), 13


@dataclass
class Rollout:
    """One episode, sampled at the end of every control period (index 0: after the reset)."""

    gait: str
    controller: str
    mu: float
    control_period_s: float
    alpha: np.ndarray  # (4, 5) Bezier coefficients of the gait, stance order
    time_s: list[float] = field(default_factory=list)
    observation: list[np.ndarray] = field(default_factory=list)
    qpos: list[np.ndarray] = field(default_factory=list)  # MuJoCo dof order
    domain: list[str] = field(default_factory=list)
    stance_leg: list[str] = field(default_factory=list)
    contact_force: list[np.ndarray] = field(default_factory=list)  # (lambda_x, lambda_z), N
    slip_distance_m: list[float] = field(default_factory=list)  # cumulative
    events: list[tuple[float, str]] = field(default_factory=list)  # (time, edge), exact times
    frames: list[np.ndarray] = field(default_factory=list)  # rendered images, if asked for
    frame_time_s: list[float] = field(default_factory=list)  # the time of each frame
    termination_reason: str | None = None
    agent: str = "reference"  # whose policy ran

    @property
    def label(self) -> str:
        """What a video panel of this rollout is captioned with (the time is added per frame)."""
        return f"{self.agent}: {self.gait}, {self.controller}, mu = {self.mu:g}"

    @property
    def joint_angles(self) -> np.ndarray:
        return np.array(self.observation)[:, _ANGLES]

    @property
    def joint_rates(self) -> np.ndarray:
        return np.array(self.observation)[:, _RATES]

    @property
    def phase(self) -> np.ndarray:
        return np.array(self.observation)[:, _PHASE]


def record(
    gait: str,
    controller: str,
    mu: float,
    seconds: float,
    *,
    seed: int = 0,
    agent: str = "reference-slippery",
    render_every: int = 0,
    render_size: tuple[int, int] = (480, 360),
) -> Rollout:
    """Run one episode of ``agent`` on ``gait`` under ``controller`` at friction ``mu``.

    ``render_every`` > 0 also keeps a MuJoCo-rendered frame every that many control periods
    (needs an OpenGL backend: set ``MUJOCO_GL=egl`` on a headless machine).
    """
    kwargs = {"gait": gait, "reference_controller": controller, "friction": mu}
    if render_every:
        kwargs |= {"render_mode": "rgb_array", "width": render_size[0], "height": render_size[1]}
    env = make_env(kwargs, seconds)
    base: Any = env.unwrapped  # SlipperyBipedEnv: control_period, gait, qpos
    policy = load_policy(agent, env.action_space)
    rollout = Rollout(gait, controller, mu, float(base.control_period), base.gait.alpha.copy())
    rollout.agent = agent

    def sample(step: int, observation: np.ndarray, info: dict) -> None:
        rollout.time_s.append(step * rollout.control_period_s)
        rollout.observation.append(np.array(observation))
        rollout.qpos.append(base.qpos)
        rollout.domain.append(str(info["domain"]))
        rollout.stance_leg.append(str(info["stance_leg"]))
        rollout.contact_force.append(np.array(info["contact_force"], dtype=float))
        rollout.slip_distance_m.append(float(info["slip_distance"]))
        rollout.events.extend((float(e["time"]), str(e["edge"])) for e in info["events"])
        if render_every and step % render_every == 0:
            rollout.frames.append(np.asarray(env.render()))
            rollout.frame_time_s.append(step * rollout.control_period_s)

    try:
        episode = play_episode(
            env,
            policy,
            seed=seed,
            on_reset=lambda observation, info: sample(0, observation, info),
            on_step=lambda step, observation, action, reward, terminated, truncated, info: sample(
                step, observation, info
            ),
        )
        ended = episode.terminated or episode.timed_out  # (a hung step: what was recorded stays)
        rollout.termination_reason = episode.termination_reason if ended else None
    finally:
        env.close()
    return rollout
