"""The walking task: observation, reward and termination, computed from the physics' accessors."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import casadi as ca

from slippery_biped_env.control.virtual_constraints import phase_fraction
from slippery_biped_env.envs.physics import Features, WalkerPhysics

__all__ = ["FALL_REASONS", "REWARD_KEYS", "RewardWeights", "SpeedWindow", "WalkingTask"]

#: Why a walking episode ends as a fall (physics faults add their own reasons).
FALL_REASONS = ("hip_too_low", "torso_pitch", "knee_on_ground", "torso_on_ground", "joint_limit")
#: The reward terms, as ``info`` keys; they sum exactly to the reward (in this order).
REWARD_KEYS = ("reward_progress", "reward_survival", "reward_energy", "reward_speed_tracking")
#: Seconds of hip progress that the speed-tracking term averages: about two walking steps at the
#: library's speeds, so the term sees the gait's mean speed, not its oscillation within a step.
SPEED_WINDOW_S = 1.0


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms (each term is dimensionless before weighting)."""

    progress: float = 1.0
    survival: float = 1.0
    energy: float = 1.0
    speed_tracking: float = 0.0
    #: m/s: how far the averaged speed may stray from the nominal one before the speed-tracking
    #: term falls to 1/e of its peak.
    speed_tracking_width_mps: float = 0.1

    def __post_init__(self) -> None:
        for name in ("progress", "survival", "energy", "speed_tracking"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f"the {name} reward weight must be finite, not {value!r}")
        width = self.speed_tracking_width_mps
        if not (math.isfinite(width) and width > 0):
            raise ValueError(f"speed_tracking_width must be a positive number, not {width!r}")


class SpeedWindow:
    """The hip's mean forward speed over the last ``window_s`` seconds of control periods.

    The speed-tracking reward reads this average rather than the instantaneous speed, which swings
    by tens of percent within every walking step. Until the window has filled (the first second
    of an episode) it averages the periods there are.
    """

    def __init__(self, period_s: float, window_s: float = SPEED_WINDOW_S):
        self.period_s = float(period_s)
        self._progress_m: deque[float] = deque(maxlen=max(1, round(window_s / period_s)))

    def clear(self) -> None:
        self._progress_m.clear()

    def get_state(self) -> tuple[float, ...]:
        return tuple(self._progress_m)

    def set_state(self, progress_m: tuple[float, ...]) -> None:
        self._progress_m.clear()
        self._progress_m.extend(progress_m)

    def push(self, progress_m: float) -> float:
        """Adds one period's progress (m); returns the mean speed over the window (m/s)."""
        self._progress_m.append(float(progress_m))
        return sum(self._progress_m) / (len(self._progress_m) * self.period_s)


@dataclass(frozen=True)
class WalkingTask:
    """Reward, observation and falls for walking at ``nominal_speed_mps``.

    Per control period of ``dt`` seconds, with ``dx`` the hip's forward progress and ``W+`` the
    positive motor work (``sum_k max(u_k qd_k, 0)`` integrated):

    * ``reward_progress = w_progress * dx / (v_nominal dt)``: 1 per period at the nominal speed;
    * ``reward_survival = w_survival`` while not terminated;
    * ``reward_energy = -w_energy * W+ / (m g v_nominal dt)``: the MCOT+ integrand;
    * ``reward_speed_tracking = w_speed * exp(-((v_avg - v_nominal) / width)^2)`` while not
      terminated, ``v_avg`` the hip's mean speed over the last second (:class:`SpeedWindow`): it
      peaks at the nominal speed, so walking faster than the gait is not paid for.
    """

    nominal_speed_mps: float
    weights: RewardWeights
    min_hip_height_m: float = 0.55
    max_pitch_rad: float = 0.6

    def outputs(
        self,
        physics: WalkerPhysics,
        stance_leg: str,
        features: Features,
        phase_range: tuple[ca.SX, ca.SX],
    ) -> list[ca.SX]:
        """The task's per-step values as expressions of the features (``physics`` compiles them
        with the features, :meth:`WalkerPhysics.evaluate`): the observation without its friction
        entries (see the env's table), then one fall test per :data:`FALL_REASONS` (1 where that
        reason holds), read back by :meth:`fall_reason`."""
        q_s, qd_s = features.q_stance, features.qd_stance
        observation = [
            features.hip[1],  # hip height
            *q_s[2:],  # pitch, then sk, sh, nsh, nsk
            *features.hip_velocity,
            *qd_s[2:],
            phase_fraction(features.phase_position, *phase_range),
            ca.SX(1.0 if stance_leg == physics.biped.leg_names[0] else -1.0),  # stance sign
        ]
        low, high = physics.joint_ranges[stance_leg]
        joints = q_s[physics.n_base :]
        outside = [ca.logic_or(q < lo, q > hi) for q, lo, hi in zip(joints, low, high, strict=True)]
        tests = [  # in the order of FALL_REASONS
            features.hip[1] < self.min_hip_height_m,
            ca.fabs(q_s[2]) > self.max_pitch_rad,
            ca.fmin(*features.knee_heights) < 0.0,
            features.torso_top_height < 0.0,
            ca.sum1(ca.vertcat(*outside)) > 0,
        ]
        return [*observation, *tests]

    def observation_size(self, physics: WalkerPhysics) -> int:
        """How many of :meth:`outputs` are the observation (the rest are the fall tests)."""
        return physics.task_output_count - len(FALL_REASONS)

    @staticmethod
    def fall_reason(tests: list[float]) -> str | None:
        """The first of :data:`FALL_REASONS` whose test in :meth:`outputs` holds, if one does."""
        if not any(tests):  # (every step but a fall's: one C call)
            return None
        return next(reason for reason, test in zip(FALL_REASONS, tests, strict=True) if test)

    def reward_terms(
        self,
        progress_m: float,
        positive_work_j: float,
        dt: float,
        weight_n: float,
        *,
        average_speed_mps: float,
        terminated: bool,
    ) -> dict[str, float]:
        """The named terms of one period's reward (keys :data:`REWARD_KEYS`); the reward is
        their sum. A terminated period earns neither survival nor speed tracking."""
        weights = self.weights
        distance = self.nominal_speed_mps * dt
        speed_error = (
            average_speed_mps - self.nominal_speed_mps
        ) / weights.speed_tracking_width_mps
        alive = 0.0 if terminated else 1.0
        return {
            "reward_progress": weights.progress * progress_m / distance,
            "reward_survival": weights.survival * alive,
            "reward_energy": -weights.energy * positive_work_j / (weight_n * distance),
            "reward_speed_tracking": weights.speed_tracking * alive * math.exp(-(speed_error**2)),
        }
