"""The simulator's public records: what it observes at a state, and its full restorable state."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slippery_biped_env.hybrid.domains import Domain, FootModes
from slippery_biped_env.hybrid.events import Event, Fault
from slippery_biped_env.hybrid.terrain import FrictionField

__all__ = ["Observation", "SimulationFault", "SimulatorState"]


class SimulationFault(RuntimeError):
    """Raised when advancing a simulation that a fault has already ended."""


@dataclass(slots=True)
class Observation:
    """Quantities at the current state (torques in stance order, after saturation). A record
    made several times per event: slotted, not frozen, which makes it four times as quick to
    build (its arrays were never frozen)."""

    torque: np.ndarray  # N m, applied (controller + held input, saturated)
    reference_torque: np.ndarray  # N m, the controller alone, saturated
    contact_forces: np.ndarray  # (2, 2): (lambda_x, lambda_z) of the stance foot, the other, N
    guards: np.ndarray
    qdd: np.ndarray  # MuJoCo dof order
    feet_acceleration: np.ndarray  # (2, 2): (x, z) of each foot, J qdd + Jdot qd, m/s^2

    @property
    def contact_force(self) -> np.ndarray:
        """(lambda_x, lambda_z) at the stance foot, N."""
        return self.contact_forces[0]


@dataclass(frozen=True)
class SimulatorState:
    """Everything that determines the rest of a simulation (like MuJoCo's ``mj_getState``).

    Restoring it with :meth:`HybridSimulator.set_state` continues bit for bit as the original
    would have. Plain numbers, arrays and the simulator's own records: it pickles.
    """

    state: np.ndarray  # (q, qd, running integrals)
    time: float
    step_size: float  # the adaptive step the next call starts from
    held: np.ndarray  # the input held now, stance order (N m)
    reference_sample: np.ndarray  # a sampled controller's last torque, stance order (N m)
    held_per_motor: np.ndarray  # a sampled controller's held input, per motor (N m)
    next_sample_s: float  # when a sampled controller samples next (s; inf if continuous)
    stance_leg: str
    domain: Domain
    modes: FootModes
    mu_feet: np.ndarray
    boundaries: np.ndarray
    guards: np.ndarray
    impact_loss: float
    friction: FrictionField
    parameters: np.ndarray
    events: tuple[Event, ...]
    recent_events: tuple[tuple[float, str], ...]
    fault: Fault | None
    separating: frozenset[int]
    stalled: int
    last_handled_time: float
    is_reset: bool
