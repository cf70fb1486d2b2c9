"""The mutable state of one hybrid simulation, shared by the parts that advance it.

:class:`~.simulator.HybridSimulator` is a facade over four parts: the compiled bindings
(:mod:`.bindings`), the transition rules (:mod:`.transitions`), the advance loop
(:mod:`.advancing`) and the per-foot contacts (:mod:`.foot_contacts`). Each reads and writes one
:class:`Motion`; none holds state of its own that another part needs. Everything here, with the
stepper's adaptive step and the event log, is what :class:`~.state.SimulatorState` saves.
"""

from __future__ import annotations

import math

import numpy as np

from slippery_biped_env.dynamics import CompiledFunction
from slippery_biped_env.hybrid.domains import Domain, FootModes
from slippery_biped_env.hybrid.events import Fault
from slippery_biped_env.hybrid.foot_contacts import FootContacts
from slippery_biped_env.hybrid.integrator import ACCOUNTS
from slippery_biped_env.hybrid.terrain import FrictionField

__all__ = ["Motion"]


class Motion:
    """Where the robot is, what its feet do, and the input held on its motors.

    ``x`` is (q, qd, running integrals), q and qd in MuJoCo dof order; torques are in stance
    order (the paper's: stance leg first) unless named per motor.
    """

    __slots__ = (
        "contacts",
        "domain",
        "fault",
        "friction",
        "held",
        "held_per_motor",
        "impact_loss",
        "impacts",
        "n",
        "next_sample_s",
        "observed",
        "reference_sample",
        "stance",
        "starting",
        "time",
        "x",
    )

    def __init__(self, n: int, m: int, stance: str, friction: FrictionField):
        self.n = n  # degrees of freedom
        self.x = np.zeros(2 * n + len(ACCOUNTS))
        self.time = 0.0  # s
        self.stance = stance
        self.domain = Domain.STICK
        self.friction = friction
        self.contacts = FootContacts(friction.default_mu)
        #: The input held constant now, stance order (N m): the held input of an advance, plus,
        #: under a sample clock, the reference torque of the last sample.
        self.held = np.zeros(m)
        #: Under a sample clock: the reference torque of the last sample, stance order (N m).
        self.reference_sample = np.zeros(m)
        #: Under a sample clock: the held input of the current advance, per motor (N m).
        self.held_per_motor = np.zeros(m)
        self.next_sample_s = math.inf  # s, when a sample clock takes its next sample
        self.impacts = 0  # impacts since reset (a sample clock restarts at each)
        self.impact_loss = 0.0  # J, kinetic energy removed by impulses since reset
        self.fault: Fault | None = None
        self.starting = False  # a start is being decided (a start is a sample instant)
        #: The compiled function whose outputs named as ``observe``'s hold the observation at
        #: the current state under the input held now, if one does: the domain's ``observe``,
        #: or the sample chain that ended the advance (set at the end of an advance, cleared by
        #: anything that changes the state or what the observation reads).
        self.observed: CompiledFunction | None = None

    def restart(self, q: np.ndarray, qd: np.ndarray, stance: str, time: float) -> None:
        """A new simulation from (q, qd) at ``time`` (s): nothing held, no impact yet, the feet
        on the ground's default friction, its start (a sample instant) still to be decided."""
        m = self.held.size
        self.observed = None
        self.x = np.concatenate([q, qd, np.zeros(len(ACCOUNTS))])
        self.time = float(time)
        self.held, self.reference_sample, self.held_per_motor = (np.zeros(m) for _ in range(3))
        self.next_sample_s = self.time  # a start is a sample instant
        self.impacts, self.impact_loss = 0, 0.0
        self.contacts.restart(self.friction.default_mu)
        self.stance, self.domain = stance, Domain.STICK
        self.fault = None
        self.starting = True

    @property
    def q(self) -> np.ndarray:
        """Generalised coordinates, MuJoCo dof order (a copy)."""
        return self.x[: self.n].copy()

    @property
    def qd(self) -> np.ndarray:
        return self.x[self.n : 2 * self.n].copy()

    @property
    def mu(self) -> float:
        """Friction coefficient under the stance foot."""
        return float(self.contacts.mu[0])

    @property
    def foot_modes(self) -> FootModes:
        """What each foot does now, (stance foot, other foot)."""
        return self.contacts.of(self.domain)

    @property
    def totals(self) -> dict[str, float]:
        """Running integrals since reset (see :data:`.integrator.ACCOUNTS`) and impact losses."""
        values = dict(zip(ACCOUNTS, self.x[2 * self.n :].tolist(), strict=True))
        values["impact_loss"] = self.impact_loss
        return values
