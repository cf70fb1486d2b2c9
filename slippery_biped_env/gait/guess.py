"""Initial guesses for the gait optimiser: a cold start, or a warm start from a solved gait.

:func:`initial_guess` needs no stored solution.

Three postures are found by inverse kinematics: the start of the step (hip half a step behind the
stance foot, swing foot a full step behind, both on the ground), mid-step (hip over the stance
foot, swing foot lifted) and the end (the mirror of the start). They are joined by a quadratic in
the phase, which gives velocities and accelerations; forces carry the weight, torques start at
zero, and alpha is the least-squares Bezier fit of the actuated joints along the guess.

:func:`guess_from_gait` starts from a solved gait with the same phases instead (the library's
nearest, :func:`nearest_gait`): its orbit resampled onto the new mesh, phase by phase in
normalised time, with its durations, Bezier coefficients and phase-variable range. Near the new
optimum already, IPOPT then needs fewer iterations than from the cold start.
"""

from __future__ import annotations

from math import comb
from typing import Any

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.gait.gait import Gait
from slippery_biped_env.gait.problem import GaitProblem

__all__ = ["guess_from_gait", "initial_guess", "nearest_gait", "posture"]


def posture(
    biped: BipedDynamics,
    stance_leg: str,
    hip: tuple[float, float],
    swing_foot: tuple[float, float],
    pitch: float,
    pitch_dof: int,
) -> np.ndarray:
    """q (MuJoCo order) with the stance foot at the origin, the stance hip at ``hip`` and the
    swing foot at ``swing_foot`` (x, z in m), torso pitch fixed, knees bent forward."""
    swing_leg = next(leg for leg in biped.leg_names if leg != stance_leg)
    free = [d for d in range(biped.n) if d != pitch_dof]
    start = np.zeros(biped.n)
    for leg in biped.tree.legs:
        start[list(leg.dofs)] = 0.3  # bent knees pick the forward-knee branch
        start[leg.dofs[0]] = 0.0
    start[pitch_dof] = pitch
    hip_of = _hip_function(biped, stance_leg)

    def residual(values: np.ndarray) -> np.ndarray:
        q = start.copy()
        q[free] = values
        feet = biped.evaluate(q, np.zeros(biped.n)).feet
        return np.concatenate(
            [
                feet[stance_leg].position,
                feet[swing_leg].position - swing_foot,
                np.asarray(hip_of(q)).ravel() - hip,
            ]
        )

    solution = least_squares(residual, start[free], xtol=1e-14, ftol=1e-14, gtol=1e-14)
    if np.max(np.abs(solution.fun)) > 1e-8:
        raise ValueError(f"no posture puts the hip at {hip} and the swing foot at {swing_foot}")
    q = start.copy()
    q[free] = solution.x
    return q


def _hip_function(biped: BipedDynamics, leg: str) -> ca.Function:
    """The leg's hip position as a function of q (it exists as an expression only)."""
    return ca.Function("hip", [biped.symbolic.q], [biped.symbolic.feet[leg].hip_position])


def _bernstein(tau: np.ndarray, degree: int = 4) -> np.ndarray:
    return np.stack(
        [comb(degree, k) * tau**k * (1 - tau) ** (degree - k) for k in range(degree + 1)], axis=1
    )


