"""The physics-backend interface: the one seam between the walking env (and its task) and physics.

Like dm_control's abstract ``Physics`` or brax's ``backend=`` table, every backend fills the same
small value types, and the env never sees which one ran:

* :meth:`PhysicsBackend.set_ground`: the friction field (a coefficient plus optional patches);
* :meth:`PhysicsBackend.start_at_touchdown`: begin an episode at the instant the swing foot lands;
* :meth:`PhysicsBackend.advance`: one control period with a held (residual) input;
* :meth:`PhysicsBackend.snapshot`: what the env reports about the current state;
* a :class:`PeriodReport` from both of the latter: events, steps, work terms and the termination.

Events stay backend-specific: the report carries them as ``{"time", "edge"}`` records whose edge
names are the backend's own (the hybrid simulator's graph edges, MuJoCo's contact changes).
Backends are named in :data:`BACKENDS` and loaded lazily, so the MuJoCo backend costs nothing to
a user of the exact one.
"""

from __future__ import annotations

import importlib
import warnings
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.hybrid.terrain import FrictionField

__all__ = ["BACKENDS", "PeriodReport", "PhysicsBackend", "Snapshot", "make_backend"]

#: Backend name -> ``module:class``; each class is built as ``cls(biped, controller, **options)``.
BACKENDS = {
    "hybrid": "slippery_biped_env.envs.hybrid_backend:HybridBackend",
    "mujoco": "slippery_biped_env.envs.mujoco_backend:MujocoBackend",
}


@dataclass(slots=True)
class Snapshot:
    """The current state as the env reports it (torques in stance order, forces in N). Made at
    every env step: slotted, not frozen, which makes it four times as quick to build."""

    q: np.ndarray  # MuJoCo dof order, m and rad
    qd: np.ndarray
    qdd: np.ndarray  # the generalised accelerations now (under the torque held now)
    stance_leg: str
    domain: str  # "stick", "slip", "flight" or "double" (both feet on the ground)
    foot_modes: tuple[str, str]  # stance foot, other foot: "stick", "slip" or "flight"
    mu: float  # friction under the stance foot
    contact_forces: np.ndarray  # (2, 2): (lambda_x, lambda_z) of the stance foot, the other
    torque: np.ndarray  # N m, applied (reference + held input, saturated)
    reference_torque: np.ndarray  # N m, the reference controller alone, saturated
    #: Running totals since the start, J and m: motor_work, positive_work, friction_work,
    #: slip_distance, impact_loss (NaN where the backend cannot separate impact losses).
    totals: dict[str, float]


@dataclass
class PeriodReport:
    """What happened over one control period, :meth:`~PhysicsBackend.advance` (or at the start).
    Formerly ``StepReport``: "step" here means a walking step (:attr:`steps`) and nothing else."""

    events: list[dict[str, Any]] = field(default_factory=list)  # {"time": s, "edge": name}
    steps: int = 0  # touchdowns that made the other foot the stance foot
    motor_work: float = 0.0  # J
    positive_work: float = 0.0  # J
    friction_work: float = 0.0  # J dissipated by slip
    slip_distance: float = 0.0  # m
    impact_loss: float = 0.0  # J (NaN where it cannot be separated)
    termination: str | None = None  # a physics fault's reason (FAULT_REASONS), or None
    termination_detail: str | None = None
    #: The impacts, as a robot's encoders see them: (q, qd before, qd after, grounded feet
    #: after by leg); empty for a backend whose contacts are soft (no velocity jumps).
    impacts: list[tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, bool]]] = field(
        default_factory=list
    )
    #: The period's sample at which a grounded foot slid fastest, as the robot's estimator reads
    #: it at the controller's rate: (q, qd, qdd, torque per motor, grounded feet by leg); None if
    #: no foot slid or the backend was not asked to track slides (``track_slides``).
    fastest_slide: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, bool]] | None = (
        None
    )


@runtime_checkable
class PhysicsBackend(Protocol):
    """Walking physics behind ``SlipperyBiped``: the exact hybrid simulator, MuJoCo, ..."""

    biped: BipedDynamics
    #: The reference controller's parameters (its gait and gains); settable between steps.
    controller_parameters: np.ndarray

    @property
    def q(self) -> np.ndarray: ...

    @property
    def qd(self) -> np.ndarray: ...

    @property
    def stance_leg(self) -> str: ...

    def set_ground(self, field: FrictionField) -> None: ...

    def start_at_touchdown(
        self, q: np.ndarray, qd_minus: np.ndarray, stance_leg: str
    ) -> PeriodReport:
        """Begin at the landing of the swing foot of ``stance_leg``'s step (pre-impact state).

        Raises ``ValueError`` if (q, qd_minus) is no touchdown; a start without a consistent
        continuation is reported by ``termination``.
        """
        ...

    def advance(self, duration_s: float, held_input: np.ndarray) -> PeriodReport: ...

    def snapshot(self) -> Snapshot: ...

    def get_state(self) -> dict[str, Any]:
        """Everything the rest of an episode depends on (``NotImplementedError`` if unsupported)."""
        ...

    def set_state(self, state: dict[str, Any]) -> None: ...

    def foot_position(self, leg: str) -> np.ndarray: ...


def make_backend(
    name: str, biped: BipedDynamics, controller: Any, **options: Any
) -> PhysicsBackend:
    """The backend called ``name`` (a key of :data:`BACKENDS`). Each backend module checks its
    class against :class:`PhysicsBackend` for the type checker (a ``type[PhysicsBackend]``
    assignment at its end), since this lookup by name cannot."""
    if name not in BACKENDS:
        raise ValueError(f"physics must be {' or '.join(map(repr, BACKENDS))}, not {name!r}")
    module, cls = BACKENDS[name].split(":")
    return getattr(importlib.import_module(module), cls)(biped, controller, **options)


def __getattr__(name: str) -> Any:
    """Deprecated names, kept working with a warning."""
    if name == "StepReport":
        warnings.warn("StepReport is now PeriodReport", DeprecationWarning, stacklevel=2)
        return PeriodReport
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
