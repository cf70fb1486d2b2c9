"""Physics checks of the symbolic model that do not lean on MuJoCo, and the leg labelling."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from slippery_biped_env.dynamics import BipedDynamics


def _free_flight(biped: BipedDynamics):
    """Passive, contact-free motion: D(q) qdd + H(q, qd) = 0."""

    def rhs(_t: float, state: np.ndarray) -> np.ndarray:
        q, qd = state[: biped.n], state[biped.n :]
        terms = biped.evaluate(q, qd)
        return np.concatenate([qd, np.linalg.solve(terms.mass_matrix, -terms.bias)])

    return rhs


def _energy(biped: BipedDynamics, state: np.ndarray) -> float:
    terms = biped.evaluate(state[: biped.n], state[biped.n :])
    return terms.kinetic_energy + terms.potential_energy


def test_free_flight_conserves_energy(biped):
    """H is derived from the Lagrangian: any error in it would show up as energy drift."""
    rng = np.random.default_rng(7)
    start = np.concatenate([rng.uniform(-1.0, 1.0, biped.n), rng.normal(0.0, 2.0, biped.n)])
    solution = solve_ivp(
        _free_flight(biped), (0.0, 1.0), start, method="DOP853", rtol=1e-12, atol=1e-12
    )
    assert solution.success
    energies = np.array([_energy(biped, state) for state in solution.y.T])
    kinetic_scale = biped.evaluate(start[: biped.n], start[biped.n :]).kinetic_energy
    drift = np.max(np.abs(energies - energies[0])) / max(abs(energies[0]), kinetic_scale)
    assert drift < 1e-8


def test_free_flight_centre_of_mass_falls_ballistically(biped):
    """With no contact the centre of mass accelerates at exactly g, whatever the joints do."""
    rng = np.random.default_rng(8)
    q, qd = rng.uniform(-1.0, 1.0, biped.n), rng.normal(0.0, 2.0, biped.n)
    terms = biped.evaluate(q, qd)
    qdd = np.linalg.solve(terms.mass_matrix, -terms.bias)
    eps = 1e-6
    com = [
        biped.evaluate(q + s * eps * qd + 0.5 * (s * eps) ** 2 * qdd, qd).com for s in (-1, 0, 1)
    ]
    com_acceleration = (com[0] - 2 * com[1] + com[2]) / eps**2
    np.testing.assert_allclose(com_acceleration, biped.tree.gravity, atol=1e-3)


def test_relabelling_is_an_involution(biped):
    rng = np.random.default_rng(9)
    first, second = (biped.labellings[leg] for leg in biped.leg_names)
    for _ in range(20):
        q_stance = rng.normal(size=biped.n)
        swapped = first.relabel(q_stance, second)
        assert not np.array_equal(swapped, q_stance)
        np.testing.assert_array_equal(second.relabel(swapped, first), q_stance)


def test_stance_order_is_base_then_stance_leg_up_then_swing_leg_down(amber):
    left = amber.labellings["left"]
    names = [amber.tree.dof_names[i] for i in left.dof_order]
    assert names == [
        "root_x",
        "root_z",
        "torso_pitch",
        "left_knee",
        "left_hip",
        "right_hip",
        "right_knee",
    ]
    actuators = [amber.tree.actuator_names[i] for i in left.actuator_order]
    assert actuators == ["left_knee", "left_hip", "right_hip", "right_knee"]
    q = np.arange(7.0)
    np.testing.assert_array_equal(left.to_mujoco(left.to_stance(q)), q)
    np.testing.assert_array_equal(left.permutation_matrix() @ q, left.to_stance(q))


def test_amber_is_left_right_symmetric_in_stance_coordinates(amber):
    """Mirror-image states (legs swapped) have identical dynamics in stance order."""
    rng = np.random.default_rng(10)
    left, right = amber.labellings["left"], amber.labellings["right"]
    for _ in range(20):
        q_stance, qd_stance = rng.normal(size=7), rng.normal(size=7)
        terms = [
            amber.evaluate(lab.to_mujoco(q_stance), lab.to_mujoco(qd_stance))
            for lab in (left, right)
        ]
        permutations = [lab.permutation_matrix() for lab in (left, right)]
        mass = [p @ t.mass_matrix @ p.T for p, t in zip(permutations, terms, strict=True)]
        bias = [p @ t.bias for p, t in zip(permutations, terms, strict=True)]
        np.testing.assert_allclose(mass[0], mass[1], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(bias[0], bias[1], rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(
            terms[0].feet["left"].position, terms[1].feet["right"].position, atol=1e-12
        )


@pytest.mark.parametrize("compile", [True, False])
def test_compiled_and_virtual_machine_agree(compile):
    compiled = BipedDynamics.from_robot("amber3m", compile=compile)
    reference = compiled.symbolic.functions
    rng = np.random.default_rng(11)
    q, qd = rng.normal(size=7), rng.normal(size=7)
    terms = compiled.evaluate(q, qd)
    np.testing.assert_allclose(terms.mass_matrix, reference["mass_matrix"](q).full(), rtol=1e-13)
    np.testing.assert_allclose(terms.bias, reference["bias"](q, qd).full().ravel(), rtol=1e-13)
    position, _, jacobian, _ = reference["right_foot"](q, qd)
    np.testing.assert_allclose(terms.feet["right"].jacobian, jacobian.full(), atol=1e-15)
    np.testing.assert_allclose(terms.feet["right"].position, position.full().ravel(), atol=1e-15)


def test_evaluate_gives_each_term_of_the_model_in_its_own_shape(amber):
    """The terms come out of one flat compiled output, each matrix row by row, as views: each
    equals its own expression (a transposed or shifted slice would not), has the expression's
    shape, is laid out row by row as numpy's own arrays, and cannot be written."""
    s = amber.symbolic
    expressions = {"mass_matrix": s.D, "bias": s.H, "com": s.com}
    reference = ca.Function("terms", [s.q, s.qd], list(expressions.values()))
    feet = {
        leg: ca.Function(
            leg,
            [s.q, s.qd],
            [
                s.feet[leg].position,
                s.feet[leg].velocity,
                s.feet[leg].jacobian,
                s.feet[leg].jacobian_dot_qd,
            ],
        )
        for leg in amber.leg_names
    }
    energies = ca.Function("energies", [s.q, s.qd], [s.kinetic_energy, s.potential_energy])
    rng = np.random.default_rng(12)
    for _ in range(5):
        q, qd = rng.normal(size=amber.n), rng.normal(size=amber.n)
        terms = amber.evaluate(q, qd)
        got = [terms.mass_matrix, terms.bias, terms.com]
        for leg in amber.leg_names:
            got += list(terms.feet[leg])
        want = [value.full() for value in reference(q, qd)]
        for leg in amber.leg_names:
            want += [value.full() for value in feet[leg](q, qd)]
        for array, expected in zip(got, want, strict=True):
            expected = expected.ravel() if expected.shape[1] == 1 else expected
            assert array.shape == expected.shape
            assert array.flags.c_contiguous and not array.flags.writeable
            np.testing.assert_allclose(array, expected, rtol=1e-13, atol=1e-13)
        kinetic, potential = (float(value) for value in energies(q, qd))
        assert terms.kinetic_energy == pytest.approx(kinetic, rel=1e-13)
        assert terms.potential_energy == pytest.approx(potential, rel=1e-13)


