"""Switching gaits at a step without a jump in the outputs: one step of reshaped constraints.

Two gaits of one speed start their steps from different post-impact states. Switching the
virtual constraints from one gait to the other would hand the controller an output error
``y = y_a(q) - b_new(tau(q))`` of several degrees at once: under PD a torque step, and on ice a
slide the new gait never planned. As in the post-impact correction of HZD control (Westervelt,
Grizzle et al., *Feedback Control of Dynamic Bipedal Robot Locomotion*, Section 6.5), the first
coefficient of the new Bezier polynomial is reshaped for one step so that the outputs start at
zero where the robot is:

* ``p0 = p(q)``: the step's phase starts here (tau = 0 now);
* ``alpha_0 = y_a(q)``: b(0) is where the joints are.

The rest of the polynomial (``alpha_1 .. alpha_M``, ``p1``) is the new gait's, so the step ends on
the new gait's pre-impact state family, and from the next step on the new gait runs unchanged.
The correction can also match the output rate (``alpha_1``), and was measured worse with it: it
bends the first part of the polynomial after the joints' velocities of the old gait, and after a
switch from the sticky to the ice gait under IO on mu = 0.2, 2 of 8 episodes survived against 8 of
8 with the position alone (and 4 against 6 of 6 walking through a patch of mu = 0.1 under PD).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from slippery_biped_env.control.virtual_constraints import phase_position
from slippery_biped_env.dynamics import BipedDynamics

__all__ = ["GaitBlend"]


class GaitBlend:
    """The one-step blend into a gait after a touchdown, for a robot and a phase variable."""

    def __init__(self, biped: BipedDynamics, phase: str = "linear"):
        sym = biped.symbolic
        self._labellings = biped.labellings
        self._phase: dict[str, ca.Function] = {}
        for leg in biped.leg_names:
            position = phase_position(sym, biped.labellings[leg], phase)
            self._phase[leg] = ca.Function(f"phase_{leg}", [sym.q], [position])

    def __call__(
        self,
        alpha: np.ndarray,
        p0: float,
        p1: float,
        stance_leg: str,
        q: np.ndarray,
    ) -> tuple[np.ndarray, float, float]:
        """(alpha, p0, p1) of the blended step into the gait (alpha, p0, p1), from the
        configuration q (MuJoCo order) with ``stance_leg`` down, early in a step."""
        alpha = np.array(alpha, dtype=float)
        position = float(self._phase[stance_leg](q))
        if not p1 - position > 0.5 * (p1 - p0) > 0:  # (not a step's start: leave it alone)
            return alpha, p0, p1
        alpha[:, 0] = np.asarray(q)[self._labellings[stance_leg].actuated_dofs]
        return alpha, position, p1
