"""The walking task: observation, reward and termination, computed from the physics' accessors."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from slippery_biped_env.control.virtual_constraints import phase_fraction
from slippery_biped_env.envs.physics import Features, WalkerPhysics

__all__ = ["FALL_REASONS", "RewardWeights", "WalkingTask"]

#: Why a walking episode ends as a fall (physics faults add their own reasons).
FALL_REASONS = ("hip_too_low", "torso_pitch", "knee_on_ground", "torso_on_ground", "joint_limit")


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms (each term is dimensionless before weighting)."""

    progress: float = 1.0
    survival: float = 1.0
    energy: float = 1.0


@dataclass(frozen=True)
class WalkingTask:
    """Reward, observation and falls for walking at ``nominal_speed_mps``.

    Per control period of ``dt`` seconds, with ``dx`` the hip's forward progress and ``W+`` the
    positive motor work (``sum_k max(u_k qd_k, 0)`` integrated):

    * ``reward_progress = w_progress * dx / (v_nominal dt)``: 1 per period at the nominal speed;
    * ``reward_survival = w_survival`` while not terminated;
    * ``reward_energy = -w_energy * W+ / (m g v_nominal dt)``: the MCOT+ integrand.
    """

    nominal_speed_mps: float
    weights: RewardWeights
    min_hip_height_m: float = 0.55
    max_pitch_rad: float = 0.6

    def observation(
        self, physics: WalkerPhysics, features: Features, mu: float | None
    ) -> np.ndarray:
        q_s, qd_s = features.q_stance, features.qd_stance
        stance_sign = 1.0 if physics.sim.stance_leg == physics.biped.leg_names[0] else -1.0
        parts: list[Any] = [
            [features.hip[1]],  # hip height
            q_s[2:],  # pitch, then sk, sh, nsh, nsk
            features.hip_velocity,
            qd_s[2:],
            [self.phase(physics, features), stance_sign],
        ]
        if mu is not None:
            parts.append([mu])
        return np.concatenate(parts).astype(np.float64)

    def phase(self, physics: WalkerPhysics, features: Features) -> float:
        return phase_fraction(features.phase_position, *physics.gait_phase_range)

    def reward_terms(
        self, progress_m: float, positive_work_j: float, dt: float, weight_n: float
    ) -> dict[str, float]:
        distance = self.nominal_speed_mps * dt
        return {
            "reward_progress": self.weights.progress * progress_m / distance,
            "reward_survival": self.weights.survival,
            "reward_energy": -self.weights.energy * positive_work_j / (weight_n * distance),
        }

    def fall(self, physics: WalkerPhysics, features: Features) -> str | None:
        """The fall reason, if the robot has fallen (see :data:`FALL_REASONS`)."""
        q_s = features.q_stance
        if features.hip[1] < self.min_hip_height_m:
            return "hip_too_low"
        if abs(q_s[2]) > self.max_pitch_rad:
            return "torso_pitch"
        if features.knee_heights.min() < 0.0:
            return "knee_on_ground"
        if features.torso_top_height < 0.0:
            return "torso_on_ground"
        low, high = physics.joint_ranges[physics.sim.stance_leg]
        joints = q_s[physics.n_base :]
        if ((joints < low) | (joints > high)).any():
            return "joint_limit"
        return None
