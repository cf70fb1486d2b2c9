"""The contact equations against independent solutions of the same physics.

Each domain's closed-form force and acceleration is compared with a direct numpy solve of the
constrained equations (the KKT system), each impact law with the impulse-momentum balance solved
the same way; the Painleve quantity is compared with the rod's closed form (SPEC section 8).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.hybrid import (
    Domain,
    contact,
    domain_dynamics,
    slipping_impact,
    sticking_impact,
)
from slippery_biped_env.hybrid.contact import contact_impulse
from tests.conftest import TEST_MODELS, random_states


def _affine_function(biped: BipedDynamics, domain: Domain) -> ca.Function:
    s = biped.symbolic
    foot = s.feet["left"]
    u = ca.SX.sym("u", s.B.shape[1])
    mu, sigma = ca.SX.sym("mu"), ca.SX.sym("sigma")
    dynamics = domain_dynamics(
        s.D, s.H, ca.DM(s.B), foot.jacobian, foot.jacobian_dot_qd, domain, mu, sigma
    )
    return ca.Function(
        "affine",
        [s.q, s.qd, u, mu, sigma],
        [dynamics.acceleration(u), dynamics.contact_force(u), dynamics.painleve],
    )


@pytest.mark.parametrize("domain", [Domain.STICK, Domain.SLIP_FORWARD, Domain.FLIGHT])
def test_domain_dynamics_solve_the_constrained_equations(biped, domain):
    evaluate = _affine_function(biped, domain)
    rng = np.random.default_rng(1)
    n, m = biped.n, biped.tree.actuation.shape[1]
    for q, qd in random_states(n, 30, seed=2):
        u, mu, sigma = rng.uniform(-40, 40, m), rng.uniform(0.05, 1.5), rng.choice([-1.0, 1.0])
        qdd, force, painleve = (np.asarray(v).ravel() for v in evaluate(q, qd, u, mu, sigma))
        terms = biped.evaluate(q, qd)
        foot = terms.feet["left"]
        mass, rhs = terms.mass_matrix, biped.tree.actuation @ u - terms.bias
        jac_x, jac_z = foot.jacobian
        if domain is Domain.STICK:
            kkt = np.block([[mass, -foot.jacobian.T], [foot.jacobian, np.zeros((2, 2))]])
            solution = np.linalg.solve(kkt, np.concatenate([rhs, -foot.jacobian_dot_qd]))
            expected_qdd, expected_force = solution[:n], solution[n:]
            np.testing.assert_allclose(foot.jacobian @ qdd + foot.jacobian_dot_qd, 0, atol=1e-8)
        elif domain is Domain.FLIGHT:
            expected_qdd, expected_force = np.linalg.solve(mass, rhs), np.zeros(2)
        else:
            friction_jacobian = jac_z - sigma * mu * jac_x
            kkt = np.block(
                [[mass, -friction_jacobian[:, None]], [jac_z[None, :], np.zeros((1, 1))]]
            )
            solution = np.linalg.solve(kkt, np.concatenate([rhs, [-foot.jacobian_dot_qd[1]]]))
            expected_qdd = solution[:n]
            expected_force = np.array([-sigma * mu * solution[n], solution[n]])
            expected_painleve = jac_z @ np.linalg.solve(mass, friction_jacobian)
            np.testing.assert_allclose(painleve, expected_painleve, rtol=1e-9)
            assert force[0] == pytest.approx(-sigma * mu * force[1], rel=1e-12, abs=1e-9)
        scale = max(1.0, np.max(np.abs(expected_qdd)))
        np.testing.assert_allclose(qdd, expected_qdd, rtol=1e-8, atol=1e-8 * scale)
        force_scale = max(1.0, np.max(np.abs(expected_force)))
        np.testing.assert_allclose(force, expected_force, rtol=1e-8, atol=1e-8 * force_scale)


def test_painleve_quantity_of_the_rod_matches_the_closed_form():
    """J_z D^-1 Jt^T = (1 + 3 cos^2 th - 3 sigma mu sin th cos th) / m for the uniform rod."""
    rod = BipedDynamics.from_robot(
        TEST_MODELS / "painleve_rod.xml", foot_sites=("tip", "tail"), leg_names=("tip", "tail")
    )
    evaluate = _affine_function_for(rod, "tip")
    for theta in np.linspace(-1.5, 1.5, 31):
        for mu in (0.0, 0.5, 4 / 3, 2.0):
            for sigma in (1.0, -1.0):
                closed_form = (
                    1 + 3 * np.cos(theta) ** 2 - 3 * sigma * mu * np.sin(theta) * np.cos(theta)
                )
                value = float(evaluate([0.0, 0.0, theta], [0.0, 0.0, 0.0], mu, sigma))
                assert value == pytest.approx(closed_form, abs=1e-12)
    # It can vanish only for mu >= 4/3, first at th = (pi - atan(mu)) / 2 (63.43 deg).
    critical = (np.pi - np.arctan(4 / 3)) / 2
    assert np.degrees(critical) == pytest.approx(63.43, abs=0.01)
    assert float(evaluate([0, 0, critical], [0, 0, 0], 4 / 3, 1.0)) == pytest.approx(0, abs=1e-12)
    angles = np.linspace(0, np.pi / 2, 2001)
    assert min(float(evaluate([0, 0, a], [0, 0, 0], 4 / 3 - 1e-3, 1.0)) for a in angles) > 0
    assert min(float(evaluate([0, 0, a], [0, 0, 0], 4 / 3 + 1e-3, 1.0)) for a in angles) < 0


def _affine_function_for(biped: BipedDynamics, leg: str) -> ca.Function:
    s = biped.symbolic
    foot = s.feet[leg]
    mu, sigma = ca.SX.sym("mu"), ca.SX.sym("sigma")
    dynamics = domain_dynamics(
        s.D, s.H, ca.DM(s.B), foot.jacobian, foot.jacobian_dot_qd, Domain.SLIP_FORWARD, mu, sigma
    )
    return ca.Function("painleve", [s.q, s.qd, mu, sigma], [dynamics.painleve])


def _impact_cases(biped: BipedDynamics, count: int):
    rng = np.random.default_rng(3)
    for q, qd in random_states(biped.n, count, seed=4):
        terms = biped.evaluate(q, qd)
        foot = terms.feet["right"]
        yield terms.mass_matrix, foot.jacobian, qd, rng.uniform(0.05, 1.5)


def test_sticking_impact_stops_the_foot_and_never_adds_energy(biped):
    for mass, jacobian, qd, _ in _impact_cases(biped, 50):
        impact = sticking_impact(ca.DM(mass), ca.DM(jacobian), ca.DM(qd))
        qd_plus = np.asarray(impact.qd_plus).ravel()
        impulse = np.asarray(impact.impulse).ravel()
        np.testing.assert_allclose(jacobian @ qd_plus, 0, atol=1e-10 * max(1, np.abs(qd).max()))
        np.testing.assert_allclose(mass @ (qd_plus - qd), jacobian.T @ impulse, atol=1e-9)
        assert 0.5 * qd_plus @ mass @ qd_plus <= 0.5 * qd @ mass @ qd + 1e-9


def test_slipping_impact_lies_on_the_cone_and_never_adds_energy_when_consistent(biped):
    consistent_cases = 0
    for mass, jacobian, qd, mu in _impact_cases(biped, 100):
        for sigma in (1, -1):
            impact = slipping_impact(ca.DM(mass), ca.DM(jacobian), ca.DM(qd), mu, sigma)
            qd_plus = np.asarray(impact.qd_plus).ravel()
            impulse_x, impulse_z = np.asarray(impact.impulse).ravel()
            assert impulse_x == pytest.approx(-sigma * mu * impulse_z, rel=1e-12, abs=1e-12)
            assert jacobian[1] @ qd_plus == pytest.approx(0, abs=1e-10 * max(1, np.abs(qd).max()))
            np.testing.assert_allclose(
                mass @ (qd_plus - qd), jacobian.T @ [impulse_x, impulse_z], atol=1e-9
            )
            consistent = impulse_z >= 0 and sigma * (jacobian[0] @ qd_plus) > 0
            if consistent and float(impact.painleve) > 0:
                consistent_cases += 1
                assert 0.5 * qd_plus @ mass @ qd_plus <= 0.5 * qd @ mass @ qd + 1e-9
    assert consistent_cases > 20


@pytest.mark.parametrize("kernels", ["numpy.linalg's own", "public functions (fallback)"])
def test_contact_impulse_is_numpys_linear_algebra_bit_for_bit(biped, kernels, monkeypatch):
    """The impulse solves LAPACK through numpy.linalg's own kernels (without its wrapper), or
    through its public functions where a numpy has moved the kernels: the same numbers as
    ``np.linalg.solve`` and ``np.linalg.det`` either way, to the last bit, for sticking and
    slipping feet alike."""
    if kernels.startswith("public"):
        monkeypatch.setattr(contact, "_umath_linalg", None)
    for q, qd in random_states(biped.n, 20, seed=8):
        terms = biped.evaluate(q, qd)
        left, right = terms.feet["left"].jacobian, terms.feet["right"].jacobian
        sliding = right[1] - 0.4 * right[0]  # (a foot slipping forward on mu = 0.4)
        rows, directions = np.vstack([left, right[1]]), np.vstack([left, sliding]).T
        inv_p = np.linalg.solve(terms.mass_matrix, directions)
        matrix = rows @ inv_p
        determinant = float(np.linalg.det(matrix))
        magnitudes, qd_plus, got_determinant = contact_impulse(
            terms.mass_matrix, rows, directions, qd
        )
        assert got_determinant == determinant
        if determinant > 0:
            want = -np.linalg.solve(matrix, rows @ qd)
            np.testing.assert_array_equal(magnitudes, want)
            np.testing.assert_array_equal(qd_plus, qd + inv_p @ want)
        else:
            assert np.isnan(magnitudes).all() and np.isnan(qd_plus).all()


def test_contact_impulse_reports_a_singular_mass_matrix_as_numpy_does():
    with pytest.raises(np.linalg.LinAlgError, match="Singular matrix"):
        contact_impulse(np.zeros((3, 3)), np.eye(3)[:1], np.eye(3)[:, :1], np.ones(3))
