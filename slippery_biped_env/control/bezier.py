"""Bezier polynomials, the desired outputs of the HZD virtual constraints.

``b(s) = sum_k alpha_k C(M, k) s^k (1 - s)^(M - k)`` for k = 0..M, one row of ``alpha`` per output
(the paper: M = 4, alpha in R^(4x5)). Endpoint identities make them the natural parameterisation
for gaits: ``b(0) = alpha_0``, ``b(1) = alpha_M``, ``b'(0) = M (alpha_1 - alpha_0)``,
``b'(1) = M (alpha_M - alpha_(M-1))``, so impact invariance becomes linear in alpha.

The functions accept numpy arrays or CasADi expressions alike (they use only arithmetic), so the
controller, the simulator and the gait optimiser evaluate the very same polynomial.
"""

from __future__ import annotations

from math import comb
from typing import Any

import numpy as np

__all__ = ["alpha_matrix", "bezier", "bezier_derivative", "bezier_second_derivative"]


def _rows(alpha: Any) -> tuple[int, int]:
    rows, columns = alpha.shape
    if columns < 2:
        raise ValueError(f"a Bezier polynomial needs at least 2 coefficients, got {columns}")
    return rows, columns - 1


def _combine(coefficients: Any, s: Any, degree: int) -> Any:
    """sum_k c_k C(d, k) s^k (1 - s)^(d - k) over the columns of ``coefficients`` (d = degree)."""
    total = 0
    for k in range(degree + 1):
        total = total + coefficients[:, k] * (comb(degree, k) * s**k * (1 - s) ** (degree - k))
    return total


def bezier(alpha: Any, s: Any) -> Any:
    """b(s): one value per row of ``alpha``."""
    _, degree = _rows(alpha)
    return _combine(alpha, s, degree)


def bezier_derivative(alpha: Any, s: Any) -> Any:
    """db/ds: the degree-(M-1) polynomial with coefficients M (alpha_(k+1) - alpha_k)."""
    _, degree = _rows(alpha)
    if degree == 0:
        return 0 * alpha[:, 0]
    differences = degree * (alpha[:, 1:] - alpha[:, :-1])
    return _combine(differences, s, degree - 1)


def bezier_second_derivative(alpha: Any, s: Any) -> Any:
    """d^2b/ds^2."""
    _, degree = _rows(alpha)
    if degree < 2:
        return 0 * alpha[:, 0]
    first = degree * (alpha[:, 1:] - alpha[:, :-1])
    second = (degree - 1) * (first[:, 1:] - first[:, :-1])
    return _combine(second, s, degree - 2)


def alpha_matrix(vector: Any, outputs: int) -> Any:
    """Reshape a flat parameter vector (row-major: output by output) into ``outputs`` rows."""
    if isinstance(vector, np.ndarray):
        return vector.reshape(outputs, -1)
    columns = vector.shape[0] // outputs
    return vector.reshape((columns, outputs)).T
