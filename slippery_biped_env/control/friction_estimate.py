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

Impacts are read the same way. The velocity jump of an impact, seen by the encoders, gives the
impulse of each grounded foot from the impact law's own balance,

    J_c^T Lambda = D(q) (qd+ - qd-),

and a foot that slides after the impact (a slipping impact) has ``|Lambda_x| = mu Lambda_z``;
one that sticks bounds mu from below. On ground of moderate friction the only slides of a
walking gait are the few milliseconds after its impacts, which a 10 ms update of the force ratio
often misses: at mu = 0.2 a slide of 7.6 ms, peaking at 5 mm/s, can start 30 us before one
period's end and stop before the next. An estimator that runs at the controller's rate sees it.
The env feeds it that way on the hybrid physics (``friction_estimate_samples``, on by default
where the samples exist): besides each period's end, it reads the period's sample at which a
foot slid fastest (:class:`~slippery_biped_env.hybrid.events.
SlideSample`), where the foot is surely sliding; every sample of a slide gives the same ratio.

Forgetting rule, carried across steps, per foot (each foot stands on its own ground, and on a
patch boundary the two differ): a foot's measurement replaces what that foot said before (its
latest slide shows the ground under it now, which may be another patch than before); a bound
can only raise it, from ``prior`` for a foot not yet observed; nothing else changes it, and in
particular it does not decay. Without a slide nothing says that the friction has dropped, and a
drop shows itself at once: the foot slides, and the next update measures it. The estimate is the
lowest of the feet's (the ground that gives first: a trailing foot that slides on dry ground as
it unloads does not hide the ice under the leading one); before anything has been observed it
is ``prior``. Feet whose
normal force is below ``min_normal_force_fraction`` of the robot's weight (touching, barely
loaded) are not used: their ratio is dominated by the force's error.
"""

from __future__ import annotations

import math
from typing import Any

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
        self._start = self.prior if prior is None else float(prior)
        self._by_leg: dict[str, float] = {}
        #: The last slide's ratio (a measurement of mu), or ``None`` if none was seen yet.
        self.last_measurement: float | None = None

    @property
    def estimate(self) -> float:
        """The estimate of mu now: the lowest of the observed feet's, else the prior."""
        return min(self._by_leg.values()) if self._by_leg else self._start

    @property
    def by_leg(self) -> dict[str, float]:
        """Each observed foot's estimate of the ground under it."""
        return dict(self._by_leg)

    def get_state(self) -> dict[str, Any]:
        """What the estimate depends on, for :meth:`set_state` (an env's ``get_state``)."""
        return {"start": self._start, "by_leg": dict(self._by_leg), "last": self.last_measurement}

    def set_state(self, state: dict[str, Any]) -> None:
        self._start, self._by_leg = state["start"], dict(state["by_leg"])
        self.last_measurement = state["last"]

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
        generalised = (
            terms.mass_matrix @ np.asarray(qdd, float)
            + terms.bias
            - self._actuation @ np.asarray(torque_per_motor, float)
        )
        return self._solve(terms, generalised, grounded)

    def _solve(self, terms, generalised: np.ndarray, grounded) -> dict[str, np.ndarray]:
        """The grounded feet's (x, z) components whose J^T sum is ``generalised`` (lstsq)."""
        legs = [leg for leg in self.biped.leg_names if grounded.get(leg, False)]
        if not legs:
            return {}
        jacobian_t = np.hstack([terms.feet[leg].jacobian.T for leg in legs])  # n x 2k
        forces, *_ = np.linalg.lstsq(jacobian_t, generalised, rcond=None)
        return {leg: forces[2 * i : 2 * i + 2] for i, leg in enumerate(legs)}

    def update_impact(
        self,
        q: np.ndarray,
        qd_minus: np.ndarray,
        qd_plus: np.ndarray,
        grounded: dict[str, bool],
    ) -> float:
        """One impact, from the velocities just before and after it; the new estimate.

        Only an impact that leaves one foot on the ground is read. When both feet are down
        after it, how the velocity jump splits between them depends on the contact law's
        treatment of the second foot (the simulator settles a foot that would rebound too slowly
        straight into contact), and the split read off it can sit inside the cone of a foot
        that slides: an underestimate, which is the one error a robot on ice cannot afford."""
        if sum(bool(down) for down in grounded.values()) != 1:
            return self.estimate
        terms = self.biped.evaluate(np.asarray(q, float), np.asarray(qd_plus, float))
        jump = terms.mass_matrix @ (np.asarray(qd_plus, float) - np.asarray(qd_minus, float))
        impulses = self._solve(terms, jump, grounded)
        # An impulse smaller than the weight's over 1 ms is a touch, not an impact.
        return self._read(terms, impulses, self.min_normal_force_n * 1e-3)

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
        return self._read(terms, forces, self.min_normal_force_n)

    def _read(self, terms, forces: dict[str, np.ndarray], min_normal: float) -> float:
        """Coulomb's law on each foot's force (or impulse): a slide measures, a stick bounds."""
        measured = []
        for leg, (force_x, force_z) in forces.items():
            if force_z < min_normal:
                continue
            ratio = abs(float(force_x)) / float(force_z)
            if abs(float(terms.feet[leg].velocity[0])) > self.slip_speed_mps:
                measured.append(ratio)
                self._by_leg[leg] = ratio
            else:
                self._by_leg[leg] = max(self._by_leg.get(leg, self._start), ratio)
        if measured:  # (two sliding feet: the lower, the ground that gives first)
            self.last_measurement = min(measured)
        return self.estimate
