"""Contact mechanics of the stance foot: the domain dynamics and the impact laws (SPEC section 2).

This is the one place where the paper's contact equations are written, in their corrected form.
With the stance foot on the ground, ``D qdd + H = B u + J_x^T lambda_x + J_z^T lambda_z``, and

* stick (``J qdd + Jdot qd = 0`` with ``J = [J_x; J_z]``):
  ``lambda = (J D^-1 J^T)^-1 (J D^-1 (H - B u) - Jdot qd)``;
* slip with direction ``sigma = sgn(J_x qd)`` (``J_z qdd + Jdot_z qd = 0`` and
  ``lambda_x = -sigma mu lambda_z``), with ``Jt = J_z - sigma mu J_x``:
  ``lambda_z = (J_z D^-1 Jt^T)^-1 (J_z D^-1 (H - B u) - Jdot_z qd)``. The scalar
  ``J_z D^-1 Jt^T`` is the Painleve quantity: where it is not positive the slip problem is
  inconsistent or indeterminate;
* flight: no contact force.

Each is affine in the torque u, and is returned in that form, ``qdd = f + G u`` and
``lambda = lambda_0 + Lambda_u u``, because the IO-linearising controller and the gait optimiser
need exactly that split. The impact laws (perfectly inelastic, sticking or slipping) are here too.
Every function takes CasADi ``SX`` (for compiled simulation and optimisation) or ``DM`` (numbers).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeVar

import casadi as ca

from slippery_biped_env.hybrid.domains import Domain

__all__ = [
    "AffineDomainDynamics",
    "Impact",
    "domain_dynamics",
    "slipping_impact",
    "sticking_impact",
]

Matrix = TypeVar("Matrix", ca.SX, ca.DM)


def solve_spd(mass_matrix: Matrix, rhs: Matrix) -> Matrix:
    """D^-1 rhs through a Cholesky factorisation (D is symmetric positive definite)."""
    upper = ca.chol(mass_matrix)  # D = R^T R
    return ca.solve(upper, ca.solve(upper.T, rhs))


@dataclass(frozen=True)
class AffineDomainDynamics:
    """The dynamics of one contact domain, affine in the actuator torques u (MuJoCo order).

    ``qdd = drift + input_matrix @ u`` and ``(lambda_x, lambda_z) = force_drift + force_input @ u``.
    ``painleve`` is ``J_z D^-1 Jt^T`` in slip (must stay positive) and 1 elsewhere.
    """

    drift: ca.SX
    input_matrix: ca.SX
    force_drift: ca.SX
    force_input: ca.SX
    painleve: ca.SX

    def acceleration(self, torque: ca.SX) -> ca.SX:
        return self.drift + self.input_matrix @ torque

    def contact_force(self, torque: ca.SX) -> ca.SX:
        return self.force_drift + self.force_input @ torque


def domain_dynamics(
    mass_matrix: ca.SX,
    bias: ca.SX,
    actuation: ca.SX | ca.DM,
    jacobian: ca.SX,
    jacobian_dot_qd: ca.SX,
    domain: Domain,
    mu: ca.SX | float,
    slip_direction: ca.SX | int | None = None,
) -> AffineDomainDynamics:
    """Affine dynamics of ``domain`` for a stance foot with Jacobian rows (J_x, J_z).

    ``slip_direction`` overrides the domain's sigma (it may be a symbol, so that one compiled
    function serves both slip directions).
    """
    m = actuation.shape[1]
    if domain is Domain.FLIGHT:
        solved = solve_spd(mass_matrix, ca.horzcat(actuation, -bias))
        return AffineDomainDynamics(
            drift=solved[:, m],
            input_matrix=solved[:, :m],
            force_drift=ca.SX.zeros(2),
            force_input=ca.SX.zeros(2, m),
            painleve=ca.SX(1),
        )
    if domain is Domain.STICK:
        solved = solve_spd(mass_matrix, ca.horzcat(actuation, -bias, jacobian.T))
        inv_b, inv_h, inv_jt = solved[:, :m], solved[:, m], solved[:, m + 1 :]
        delassus = jacobian @ inv_jt  # J D^-1 J^T, 2x2, positive definite
        force_input = -ca.solve(delassus, jacobian @ inv_b)
        force_drift = -ca.solve(delassus, jacobian @ inv_h + jacobian_dot_qd)
        return AffineDomainDynamics(
            drift=inv_h + inv_jt @ force_drift,
            input_matrix=inv_b + inv_jt @ force_input,
            force_drift=force_drift,
            force_input=force_input,
            painleve=ca.SX(1),
        )
    sigma = domain.slip_direction if slip_direction is None else slip_direction
    jac_x, jac_z = jacobian[0, :], jacobian[1, :]
    friction_jacobian = jac_z - sigma * mu * jac_x  # Jt
    solved = solve_spd(mass_matrix, ca.horzcat(actuation, -bias, friction_jacobian.T))
    inv_b, inv_h, inv_jt = solved[:, :m], solved[:, m], solved[:, m + 1]
    painleve = jac_z @ inv_jt  # J_z D^-1 Jt^T
    normal_input = -(jac_z @ inv_b) / painleve
    normal_drift = -(jac_z @ inv_h + jacobian_dot_qd[1]) / painleve
    direction = ca.vertcat(-sigma * mu, 1)  # (lambda_x, lambda_z) per unit lambda_z
    return AffineDomainDynamics(
        drift=inv_h + inv_jt * normal_drift,
        input_matrix=inv_b + inv_jt @ normal_input,
        force_drift=direction * normal_drift,
        force_input=direction @ normal_input,
        painleve=painleve,
    )


@dataclass(frozen=True)
class Impact:
    """Outcome of an impact law: the impulse (Lambda_x, Lambda_z) and the post-impact velocity."""

    impulse: ca.DM | ca.SX
    qd_plus: ca.DM | ca.SX
    painleve: ca.DM | ca.SX  # J_z D^-1 Jt^T for a slipping impact, 1 for a sticking one


def sticking_impact(mass_matrix: Matrix, jacobian: Matrix, qd_minus: Matrix) -> Impact:
    """Perfectly inelastic, sticking: the impacting foot's velocity becomes zero.

    ``Lambda = -(J D^-1 J^T)^-1 J qd-`` and ``qd+ = qd- + D^-1 J^T Lambda``; admissible when
    ``|Lambda_x| <= mu Lambda_z``.
    """
    inv_jt = solve_spd(mass_matrix, jacobian.T)
    impulse = -ca.solve(jacobian @ inv_jt, jacobian @ qd_minus)
    return Impact(impulse=impulse, qd_plus=qd_minus + inv_jt @ impulse, painleve=ca.DM(1))


def slipping_impact(
    mass_matrix: Matrix, jacobian: Matrix, qd_minus: Matrix, mu: float, slip_direction: int
) -> Impact:
    """Inelastic in the normal direction, sliding with post-impact slip direction sigma.

    ``Jt = J_z - sigma mu J_x``, ``Lambda_z = -(J_z D^-1 Jt^T)^-1 J_z qd-``,
    ``qd+ = qd- + D^-1 Jt^T Lambda_z`` and ``Lambda_x = -sigma mu Lambda_z``; consistent only if
    ``sgn(J_x qd+) = sigma`` and ``Lambda_z >= 0``.
    """
    jac_x, jac_z = jacobian[0, :], jacobian[1, :]
    friction_jacobian = jac_z - slip_direction * mu * jac_x
    inv_jt = solve_spd(mass_matrix, friction_jacobian.T)
    painleve = jac_z @ inv_jt
    normal = -(jac_z @ qd_minus) / painleve
    impulse = ca.vertcat(-slip_direction * mu * normal, normal)
    return Impact(impulse=impulse, qd_plus=qd_minus + inv_jt * normal, painleve=painleve)