def test_compiled_function_rejects_wrong_shapes(amber):
    with pytest.raises(ValueError, match="does not fit"):
        amber.evaluate(np.zeros(6), np.zeros(7))
    with pytest.raises(TypeError, match="takes 2 inputs"):
        amber._numeric(np.zeros(7))


def test_evaluate_keeps_the_last_state_read_only(biped):
    """The terms of the last state are handed out again for the same state (the event path asks
    several times in a row), unchanged and read-only, and a new state is evaluated afresh."""
    rng = np.random.default_rng(3)
    q, qd = rng.uniform(-1.0, 1.0, biped.n), rng.normal(0.0, 1.0, biped.n)
    first = biped.evaluate(q, qd)
    assert biped.evaluate(q.copy(), qd.copy()) is first
    with pytest.raises(ValueError, match="read-only"):
        first.mass_matrix[0, 0] = 0.0
    other_qd = qd + 0.1
    second = biped.evaluate(q, other_qd)
    assert second is not first
    fresh = BipedDynamics(biped.mjmodel).evaluate(q, other_qd)
    np.testing.assert_array_equal(second.mass_matrix, fresh.mass_matrix)
    assert second.kinetic_energy == fresh.kinetic_energy != first.kinetic_energy


def test_evaluate_takes_inputs_of_another_shape_that_fit_by_the_checked_call(amber):
    """State vectors of the model's shape take the unchecked compiled call; a column of the
    same entries takes the checked one, with the same numbers."""
    rng = np.random.default_rng(4)
    q, qd = rng.uniform(-1.0, 1.0, amber.n), rng.normal(0.0, 1.0, amber.n)
    flat = amber.evaluate(q, qd)
    column = BipedDynamics(amber.mjmodel).evaluate(q[:, None], qd[:, None])
    for got, want in zip(column, flat, strict=True):
        if isinstance(want, dict):
            for leg in want:
                for a, b in zip(got[leg], want[leg], strict=True):
                    np.testing.assert_array_equal(a, b)
        else:
            np.testing.assert_array_equal(got, want)


def test_torque_reordering_is_the_same_for_one_vector_and_for_a_stack(amber):
    labelling = amber.labellings["right"]
    stack = np.arange(12.0).reshape(3, 4)
    reordered = labelling.torques_to_mujoco(stack)
    for row, out in zip(stack, reordered, strict=True):
        np.testing.assert_array_equal(labelling.torques_to_mujoco(row), out)
        np.testing.assert_array_equal(out[labelling.actuator_order], row)
