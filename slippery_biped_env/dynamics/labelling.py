"""Stance / non-stance labelling of the generalised coordinates, and the leg swap at impact.

The simulator keeps the physical state in MuJoCo's dof order (left leg, then right leg), which is
what rendering and the MuJoCo backend need. Controllers and gaits speak the paper's language
instead: ``q = (p_x, p_z, phi, q_sk, q_sh, q_nsh, q_nsk)``, the base first, then the stance leg from
the foot up, then the non-stance leg from the hip down. A :class:`StanceLabelling` is the
permutation between the two for one choice of stance leg; after an impact the legs swap roles, and
:meth:`StanceLabelling.relabel` maps stance-ordered coordinates of one step to the next.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from slippery_biped_env.dynamics.planar_tree import ModelError, PlanarTree

__all__ = ["StanceLabelling", "stance_labellings"]


@dataclass(frozen=True)
class StanceLabelling:
    """Index maps between MuJoCo order and stance order for one stance leg.

    ``q_stance = q_mujoco[dof_order]`` and ``u_stance = u_mujoco[actuator_order]``; the inverse maps
    scatter back: ``q_mujoco[dof_order] = q_stance``.
    """

    stance_leg: str
    swing_leg: str
    dof_order: np.ndarray
    actuator_order: np.ndarray

    @property
    def n_base(self) -> int:
        """Number of floating-base coordinates, which lead the stance order."""
        return len(self.dof_order) - len(self.actuator_order)

    @property
    def actuated_dofs(self) -> np.ndarray:
        """MuJoCo indices of the actuated joints in stance order (sk, sh, nsh, nsk)."""
        return self.dof_order[self.n_base :]

    def to_stance(self, vector_mujoco: np.ndarray) -> np.ndarray:
        """Generalised coordinates (or velocities) in stance order."""
        return np.asarray(vector_mujoco)[..., self.dof_order]

    def to_mujoco(self, vector_stance: np.ndarray) -> np.ndarray:
        """Generalised coordinates back in MuJoCo's dof order."""
        vector_stance = np.asarray(vector_stance)
        out = np.empty_like(vector_stance)
        out[..., self.dof_order] = vector_stance
        return out

    def torques_to_mujoco(self, torque_stance: np.ndarray) -> np.ndarray:
        """Actuator torques in stance order (sk, sh, nsh, nsk) to MuJoCo's actuator order (the
        last axis, of a stack too)."""
        torque_stance = np.asarray(torque_stance)
        if torque_stance.ndim == 1:  # (every period: a plain index costs a sixth of the general)
            return torque_stance[self._actuator_inverse]
        return torque_stance[..., self._actuator_inverse]

    @cached_property
    def _actuator_inverse(self) -> np.ndarray:
        """The stance-order index of each MuJoCo actuator (``actuator_order``'s inverse): one
        gather instead of a scatter into a new array, at every control period."""
        return np.argsort(self.actuator_order)

    def permutation_matrix(self) -> np.ndarray:
        """P with ``q_stance = P q_mujoco`` (so ``D_stance = P D P^T``)."""
        n = len(self.dof_order)
        return np.eye(n)[self.dof_order]

    def relabel(self, vector_stance: np.ndarray, other: StanceLabelling) -> np.ndarray:
        """Stance-ordered coordinates under this labelling, re-expressed under ``other``."""
        return other.to_stance(self.to_mujoco(vector_stance))


def stance_labellings(tree: PlanarTree) -> dict[str, StanceLabelling]:
    """One labelling per stance leg, keyed by the stance leg's name."""
    out = {}
    for stance, swing in (tree.legs, tree.legs[::-1]):
        dofs = [*tree.base_dofs, *stance.dofs[::-1], *swing.dofs]
        actuators = [*stance.actuators[::-1], *swing.actuators]
        if sorted(dofs) != list(range(tree.nv)):
            raise ModelError("every dof must belong to the base or to exactly one leg")
        if sorted(actuators) != list(range(len(actuators))):
            raise ModelError(
                "each leg joint needs exactly one actuator, and nothing else may have one"
            )
        out[stance.name] = StanceLabelling(
            stance_leg=stance.name,
            swing_leg=swing.name,
            dof_order=np.array(dofs, dtype=np.intp),
            actuator_order=np.array(actuators, dtype=np.intp),
        )
    return out
