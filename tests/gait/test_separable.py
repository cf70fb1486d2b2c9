"""The block-assembled derivatives against CasADi's own, on a toy program and on the gait NLP."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from slippery_biped_env.gait import GaitProblem
from slippery_biped_env.gait.separable import SeparableNLP
from slippery_biped_env.gait.transcription import HermiteSimpson

OPTIONS = {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10}}


def toy_program() -> tuple[SeparableNLP, int]:
    """A chained Rosenbrock with a variable that every instance shares, one that appears twice
    in one instance, a linear block (no Hessian) and a cost that touches few variables."""
    nlp = SeparableNLP()
    x = nlp.variable(6, lower=-2.0, upper=2.0)
    shared = nlp.variable()
    a, b, w = ca.SX.sym("a"), ca.SX.sym("b"), ca.SX.sym("w")
    pair = ca.Function("pair", [a, b, w], [ca.vertcat(a**2 + b**2 * w, ca.sin(a * b) + w**2)])
    nlp.subject_to(
        pair,
        [x[None, :-1], x[None, 1:], shared.reshape(1)],
        lower=np.array([[-np.inf], [-1.0]]),
        upper=np.array([[1.5], [1.0]]),
    )
    twice = ca.Function("twice", [a, b], [a * b + a**3])
    nlp.subject_to(twice, [x[None, :1], x[None, :1]], lower=-1.0, upper=1.0)  # x0 * x0 + x0^3
    nlp.subject_to(ca.Function("linear", [a, b], [a - 2 * b]), [x[None, 2:4], x[None, 3:5]], -3, 3)
    rosenbrock = ca.Function("rosenbrock", [a, b], [(1 - a) ** 2 + 100 * (b - a**2) ** 2])
    nlp.minimize(rosenbrock, [x[None, :-1], x[None, 1:]])
    nlp.minimize(ca.Function("pull", [w, a], [(w - 0.5) ** 2 + a * w]), [shared.reshape(1), x[:1]])
    return nlp, 7


def reference_derivatives(solver: ca.Function, size: int):
    """CasADi's own Jacobian, gradient and upper-triangular Hessian of the solver's oracle."""
    x = ca.SX.sym("x", size)
    f, g = solver.oracle()(x, ca.SX(0, 1))
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.shape[0])
    hessian = ca.triu(ca.hessian(lam_f * f + ca.dot(lam_g, g), x)[0])
    return ca.Function(
        "reference", [x, lam_f, lam_g], [ca.jacobian(g, x), ca.gradient(f, x), hessian]
    )


def assert_derivatives_match(nlp: SeparableNLP, size: int, seed: int) -> None:
    solver = nlp.solver("check", OPTIONS)
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, size)
    lam_g = rng.uniform(-1, 1, solver.size1_in("lam_g0"))
    jacobian, gradient, hessian = (
        np.array(ca.densify(v)) for v in reference_derivatives(solver, size)(x, 0.7, lam_g)
    )
    _, ours_jacobian = solver.get_function("nlp_jac_g")(x, [])
    _, ours_gradient = solver.get_function("nlp_grad_f")(x, [])
    ours_hessian = solver.get_function("nlp_hess_l")(x, [], 0.7, lam_g)
    scale = max(1.0, np.abs(hessian).max())
    np.testing.assert_allclose(np.array(ca.densify(ours_jacobian)), jacobian, atol=1e-12)
    np.testing.assert_allclose(np.array(ours_gradient).ravel(), gradient.ravel(), atol=1e-12)
    np.testing.assert_allclose(np.array(ca.densify(ours_hessian)), hessian, atol=1e-12 * scale)
    assert solver.get_function("nlp_hess_l").sparsity_out(0).is_triu()
    assert solver.get_function("nlp_grad_f").sparsity_out(1).is_dense()  # IPOPT reads it dense


def test_toy_derivatives_are_casadis():
    nlp, size = toy_program()
    assert_derivatives_match(nlp, size, seed=0)


def test_toy_optimum_is_the_plain_programs():
    nlp, size = toy_program()
    solver = nlp.solver("toy", OPTIONS)
    bounds = nlp.bounds()
    ours = solver(x0=np.zeros(size), **bounds)
    x = ca.SX.sym("x", size)
    f, g = solver.oracle()(x, ca.SX(0, 1))
    plain = ca.nlpsol("plain", "ipopt", {"x": x, "f": f, "g": g}, OPTIONS)(
        x0=np.zeros(size), **bounds
    )
    assert solver.stats()["success"]
    np.testing.assert_allclose(np.array(ours["x"]), np.array(plain["x"]), atol=1e-8)
    assert float(ours["f"]) == pytest.approx(float(plain["f"]), abs=1e-10)


@pytest.mark.parametrize(
    "problem",
    [GaitProblem.sticky(0.30, intervals=3), GaitProblem.slippery(0.30, intervals=(2, 3))],
    ids=["sticky", "slippery"],
)
def test_gait_program_derivatives_are_casadis(amber, problem):
    """Every block of the collocation NLP (nodes, intervals, slip ends, boundary, cost)."""
    nlp = HermiteSimpson(problem, amber).nlp
    assert_derivatives_match(nlp, nlp.size, seed=1)


def test_bad_blocks_are_refused():
    nlp = SeparableNLP()
    x = nlp.variable(3, 4)
    a = ca.SX.sym("a", 3)
    block = ca.Function("block", [a], [ca.sum1(a**2)])
    with pytest.raises(
        ValueError, match="block's input i0 needs \\(3, 2\\) indices, not \\(2, 2\\)"
    ):
        nlp.subject_to(block, [x[:2, :2]])
    with pytest.raises(ValueError, match="takes 1 arguments, not 2"):
        nlp.subject_to(block, [x, x])
    with pytest.raises(ValueError, match="a block has one output, two has 2"):
        nlp.subject_to(ca.Function("two", [a], [a, a]), [x])
    vector = ca.Function("vector", [a], [a])
    with pytest.raises(ValueError, match="a cost block returns a scalar, vector does not"):
        nlp.minimize(vector, [x])
