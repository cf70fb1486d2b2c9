"""An online estimate of the ground's friction coefficient from what the robot can measure.

The oracle ``observe_friction`` of the env hands a policy the true mu. A robot has to infer it.
This estimator uses what AMBER-3M measures or knows:

* joint angles and velocities (encoders), and the planar base's pose and velocity (the boom's
  encoders, or an IMU): ``q`` and ``qd``;
* the generalised accelerations ``qdd`` (the base's from the accelerometer, the joints' by
  differentiating the encoders; in simulation the exact ones at the end of each control period);
* the torques it commands (per motor, after saturation);
* which feet are on the ground (foot switches, or a normal-force threshold);
* its model: D, H, B and the feet's Jacobians.

From these it infers each grounded foot's contact force from the equation of motion,

    J_c^T lambda = D(q) qdd + H(q, qd) - B u,

by least squares (two unknowns per grounded foot against the robot's n equations, which agree
exactly when the model is right). Coulomb's law then says what the force ratio
``|lambda_x| / lambda_z`` tells about mu:

* a foot that slides (horizontal speed above ``slip_speed_mps``) has ``|lambda_x| = mu lambda_z``:
  the ratio *is* mu, a measurement;
* a foot that sticks has ``|lambda_x| <= mu lambda_z``: the ratio is a lower bound on mu.

Forgetting rule, carried across steps: a measurement replaces the estimate (the latest slide
shows the ground under the robot now, which may be another patch than before); a bound can only
raise it; nothing else changes it, and in particular it does not decay. Without a slide nothing
says that the friction has dropped, and a drop shows itself at once: the foot slides, and the
next update measures it. Before anything has been observed the estimate is ``prior``. Feet whose
normal force is below ``min_normal_force_fraction`` of the robot's weight (touching, barely
loaded) are not used: their ratio is dominated by the force's error.
"""

from __future__ import annotations

import math

import numpy as np

from slippery_biped_env.dynamics import BipedDynamics

__all__ = ["FrictionEstimator"]


class FrictionEstimator:
    """Coulomb's law read off the inferred contact forces (see the module docstring).

    Args:
        biped: the robot's model.
        prior: the estimate before any observation.
        slip_speed_mps: a grounded foot moving faster than this horizontally is sliding.
        min_normal_force_fraction: grounded feet carrying less than this share of the robot's
            weight are left out.
    """

    def __init__(
        self,
        biped: BipedDynamics,
        *,
        prior: float = 1.0,
        slip_speed_mps: float = 1e-3,
        min_normal_force_fraction: float = 0.05,
    ):
        if not (math.isfinite(prior) and prior > 0):
            raise ValueError(f"the prior friction estimate must be positive, not {prior!r}")
        if not (math.isfinite(slip_speed_mps) and slip_speed_mps > 0):
            raise ValueError(f"slip_speed_mps must be a positive speed, not {slip_speed_mps!r}")
        if not 0 < min_normal_force_fraction < 1:
            raise ValueError(
                f"min_normal_force_fraction must lie in (0, 1), not {min_normal_force_fraction!r}"
            )
        self.biped = biped
        self.prior = float(prior)
        self.slip_speed_mps = float(slip_speed_mps)
        weight_n = biped.tree.total_mass * abs(biped.tree.gravity[1])
        self.min_normal_force_n = float(min_normal_force_fraction) * weight_n
        self._actuation = np.asarray(biped.tree.actuation, dtype=float)
        self.reset()

    def reset(self, prior: float | None = None) -> None:
        """Forget every observation (a new episode, or the robot put on unknown ground)."""
        self.estimate = self.prior if prior is None else float(prior)
        #: The last slide's ratio (a measurement of mu), or ``None`` if none was seen yet.
        self.last_measurement: float | None = None

    def contact_forces(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        qdd: np.ndarray,
        torque_per_motor: np.ndarray,
        grounded: dict[str, bool],
    ) -> dict[str, np.ndarray]:
        """Each grounded foot's (lambda_x, lambda_z), N, from the equation of motion."""
        terms = self.biped.evaluate(np.asarray(q, float), np.asarray(qd, float))
        return self._inferred(terms, qdd, torque_per_motor, grounded)

    def _inferred(self, terms, qdd, torque_per_motor, grounded) -> dict[str, np.ndarray]:
        """:meth:`contact_forces` from the model's terms at (q, qd), evaluated once."""
        legs = [leg for leg in self.biped.leg_names if grounded.get(leg, False)]
        if not legs:
            return {}
        generalised = (
            terms.mass_matrix @ np.asarray(qdd, float)
            + terms.bias
            - self._actuation @ np.asarray(torque_per_motor, float)
        )
        jacobian_t = np.hstack([terms.feet[leg].jacobian.T for leg in legs])  # n x 2k
        forces, *_ = np.linalg.lstsq(jacobian_t, generalised, rcond=None)
        return {leg: forces[2 * i : 2 * i + 2] for i, leg in enumerate(legs)}

    def update(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        qdd: np.ndarray,
        torque_per_motor: np.ndarray,
        grounded: dict[str, bool],
    ) -> float:
        """One observation (say, at the end of each control period); the new estimate."""
        terms = self.biped.evaluate(np.asarray(q, float), np.asarray(qd, float))
        forces = self._inferred(terms, qdd, torque_per_motor, grounded)
        if not forces:
            return self.estimate
        measured, bound = [], 0.0
        for leg, (force_x, force_z) in forces.items():
            if force_z < self.min_normal_force_n:
                continue
            ratio = abs(float(force_x)) / float(force_z)
            if abs(float(terms.feet[leg].velocity[0])) > self.slip_speed_mps:
                measured.append(ratio)
            else:
                bound = max(bound, ratio)
        if measured:  # (two sliding feet: the lower, the ground that gives first)
            self.last_measurement = min(measured)
            self.estimate = self.last_measurement
        self.estimate = max(self.estimate, bound)
        return self.estimate
