"""Virtual constraints: the phase variable tau(q) and the outputs y = y_a(q) - b(alpha, tau(q)).

The actuated outputs are the four joint angles in stance order, ``y_a = (q_sk, q_sh, q_nsh,
q_nsk)``. The phase variable is the hip's horizontal position relative to the stance foot,
normalised over the step: ``tau = (p(q) - p0) / (p1 - p0)``. As on the robot (paper Section
IV.A) the default ``p`` is that relative position *linearised* about the upright posture, a linear
function of the joint and pitch angles only, so a slipping foot cannot corrupt the phase; the exact
relative position is the other option.

One definition serves every user: the controllers differentiate it inside the simulator's
compiled integrator, the gait optimiser imposes it on the collocated orbit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from slippery_biped_env.control.bezier import bezier
from slippery_biped_env.dynamics import StanceLabelling, SymbolicDynamics

__all__ = ["PHASES", "OutputTerms", "VirtualConstraints", "phase_fraction", "phase_position"]

#: Definitions of the phase variable's position p(q).
PHASES = ("linear", "exact")


def phase_position(dynamics: SymbolicDynamics, labelling: StanceLabelling, phase: str) -> ca.SX:
    """p(q): horizontal hip position relative to the stance foot, m (exact or linearised)."""
    if phase not in PHASES:
        raise ValueError(f"unknown phase variable {phase!r}: choose one of {PHASES}")
    foot = dynamics.feet[labelling.stance_leg]
    exact = foot.hip_position[0] - foot.position[0]
    if phase == "exact":
        return exact
    # First-order Taylor expansion about q = 0 (upright, legs straight down): p(0) = 0 there and
    # the translation coordinates drop out, leaving a weighted sum of angles.
    gradient = ca.Function("phase_gradient", [dynamics.q], [ca.jacobian(exact, dynamics.q)])
    weights = np.asarray(gradient(np.zeros(dynamics.n))).ravel()
    offset = float(ca.Function("phase_offset", [dynamics.q], [exact])(np.zeros(dynamics.n)))
    return offset + ca.dot(ca.DM(weights), dynamics.q)


def phase_fraction(position: Any, p0: Any, p1: Any) -> Any:
    """tau = (p - p0) / (p1 - p0): 0 at the start of the step, 1 at its end."""
    return (position - p0) / (p1 - p0)


@dataclass(frozen=True)
class OutputTerms:
    """y, its Jacobian and the velocity-product term of its second derivative.

    ``y_dot = jacobian @ qd`` and ``y_ddot = jacobian @ qdd + jacobian_dot_qd`` with ``jacobian``
    (outputs x n) in MuJoCo dof order; ``tau`` is the phase.
    """

    y: ca.SX
    jacobian: ca.SX
    jacobian_dot_qd: ca.SX
    tau: ca.SX


class VirtualConstraints:
    """The outputs of one stance labelling, as expressions of the dynamics' (q, qd) symbols."""

    def __init__(
        self, dynamics: SymbolicDynamics, labelling: StanceLabelling, phase: str = "linear"
    ):
        self.dynamics = dynamics
        self.labelling = labelling
        self.phase = phase
        self.position = phase_position(dynamics, labelling, phase)
        self.actuated = dynamics.q[labelling.actuated_dofs]

    @property
    def n_outputs(self) -> int:
        return int(self.actuated.shape[0])

    def outputs(self, alpha: ca.SX, p0: ca.SX, p1: ca.SX) -> OutputTerms:
        """Terms of ``y = y_a(q) - b(alpha, tau(q))`` for gait parameters (alpha, p0, p1)."""
        q, qd = self.dynamics.q, self.dynamics.qd
        tau = phase_fraction(self.position, p0, p1)
        y = self.actuated - bezier(alpha, tau)
        jacobian = ca.jacobian(y, q)
        jacobian_dot_qd = ca.jacobian(jacobian @ qd, q) @ qd
        return OutputTerms(y=y, jacobian=jacobian, jacobian_dot_qd=jacobian_dot_qd, tau=tau)
