"""Bezier polynomials: derivatives against finite differences, endpoints, CasADi parity."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from slippery_biped_env.control import (
    alpha_matrix,
    bezier,
    bezier_derivative,
    bezier_second_derivative,
)


@pytest.fixture
def alpha() -> np.ndarray:
    return np.random.default_rng(0).normal(size=(4, 5))


@pytest.mark.parametrize("s", [0.0, 0.13, 0.5, 0.77, 1.0, 1.2])
def test_derivatives_match_finite_differences(alpha, s):
    step = 1e-5
    first = (bezier(alpha, s + step) - bezier(alpha, s - step)) / (2 * step)
    second = (bezier(alpha, s + step) - 2 * bezier(alpha, s) + bezier(alpha, s - step)) / step**2
    np.testing.assert_allclose(bezier_derivative(alpha, s), first, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(bezier_second_derivative(alpha, s), second, rtol=1e-4, atol=1e-4)


def test_endpoint_identities(alpha):
    np.testing.assert_allclose(bezier(alpha, 0.0), alpha[:, 0])
    np.testing.assert_allclose(bezier(alpha, 1.0), alpha[:, 4])
    np.testing.assert_allclose(bezier_derivative(alpha, 0.0), 4 * (alpha[:, 1] - alpha[:, 0]))
    np.testing.assert_allclose(bezier_derivative(alpha, 1.0), 4 * (alpha[:, 4] - alpha[:, 3]))


def test_constant_coefficients_give_a_constant(alpha):
    flat = np.repeat(alpha[:, :1], 5, axis=1)
    for s in np.linspace(0, 1, 7):
        np.testing.assert_allclose(bezier(flat, s), alpha[:, 0])
        np.testing.assert_allclose(bezier_derivative(flat, s), 0, atol=1e-12)


def test_casadi_expressions_agree_with_numpy(alpha):
    vector, s = ca.SX.sym("alpha", 20), ca.SX.sym("s")
    matrix = alpha_matrix(vector, 4)
    function = ca.Function("b", [vector, s], [bezier(matrix, s), bezier_derivative(matrix, s)])
    value, slope = function(alpha.ravel(), 0.37)
    np.testing.assert_allclose(np.asarray(value).ravel(), bezier(alpha, 0.37), rtol=1e-14)
    np.testing.assert_allclose(
        np.asarray(slope).ravel(), bezier_derivative(alpha, 0.37), rtol=1e-14
    )
    np.testing.assert_array_equal(alpha_matrix(alpha.ravel(), 4), alpha)


def test_too_few_coefficients_are_rejected():
    with pytest.raises(ValueError, match="at least 2 coefficients"):
        bezier(np.zeros((4, 1)), 0.5)