def initial_guess(
    problem: GaitProblem,
    biped: BipedDynamics,
    *,
    stance_leg: str,
    pitch_dof: int,
    x_dof: int,
    actuated_dofs: np.ndarray,
    phase_position,
    step_duration_s: float = 0.5,
    hip_height_fraction: float = 0.94,
) -> dict[str, object]:
    """Node values for every phase of ``problem`` (see ``HermiteSimpson.set_initial``)."""
    leg_length = _leg_length(biped, stance_leg)
    step = problem.speed_mps * step_duration_s
    height = hip_height_fraction * np.sqrt(leg_length**2 - (step / 2) ** 2)
    lean = 0.05
    start = posture(biped, stance_leg, (-step / 2, height), (-step, 0.0), lean, pitch_dof)
    middle = posture(
        biped, stance_leg, (0.0, height), (0.0, 1.5 * problem.clearance_m), lean, pitch_dof
    )
    end = posture(biped, stance_leg, (step / 2, height), (step, 0.0), lean, pitch_dof)

    def along(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, dq/dt, d2q/dt2 on the quadratic through the three postures (columns = times)."""
        t = tau[None, :]
        weights = ((1 - t) * (1 - 2 * t), 4 * t * (1 - t), t * (2 * t - 1))
        slopes = (4 * t - 3, 4 - 8 * t, 4 * t - 1)
        curvature = (4.0, -8.0, 4.0)
        points = (start[:, None], middle[:, None], end[:, None])
        q = sum(w * p for w, p in zip(weights, points, strict=True))
        qd = sum(w * p for w, p in zip(slopes, points, strict=True)) / step_duration_s
        qdd = sum(c * p for c, p in zip(curvature, points, strict=True)) / step_duration_s**2
        return q, qd + np.zeros_like(q), qdd + np.zeros_like(q)

    total_intervals = sum(phase.intervals for phase in problem.phases)
    weight = biped.tree.total_mass * -biped.tree.gravity[1]
    guess: dict[str, Any] = {"q": [], "qd": [], "qdd": [], "u": [], "force": [], "durations": []}
    tau_start, slid = 0.0, 0.0
    for phase in problem.phases:
        share = phase.intervals / total_intervals
        tau = tau_start + share * np.linspace(0.0, 1.0, 2 * phase.intervals + 1)
        q, qd, qdd = along(tau)
        q[x_dof] += slid
        if phase.domain.kind == "slip" and problem.slip_distance_m:
            # The whole robot slides with its stance foot, decelerating to rest at the switch.
            duration = share * step_duration_s
            sigma, distance = phase.domain.slip_direction, problem.slip_distance_m
            s = np.linspace(0.0, 1.0, tau.size)
            q[x_dof] += sigma * distance * (1 - (1 - s) ** 2)
            qd[x_dof] += sigma * distance * 2 * (1 - s) / duration
            qdd[x_dof] += -sigma * distance * 2 / duration**2
            slid += sigma * distance
        guess["q"].append(q)
        guess["qd"].append(qd)
        guess["qdd"].append(qdd)
        guess["u"].append(np.zeros((len(actuated_dofs), tau.size)))
        guess["force"].append(np.vstack([np.zeros(tau.size), np.full(tau.size, weight)]))
        guess["durations"].append(share * step_duration_s)
        tau_start += share

    samples = np.linspace(0.0, 1.0, 41)
    q_samples, _, _ = along(samples)
    alpha, *_ = np.linalg.lstsq(_bernstein(samples), q_samples[list(actuated_dofs)].T, rcond=None)
    guess.update(alpha=alpha.T, p0=float(phase_position(start)), p1=float(phase_position(end)))
    return guess


def _leg_length(biped: BipedDynamics, leg: str) -> float:
    """Hip-to-foot distance with the leg straight (all angles zero)."""
    q = np.zeros(biped.n)
    foot = biped.evaluate(q, q).feet[leg].position
    return float(np.linalg.norm(foot - np.asarray(_hip_function(biped, leg)(q)).ravel()))


def guess_from_gait(gait: Gait, problem: GaitProblem) -> dict[str, object]:
    """Node values for every phase of ``problem`` from ``gait``'s orbit (a warm start).

    The gait must have ``problem``'s phases (the same contact domains in the same order) and
    robot; any mesh and speed will do. Accelerations are the time derivative of the orbit's
    velocities (the orbit stores positions, velocities, torques and forces).
    """
    domains = tuple(phase.domain for phase in problem.phases)
    if gait.domains != domains or gait.robot != problem.robot:
        raise ValueError(
            f"a warm start needs a gait of the same robot and phases: {gait.name} has "
            f"{[d.value for d in gait.domains]} on {gait.robot}, the problem "
            f"{[d.value for d in domains]} on {problem.robot}"
        )
    guess: dict[str, Any] = {"q": [], "qd": [], "qdd": [], "u": [], "force": [], "durations": []}
    for phase, orbit in zip(problem.phases, gait.orbit, strict=True):
        duration = float(orbit.time[-1] - orbit.time[0])
        known = (orbit.time - orbit.time[0]) / duration  # normalised time of the stored nodes
        wanted = np.linspace(0.0, 1.0, 2 * phase.intervals + 1)  # ... and of the new ones
        qdd = np.gradient(orbit.qd, orbit.time, axis=0)
        for name, values in (
            ("q", orbit.q),
            ("qd", orbit.qd),
            ("qdd", qdd),
            ("u", orbit.u),
            ("force", orbit.force),
        ):
            columns = [np.interp(wanted, known, values[:, j]) for j in range(values.shape[1])]
            guess[name].append(np.array(columns))
        guess["durations"].append(duration)
    guess.update(alpha=np.asarray(gait.alpha), p0=gait.p0, p1=gait.p1)
    return guess


def nearest_gait(problem: GaitProblem, candidates: list[Gait]) -> Gait:
    """The candidate closest to ``problem``: same robot and phases, then nearest in speed, then
    in design friction (on a log scale: 0.05 is as far from 0.1 as 0.1 from 0.2)."""
    domains = tuple(phase.domain for phase in problem.phases)
    usable = [g for g in candidates if g.domains == domains and g.robot == problem.robot]
    if not usable:
        raise ValueError(
            f"no gait with the phases {[d.value for d in domains]} on {problem.robot} to start from"
        )
    return min(
        usable,
        key=lambda g: (
            abs(g.speed_mps - problem.speed_mps),
            abs(np.log(g.design_mu / problem.design_mu)),
        ),
    )
