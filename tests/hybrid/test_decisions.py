"""The contact-mode decision as a pure function, on contact problems written down by hand."""

from __future__ import annotations

import numpy as np

from slippery_biped_env.hybrid import FootMode
from slippery_biped_env.hybrid.decisions import ContactOutcome, Verdict, choose_contact_modes

S, F = FootMode.SLIP_FORWARD, FootMode.FLIGHT


def _linear_problem(a_free, matrix, torque_by_stance_mode=None):
    """Both feet sliding forward: normal accelerations a = a_free + M lambda_z (the normal LCP of
    two slipping contacts). ``torque_by_stance_mode`` gives each candidate a torque, as a
    controller that depends on the assumed mode would; a_free is then shifted by it."""

    def solve(modes):
        active = [mode is not F for mode in modes]
        shift = np.zeros(2)
        torque = None
        if torque_by_stance_mode is not None:
            torque = np.array(torque_by_stance_mode[modes[0]], dtype=float)
            shift = np.array([torque[0], 0.0])  # the torque moves the stance foot's a_free
        free = np.asarray(a_free, dtype=float) + shift
        lam = np.zeros(2)
        idx = [i for i in range(2) if active[i]]
        if idx:
            sub = np.asarray(matrix)[np.ix_(idx, idx)]
            lam[idx] = np.linalg.solve(sub, -free[idx])
        accel = free + np.asarray(matrix) @ lam
        forces = np.array([[-0.1 * lam[0], lam[0]], [-0.1 * lam[1], lam[1]]])
        accelerations = np.array([[1.0, accel[0]], [1.0, accel[1]]])
        painleve = float(np.linalg.det(np.asarray(matrix)[np.ix_(idx, idx)])) if idx else 1.0
        return ContactOutcome(modes, forces, accelerations, painleve, torque)

    return solve


MATRIX = [[0.0955, 0.0443], [0.0397, 0.0487]]  # a P-matrix, measured at a double slide


def test_a_p_matrix_problem_has_its_unique_solution():
    decision = choose_contact_modes(
        _linear_problem([-14.0, -8.8], MATRIX), (True, True), (0.2, 0.1), (0.1, 0.1)
    )
    assert decision == (S, S)


def test_mode_dependent_torques_can_leave_no_mode_consistent_and_the_detail_says_why():
    """The stance foot's load in the double slide vanishes for a_free_1 > M12 a_free_2 / M22
    (-8.19 here) and it presses into the ground, lifted, for a_free_1 < -8.19: one torque
    falls on one side, and exactly one mode is consistent (a P-matrix LCP). A torque that is
    -7.79 when the foot is assumed down and -8.29 when assumed lifted falls on both."""
    torques = {S: [0.4, 0.0], F: [-0.1, 0.0]}
    decision = choose_contact_modes(
        _linear_problem([-8.19, -9.0], MATRIX, torques), (True, True), (0.2, 0.1), (0.1, 0.1)
    )
    assert isinstance(decision, Verdict) and decision.reason == "contact_inconsistent"
    assert "torque differs between the candidate modes" in decision.detail
    same = {S: [0.4, 0.0], F: [0.4, 0.0]}
    decision = choose_contact_modes(
        _linear_problem([-8.19, -9.0], MATRIX, same), (True, True), (0.2, 0.1), (0.1, 0.1)
    )
    assert decision == (F, S)  # one torque, one LCP: the stance foot lifts
