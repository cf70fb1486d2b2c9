"""What the simulator reports: events (graph edges and others), faults, and interval accounting."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from slippery_biped_env.hybrid.domains import Domain, FootModes

__all__ = ["FAULT_REASONS", "AdvanceResult", "Event", "Fault", "SlideSample", "Verdict"]

#: Why a simulation can stop before its time is up. Each ends it; none is integrated through.
FAULT_REASONS = {
    "painleve": "the slip problem is inconsistent or indeterminate: its Painleve quantity "
    "(J_z D^-1 Jt^T in single support, det A of the two-contact problem in double support) is not "
    "positive, and no other contact mode is uniquely consistent",
    "zeno": "events accumulate: more than the allowed number within the Zeno window (the detail "
    "names the accumulating edge)",
    "contact_inconsistent": "no contact mode (stick, slip either way, lift-off, per foot) is "
    "consistent, although every Painleve quantity is positive: with a controller whose torque "
    "depends on the contact mode it assumes (IO linearisation), each candidate mode has its own "
    "torque, and the candidates need not form one complementarity problem (the detail says so)",
    "contact_ambiguous": "several contact modes are consistent and static friction does not "
    "single one out (the rigid Coulomb problem has no unique solution)",
    "contact_redundant": "both feet on the ground with dependent constraints (J D^-1 J^T "
    "singular, as for a rod lying on both ends): the rigid forces are not unique",
    "impact_inconsistent": "no impact outcome (landing foot sticking or sliding, the other foot "
    "separating, sticking or sliding) is consistent",
    "impact_ambiguous": "several distinct impact outcomes are consistent",
    "non_finite": "the state became NaN or infinite",
    "substep_budget": "one advance needed more integration calls than its budget (stiff "
    "settings, or steps shrinking without end)",
    "stalled": "a guard keeps firing at the same instant and no transition clears it (a "
    "degenerate contact configuration the rules cannot resolve)",
    "liftoff": "the stance foot left the ground and flight simulation is off",
    "step_underflow": "the integrator cannot meet its tolerance with its shortest step (contact "
    "forces growing without bound, as on the approach to a Painleve singularity)",
}


@dataclass(frozen=True)
class Event:
    """One discrete event, with the state just before and just after it (MuJoCo dof order).

    ``edge`` is a graph edge (``"0->s"``, ``"I:0->0"``, ... see :mod:`.domains`), ``"patch"`` for a
    slipping foot crossing into ground of another friction, or ``"fault:<reason>"``.
    """

    time: float  # s
    edge: str
    domain_before: Domain
    domain_after: Domain
    stance_before: str
    stance_after: str
    q_before: np.ndarray
    qd_before: np.ndarray
    q_after: np.ndarray
    qd_after: np.ndarray
    kinetic_energy_before: float  # J
    kinetic_energy_after: float  # J
    mu: float  # friction at the (new) stance foot
    impulse: tuple[float, float] | None = None  # (Lambda_x, Lambda_z) of an impact, N s
    #: The simulator's running totals just after the event (work, slip, impact losses since the
    #: last reset), so that per-step figures end exactly at the step's impact.
    totals: dict[str, float] = field(default_factory=dict)
    #: What each foot did before and does after the event, (stance foot, other foot) by the
    #: labels of ``stance_before`` and ``stance_after``: FootModes, STICK, a slipping mode or
    #: FLIGHT (off).
    modes_before: FootModes | None = None
    modes_after: FootModes | None = None

    @property
    def is_impact(self) -> bool:
        return self.edge.startswith("I:")


@dataclass(frozen=True)
class Verdict:
    """Why a step or a decision cannot go on: a reason of :data:`FAULT_REASONS` and its detail.

    The integrator's stepper and the pure decisions of :mod:`.decisions` return it; the
    transition rules record it, with the time and the evidence, as the :class:`Fault` that ends
    the simulation.
    """

    reason: str
    detail: str


@dataclass(frozen=True)
class Fault:
    """A physics fault that ended the simulation: a reason from :data:`FAULT_REASONS`."""

    reason: str
    time: float
    detail: str
    #: The numbers behind the reason, JSON-ready: for ``painleve`` the Painleve quantities of
    #: the configuration (:func:`.contact.painleve_evidence`), for ``zeno`` the accumulating
    #: edge and its event times.
    evidence: dict[str, Any] = field(default_factory=dict)

    def __str__(self) -> str:
        return f"{self.reason} at t = {self.time:.9f} s: {self.detail}"


@dataclass(frozen=True)
class SlideSample:
    """The sample of an advance at which a grounded foot slid fastest (MuJoCo dof order).

    A sample instant (or the advance's end), with the state, the accelerations and the torque
    applied up to it: what a robot measures there. While a foot slides its contact force lies
    on the friction cone's edge, so this is the sample from which a friction estimate reads mu
    (:class:`~slippery_biped_env.control.FrictionEstimator`); the slides of moderate friction,
    a few milliseconds after a touchdown, often begin and end between two control periods' ends.
    Taken only when the simulator tracks slides (``track_slides``).
    """

    time: float  # s
    speed: float  # m/s, the fastest sliding foot's, in the direction it slides
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    torque: np.ndarray  # N m, stance order, applied (reference + held input, saturated)
    stance_leg: str
    modes: FootModes  # (stance foot, other foot)


@dataclass
class AdvanceResult:
    """What happened over one call of :meth:`HybridSimulator.advance`."""

    events: list[Event] = field(default_factory=list)
    duration: float = 0.0  # s actually simulated
    motor_work: float = 0.0  # J, int u . qd_a dt
    positive_work: float = 0.0  # J, int sum_k max(u_k qd_k, 0) dt
    friction_work: float = 0.0  # J dissipated by slip, int mu lambda_z |xd_s| dt
    slip_distance: float = 0.0  # m, int |xd_s| dt
    torque_squared: float = 0.0  # N^2 m^2 s, int u^T u dt
    impact_loss: float = 0.0  # J of kinetic energy lost in impacts
    fault: Fault | None = None
    #: Where a foot slid fastest in this advance (None: none slid, or slides are not tracked).
    fastest_slide: SlideSample | None = None

    @classmethod
    def of_accounts(
        cls,
        events: list[Event],
        duration: float,
        accounts: list[float],
        impact_loss: float,
        fault: Fault | None,
        fastest_slide: SlideSample | None,
    ) -> AdvanceResult:
        """The result with ``accounts``, the changes of the running integrals in the state's
        order (:data:`.integrator.ACCOUNTS`: the fields from ``motor_work`` to
        ``torque_squared``, in that order). Built positionally: once every control period,
        keywords unpacked from a dict cost as much as the rest of the result again."""
        return cls(events, duration, *accounts, impact_loss, fault, fastest_slide)  # type: ignore[arg-type, call-arg]
