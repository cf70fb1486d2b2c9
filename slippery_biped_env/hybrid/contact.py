"""Contact mechanics of the stance foot: the domain dynamics and the impact laws (paper Section II).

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

* double support (both feet on the ground, :func:`double_support_dynamics`): per foot, a sticking
  foot keeps ``J qdd + Jdot qd = 0`` (both rows), a slipping one ``J_z qdd + Jdot_z qd = 0`` with
  ``lambda_x = -sigma mu lambda_z``; the four forces solve one 4x4 linear system whose determinant
  generalises the Painleve quantity.

Each is affine in the torque u, and is returned in that form, ``qdd = f + G u`` and
``lambda = lambda_0 + Lambda_u u``, because the IO-linearising controller and the gait optimiser
need exactly that split. The impact laws (perfectly inelastic, sticking or slipping) are here too.
Every function takes CasADi ``SX`` (for compiled simulation and optimisation) or ``DM`` (numbers).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any, TypeVar

import casadi as ca
import numpy as np
from numpy.linalg import LinAlgError

from slippery_biped_env.hybrid.domains import Domain

try:  # numpy.linalg's LAPACK kernels themselves, the ones np.linalg.solve and det call
    from numpy.linalg import _umath_linalg
except ImportError:  # (a numpy that moved them: its public functions, the same numbers)
    _umath_linalg = None  # type: ignore[assignment]

__all__ = [
    "AffineDomainDynamics",
    "Impact",
    "contact_impulse",
    "describe_painleve",
    "domain_dynamics",
    "double_support_dynamics",
    "painleve_evidence",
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


def double_support_dynamics(
    mass_matrix: ca.SX,
    bias: ca.SX,
    actuation: ca.SX | ca.DM,
    jacobians: tuple[ca.SX, ca.SX],
    jacobian_dot_qds: tuple[ca.SX, ca.SX],
    mu: ca.SX,
    sticking: ca.SX,
    slip_direction: ca.SX,
    in_contact: ca.SX | None = None,
) -> AffineDomainDynamics:
    """Affine dynamics with both feet on the ground (foot 0 the stance foot, foot 1 the other).

    ``mu``, ``sticking`` and ``slip_direction`` hold one entry per foot: ``sticking[i]`` is 1 for a
    sticking foot and 0 for a slipping one (then ``slip_direction[i]`` = sigma). ``in_contact[i]``
    (default 1) set to 0 takes foot i off the ground (its force rows become ``lambda_i = 0``), so
    one function also solves every candidate mode with one foot in the air, under the same
    controller labelling. With
    ``a = D^-1 (B u - H)``, ``J`` the stacked 4 x n Jacobian and ``W = J D^-1 J^T``, the forces
    ``lambda = (lambda_x0, lambda_z0, lambda_x1, lambda_z1)`` solve ``A lambda = b`` where, per
    foot,
    the normal row is ``W_z lambda = -(J_z a + Jdot_z qd)`` and the tangential row is either the
    same for x (sticking) or ``lambda_x + sigma mu lambda_z = 0`` (slipping). ``painleve`` is
    ``det A``: it reduces to ``J_z D^-1 Jt^T`` when only one foot bears load and is positive for
    two sticking feet (W is positive definite), so it vanishes exactly where the slip problem
    becomes indeterminate.
    """
    m = actuation.shape[1]
    jacobian = ca.vertcat(*jacobians)
    jacobian_dot_qd = ca.vertcat(*jacobian_dot_qds)
    solved = solve_spd(mass_matrix, ca.horzcat(actuation, -bias, jacobian.T))
    inv_b, inv_h, inv_jt = solved[:, :m], solved[:, m], solved[:, m + 1 :]
    delassus = jacobian @ inv_jt  # W = J D^-1 J^T, 4 x 4
    rows, rhs_input, rhs_drift = [], [], []
    for foot in range(2):
        x_row, z_row = 2 * foot, 2 * foot + 1
        stick = sticking[foot]
        contact = 1 if in_contact is None else in_contact[foot]
        tangential, free_x, free_z = ca.SX.zeros(1, 4), ca.SX.zeros(1, 4), ca.SX.zeros(1, 4)
        tangential[x_row] = 1
        tangential[z_row] = slip_direction[foot] * mu[foot]
        free_x[x_row], free_z[z_row] = 1, 1
        x_equation = stick * delassus[x_row, :] + (1 - stick) * tangential
        rows += [
            contact * x_equation + (1 - contact) * free_x,
            contact * delassus[z_row, :] + (1 - contact) * free_z,
        ]
        for row, weight in ((x_row, contact * stick), (z_row, contact)):
            rhs_input.append(-weight * (jacobian[row, :] @ inv_b))
            rhs_drift.append(-weight * (jacobian[row, :] @ inv_h + jacobian_dot_qd[row]))
    matrix = ca.vertcat(*rows)
    force_input = ca.solve(matrix, ca.vertcat(*rhs_input))
    force_drift = ca.solve(matrix, ca.vertcat(*rhs_drift))
    return AffineDomainDynamics(
        drift=inv_h + inv_jt @ force_drift,
        input_matrix=inv_b + inv_jt @ force_input,
        force_drift=force_drift,
        force_input=force_input,
        painleve=ca.det(matrix),
    )


def contact_impulse(
    mass_matrix: np.ndarray, rows: np.ndarray, directions: np.ndarray, qd_minus: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float]:
    """The impulse that zeroes the velocity ``rows @ qd`` when applied along ``directions``.

    The general inelastic impact with any set of contacts (numbers, MuJoCo order): ``rows`` (k x n)
    are the velocities that become zero, ``directions`` (n x k) the generalised directions of the k
    unknown impulse magnitudes ``c``: ``c = -(R D^-1 P)^-1 R qd-`` and ``qd+ = qd- + D^-1 P c``.
    A sticking foot contributes ``R = J``, ``P = J^T`` (:func:`sticking_impact`); a slipping foot
    ``R = J_z``, ``P = Jt^T`` with ``Jt = J_z - sigma mu J_x`` (:func:`slipping_impact`). Returns
    ``(c, qd+, det(R D^-1 P))``; the determinant is the Painleve quantity of the impact.
    """
    inv_p = _solve(mass_matrix, directions)
    matrix = rows @ inv_p
    determinant = _det(matrix)
    if not determinant > 0:  # a singular or sign-reversed impact problem: no unique impulse
        return np.full(rows.shape[0], np.nan), np.full_like(qd_minus, np.nan), determinant
    magnitudes = -_solve(matrix, rows @ qd_minus)
    return magnitudes, qd_minus + inv_p @ magnitudes, determinant


def _solve(matrix: np.ndarray, right: np.ndarray) -> np.ndarray:
    """``np.linalg.solve(matrix, right)`` for float arrays: the same LAPACK call under the same
    error state (a singular matrix raises :class:`LinAlgError`), without the wrapper's checks
    and conversions, which cost three times the solve on systems this small (an impact decision
    solves up to a dozen)."""
    if _umath_linalg is None:
        return np.linalg.solve(matrix, right)
    gufunc = _umath_linalg.solve1 if right.ndim == 1 else _umath_linalg.solve  # (as numpy's)
    with np.errstate(
        call=_raise_singular, invalid="call", over="ignore", divide="ignore", under="ignore"
    ):
        return gufunc(matrix, right, signature="dd->d")


def _det(matrix: np.ndarray) -> float:
    """``np.linalg.det(matrix)`` of a float matrix, without its wrapper (see :func:`_solve`)."""
    if _umath_linalg is None:
        return float(np.linalg.det(matrix))
    return float(_umath_linalg.det(matrix, signature="d->d"))


def _raise_singular(error: str, flag: int) -> None:
    raise LinAlgError("Singular matrix")


def painleve_evidence(
    mass_matrix: np.ndarray, jacobians: list[np.ndarray], mu: list[float]
) -> dict[str, Any]:
    """The Painleve quantities of the slip problem of the feet on the ground, as numbers.

    ``jacobians`` holds the (2 x n) ``[J_x; J_z]`` of each grounded foot (stance foot first) and
    ``mu`` its friction. With every foot slipping in direction ``sigma_j``, the normal forces
    solve ``A lambda_z = b`` with ``A_ij = J_z,i D^-1 (J_z,j - sigma_j mu_j J_x,j)^T``: one foot
    gives the scalar ``J_z D^-1 Jt^T``, two feet a 2 x 2 matrix. Returned (JSON-ready), for the
    slip directions with the smallest ``det A``: ``slip_directions``, ``matrix`` (A),
    ``painleve_quantity`` (its determinant: not positive is a genuine Painleve configuration),
    and per foot ``W = J D^-1 J^T`` as ``(W_xx, W_xz, W_zz)`` with
    ``mu_painleve = W_zz / |W_xz|``, the friction at and above which that foot alone can be
    Painleve (slipping towards the sign that makes ``W_zz - sigma mu W_xz`` vanish).
    """
    inverse = [np.linalg.solve(mass_matrix, jac.T) for jac in jacobians]  # D^-1 J^T per foot
    feet = []
    for jac, inv in zip(jacobians, inverse, strict=True):
        w = jac @ inv
        feet.append(
            {
                "W": [float(w[0, 0]), float(w[0, 1]), float(w[1, 1])],
                "mu_painleve": float(w[1, 1] / abs(w[0, 1])) if w[0, 1] else float("inf"),
            }
        )
    worst: dict[str, Any] | None = None
    for sigmas in itertools.product((1, -1), repeat=len(jacobians)):
        matrix = np.array(
            [
                [
                    float(
                        jacobians[i][1] @ (inverse[j][:, 1] - sigmas[j] * mu[j] * inverse[j][:, 0])
                    )
                    for j in range(len(jacobians))
                ]
                for i in range(len(jacobians))
            ]
        )
        determinant = float(np.linalg.det(matrix))
        if worst is None or determinant < worst["painleve_quantity"]:
            worst = {
                "slip_directions": list(sigmas),
                "matrix": matrix.tolist(),
                "painleve_quantity": determinant,
            }
    assert worst is not None
    return {**worst, "mu": [float(m) for m in mu], "feet": feet}


def describe_painleve(evidence: dict[str, Any]) -> str:
    """One line of :func:`painleve_evidence` for a fault's detail."""
    matrix = np.array(evidence["matrix"])
    name = "J_z D^-1 Jt^T" if matrix.shape == (1, 1) else "det A"
    factors = "; ".join(
        f"foot {i}: W_zz = {foot['W'][2]:.4g}, W_xz = {foot['W'][1]:.4g}, "
        f"mu_P = W_zz/|W_xz| = {foot['mu_painleve']:.4g}"
        for i, foot in enumerate(evidence["feet"])
    )
    entries = ", ".join(f"{v:.4g}" for v in matrix.ravel())
    return (
        f"{name} = {evidence['painleve_quantity']:.4g} at slip directions "
        f"{evidence['slip_directions']} and mu = {evidence['mu']} (A = [{entries}]; {factors})"
    )
