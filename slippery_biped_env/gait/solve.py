"""Solve a :class:`GaitProblem`, cold or from a solved gait, and package the result as a
:class:`Gait`."""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.gait.gait import Gait, OrbitPhase
from slippery_biped_env.gait.guess import guess_from_gait, initial_guess
from slippery_biped_env.gait.problem import GaitProblem
from slippery_biped_env.gait.transcription import HermiteSimpson

__all__ = ["GaitOptimizationError", "solve_gait"]


class GaitOptimizationError(RuntimeError):
    """IPOPT did not find a feasible optimum; the message carries its return status."""


def solve_gait(
    problem: GaitProblem,
    *,
    biped: BipedDynamics | None = None,
    verbose: bool = True,
    max_iterations: int = 1000,
    warm_start: Gait | None = None,
    hessian: str = "exact",
) -> Gait:
    """Transcribe, guess, solve with IPOPT and return the gait (no stability analysis yet).

    The guess is the cold start of :func:`.guess.initial_guess`, or ``warm_start``'s orbit (a
    solved gait with the same phases, :func:`.guess.guess_from_gait`); the solver record says
    which (``solver["warm_start"]``: the gait's name, or None). ``hessian`` is IPOPT's Hessian of
    the Lagrangian: ``"exact"`` (the default: about half the iterations of the alternative, each
    as cheap) or ``"limited-memory"`` (L-BFGS)."""
    started = time.perf_counter()
    nlp = HermiteSimpson(problem, biped)
    if warm_start is not None:
        guess = guess_from_gait(warm_start, problem)
    else:
        guess = initial_guess(
            problem,
            nlp.biped,
            stance_leg=nlp.stance_leg,
            pitch_dof=nlp.pitch_dof,
            x_dof=nlp.x_dof,
            actuated_dofs=nlp.actuated_dofs,
            phase_position=nlp.phase_position,
        )
    nlp.set_initial(guess)
    solution = nlp.solve(
        verbose=verbose,
        max_iterations=max_iterations,
        hessian=hessian,
        warm=warm_start is not None,
    )
    stats = solution.stats
    if not stats.get("success", False):
        status = stats.get("return_status", "unknown")
        raise GaitOptimizationError(f"{problem.name}: IPOPT stopped with {status}")
    value = solution.value
    step_length_m, impulse = nlp.step_ends(solution)
    orbit, start = [], 0.0
    for phase in nlp.phases:
        duration = float(value(phase.duration))
        times = start + np.linspace(0.0, duration, phase.nodes)
        orbit.append(
            OrbitPhase(
                domain=phase.domain,
                time=times,
                q=value(phase.q).T.copy(),
                qd=value(phase.qd).T.copy(),
                u=value(phase.u).T.copy(),
                force=value(phase.force).T.copy(),
            )
        )
        start += duration
    tree = nlp.biped.tree
    return Gait(
        name=problem.name,
        family=problem.family,
        robot=problem.robot,
        stance_leg=nlp.stance_leg,
        speed_mps=problem.speed_mps,
        design_mu=problem.design_mu,
        impact=problem.impact,
        phase_variable=problem.phase_variable,
        epsilon=problem.epsilon,
        alpha=np.asarray(value(nlp.alpha)),
        p0=float(value(nlp.p0)),
        p1=float(value(nlp.p1)),
        step_length_m=step_length_m,
        step_duration_s=start,
        orbit=tuple(orbit),
        post_impact=(orbit[0].q[0].copy(), orbit[0].qd[0].copy()),
        pre_impact=(orbit[-1].q[-1].copy(), orbit[-1].qd[-1].copy()),
        impulse=impulse,
        cost=solution.cost,
        solver={
            "solver": "ipopt",
            "linear_solver": "mumps",
            "hessian": "exact" if hessian == "exact" else "limited-memory (L-BFGS)",
            "transcription": "hermite-simpson",
            "intervals": [p.intervals for p in problem.phases],
            "warm_start": None if warm_start is None else warm_start.name,
            "iterations": int(stats.get("iter_count", -1)),
            "return_status": str(stats.get("return_status", "")),
            "solve_time_s": round(time.perf_counter() - started, 3),
            "casadi_version": str(getattr(ca, "__version__", "unknown")),
        },
        analysis={
            "total_mass_kg": tree.total_mass,
            "gravity_mps2": -tree.gravity[1],
            # the dof each actuator drives, in MuJoCo actuator order (the order of ``u``)
            "actuator_dofs": [int(np.argmax(np.abs(column))) for column in tree.actuation.T],
            "constraints": {
                "clearance_m": problem.clearance_m,
                "max_pitch_rad": problem.max_pitch_rad,
                "joint_speed_limit_rps": problem.joint_speed_limit_rps,
                "min_knee_rad": problem.min_knee_rad,
                "min_normal_force_n": problem.min_normal_force_n,
                "slip_distance_m": problem.slip_distance_m,
            },
        },
    )
