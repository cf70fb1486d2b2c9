"""The symbolic dynamics agree with MuJoCo's own computations at random states.

MuJoCo is the independent reference: ``mj_fullM`` for the mass matrix (armature included),
``qfrc_bias`` for Coriolis + gravity, ``mj_jacSite`` / ``mj_jacDot`` / ``site_xpos`` for the feet,
``subtree_com`` for the centre of mass and ``mj_energyPos`` / ``mj_energyVel`` for the energies.
Every test runs on AMBER-3M and on RABBIT, a second robot written with other conventions.
"""

from __future__ import annotations

import casadi as ca
import mujoco
import numpy as np
import pytest

from slippery_biped_env.dynamics import BipedDynamics
from tests.conftest import random_states

N_STATES = 100
RTOL = 1e-9


def _mujoco_at(biped: BipedDynamics, q: np.ndarray, qd: np.ndarray) -> mujoco.MjData:
    data = mujoco.MjData(biped.mjmodel)
    data.qpos[:] = q
    data.qvel[:] = qd
    biped.mjmodel.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    mujoco.mj_forward(biped.mjmodel, data)
    return data


def _close(actual: np.ndarray, expected: np.ndarray) -> None:
    """Relative agreement to RTOL, measured against the size of the reference quantity."""
    scale = max(1.0, float(np.max(np.abs(expected))))
    np.testing.assert_allclose(actual, expected, rtol=RTOL, atol=RTOL * scale)


@pytest.fixture(scope="module")
def states(biped: BipedDynamics) -> list[tuple[np.ndarray, np.ndarray]]:
    return random_states(biped.n, N_STATES, seed=20170924)


def test_mass_matrix_matches_mj_fullM(biped, states):
    full = np.zeros((biped.n, biped.n))
    for q, qd in states:
        data = _mujoco_at(biped, q, qd)
        mujoco.mj_fullM(biped.mjmodel, data, full)
        _close(biped.evaluate(q, qd).mass_matrix, full)


def test_bias_matches_qfrc_bias(biped, states):
    for q, qd in states:
        data = _mujoco_at(biped, q, qd)
        _close(biped.evaluate(q, qd).bias, data.qfrc_bias)


def test_bias_equals_the_lagrange_form(biped, states):
    """H is built as sum_i m_i J_i^T (Jdot_i qd - g) + I_i J_ti^T Jdot_ti qd (the symbolic
    module's docstring); Lagrange's equations give it from D and the potential energy alone."""
    sym = biped.symbolic
    kinetic = 0.5 * ca.dot(sym.qd, sym.D @ sym.qd)
    lagrange = (
        ca.jacobian(sym.D @ sym.qd, sym.q) @ sym.qd
        - ca.gradient(kinetic, sym.q)
        + ca.gradient(sym.potential_energy, sym.q)
    )
    both = ca.Function("both", [sym.q, sym.qd], [sym.H, lagrange])
    for q, qd in states:
        built, expected = (np.array(value).ravel() for value in both(q, qd))
        _close(built, expected)


def test_feet_match_site_kinematics(biped, states):
    model = biped.mjmodel
    jac_lin, jac_rot = np.zeros((3, biped.n)), np.zeros((3, biped.n))
    for q, qd in states:
        data = _mujoco_at(biped, q, qd)
        terms = biped.evaluate(q, qd)
        for leg in biped.tree.legs:
            site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, leg.site)
            foot = terms.feet[leg.name]
            _close(foot.position, data.site_xpos[site][[0, 2]])
            mujoco.mj_jacSite(model, data, jac_lin, jac_rot, site)
            _close(foot.jacobian, jac_lin[[0, 2]])
            _close(foot.velocity, (jac_lin @ qd)[[0, 2]])
            mujoco.mj_jacDot(
                model, data, jac_lin, jac_rot, data.site_xpos[site], model.site_bodyid[site]
            )
            _close(foot.jacobian_dot_qd, (jac_lin @ qd)[[0, 2]])


def test_centre_of_mass_and_energies(biped, states):
    for q, qd in states:
        data = _mujoco_at(biped, q, qd)
        terms = biped.evaluate(q, qd)
        _close(terms.com, data.subtree_com[0][[0, 2]])
        _close(np.array([terms.potential_energy, terms.kinetic_energy]), data.energy)  # (V, T)


def test_mass_matrix_is_symmetric_positive_definite(biped, states):
    for q, qd in states:
        mass = biped.evaluate(q, qd).mass_matrix
        np.testing.assert_array_equal(mass, mass.T)
        assert np.min(np.linalg.eigvalsh(mass)) > 0.0
