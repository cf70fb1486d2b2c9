"""The transition rules of the paper's hybrid graph, carried out on a :class:`~.motion.Motion`.

What happens at each event is decided by the pure functions of :mod:`.decisions`; the rules here
carry the decisions out. Each rule either completes its transition (and returns None) or ends
the simulation with a :class:`~.events.Fault`, which it records (as the event ``fault:<reason>``)
and returns; the caller returns it in turn, untouched, so no later part of the transition can
change the state or log more events. No exception is used for this.

* ``0->s``: a cone guard reached zero; the foot slides in the direction the friction force can
  no longer resist (:meth:`TransitionRules.enter`);
* ``s->0`` or ``s->s``: the slip velocity reached zero; the stick solution decides, through the
  friction cone, whether the foot sticks or slides back the other way (slip reversal);
* ``I:*->0`` or ``I:*->s``: the swing foot touched down; the sticking impact law applies if its
  impulse lies in the cone, the slipping impact law otherwise; the legs are then relabelled;
* lift-off (``0->f``, ``s->f``) when the normal force reaches zero, and flight until a foot lands;
* double support (``I:s->d0s``, ``d00->d0s``, ``d0s->s``, ...): each foot sticking, slipping or
  leaving, decided with the forces of the two-contact Coulomb problem. A foot that reaches the
  ground without moving down is a grazing contact, not an impact;
* ``patch``: a sliding foot reaches ground of another friction (either foot, one rule).

Every entry into a domain is checked algebraically first (forces inside the cone, positive
normal force, a consistent slip direction, a positive Painleve quantity), so a guard that starts
at zero or already violated is resolved at once instead of being missed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.hybrid.bindings import CompiledBindings
from slippery_biped_env.hybrid.contact import contact_impulse, describe_painleve, painleve_evidence
from slippery_biped_env.hybrid.decisions import (
    GROUND_TOL,
    ContactOutcome,
    ImpactOutcome,
    Verdict,
    choose_contact_modes,
    choose_impact,
    is_grazing,
)
from slippery_biped_env.hybrid.domains import AIRBORNE, Domain, FootMode, FootModes, edge_name
from slippery_biped_env.hybrid.eventlog import EventLog
from slippery_biped_env.hybrid.events import Event, Fault
from slippery_biped_env.hybrid.guards import (
    DOUBLE_PAINLEVE_GUARD,
    PAINLEVE_GUARD,
    Guard,
    GuardSlot,
)
from slippery_biped_env.hybrid.motion import Motion
from slippery_biped_env.hybrid.sampling import SampleClock
from slippery_biped_env.hybrid.state import Observation
from slippery_biped_env.hybrid.stepping import EventStepper
from slippery_biped_env.hybrid.validation import all_finite

__all__ = ["Snapshot", "TransitionRules", "mode_of"]

#: The mode a foot takes, by continuity, when one of these guards of its fires.
_FORCED_MODES = {
    Guard.LIFTOFF: FootMode.FLIGHT,
    Guard.SLIP_BACKWARD: FootMode.SLIP_BACKWARD,
    Guard.SLIP_FORWARD: FootMode.SLIP_FORWARD,
}


def mode_of(tangential_velocity: float) -> FootMode:
    """Sticking for a foot at rest tangentially (to :data:`GROUND_TOL`), else sliding its way."""
    if abs(tangential_velocity) <= GROUND_TOL:
        return FootMode.STICK
    return FootMode.slip(int(np.sign(tangential_velocity)))


@dataclass(frozen=True)
class Snapshot:
    """The state just before a transition, for its event record."""

    time: float
    q: np.ndarray
    qd: np.ndarray
    kinetic_energy: float
    stance_leg: str
    domain: Domain
    modes: FootModes


class TransitionRules:
    """The transitions of one simulation: each returns None when done, or the fault that ended it.

    Args:
        biped: the robot's dynamics.
        bindings: its compiled functions.
        motion: the state they change.
        log_book: where events go (and the Zeno window that may end the simulation).
        stepper: the integrator's step control, whose guard values each transition refreshes.
        sample_clock: a sampled controller's clock (``None``: continuous).
        simulate_flight, rebound_speed: as for :class:`~.simulator.HybridSimulator`.
    """

    def __init__(
        self,
        biped: BipedDynamics,
        bindings: CompiledBindings,
        motion: Motion,
        log_book: EventLog,
        stepper: EventStepper,
        sample_clock: SampleClock | None,
        *,
        simulate_flight: bool,
        rebound_speed: float,
    ):
        self.biped = biped
        self.bindings = bindings
        self.motion = motion
        self.log_book = log_book
        self.stepper = stepper
        self.sample_clock = sample_clock
        self.simulate_flight = simulate_flight
        self.rebound_speed = rebound_speed

    # ----------------------------------------------------------------- the guard that fired

    def handle(self, slot: GuardSlot) -> Fault | None:
        """Take the transition of the guard that reached zero (see the module docstring)."""
        motion = self.motion
        guard, domain = slot.guard, motion.domain
        if guard is Guard.PAINLEVE:
            if domain is Domain.DOUBLE:
                return self.fault("painleve", "det A of the two-contact slip problem reached zero")
            return self.fault("painleve", "J_z D^-1 Jt^T reached zero during slip")
        if domain is Domain.DOUBLE:
            assert slot.foot is not None  # every other double-support guard is a foot's
            if guard is Guard.PATCH and (fault := self.cross_patch(slot.foot)) is not None:
                return fault
            return self.resolve_contacts(
                stopped=slot.foot if guard is Guard.STOP else None,
                always_log=False,
                forced={slot.foot: _FORCED_MODES[guard]} if guard in _FORCED_MODES else None,
            )
        if guard in (Guard.SLIP_BACKWARD, Guard.SLIP_FORWARD):
            # Continuity: at the cone boundary the slip solution equals the stick solution.
            return self.enter(Domain.of_stance(_FORCED_MODES[guard]), domain)
        if guard is Guard.STOP:
            return self.resolve_at_rest(domain, smooth_edge=True)
        if guard is Guard.LIFTOFF:
            return self.liftoff(domain)
        if guard is Guard.TOUCHDOWN:
            return self.touchdown(self.swing_leg)
        if guard is Guard.STANCE_TOUCHDOWN:
            return self.touchdown(motion.stance)
        if guard is Guard.PATCH:
            return self.cross_patch(0)
        raise AssertionError(f"unhandled guard {slot.name!r} in {domain}")  # pragma: no cover

    # ----------------------------------------------------------------- the rules

    def enter(self, domain: Domain, before: Domain, *, log_edge: bool = True) -> Fault | None:
        """Enter ``domain`` by a smooth transition (state unchanged) after checking consistency."""
        motion, contacts = self.motion, self.motion.contacts
        state_before = self.snapshot()
        previous = (motion.domain, float(contacts.mu[0]), float(contacts.boundaries[0]))
        motion.domain = domain
        if domain.kind == "slip":
            contacts.slide_from(
                0, self._foot_x(motion.stance), domain.slip_direction, motion.friction
            )
            observation = self.bindings.observe(motion, domain, motion.held)
            painleve = observation.guards[PAINLEVE_GUARD]
            if not all_finite(observation.qdd) or painleve <= 0:
                mu = motion.mu
                self._restore(previous)  # the entry did not happen
                if (fault := self.check_finite(observation)) is not None:
                    return fault
                return self.fault(
                    "painleve",
                    f"entering slip (sigma = {domain.slip_direction:+d}) with "
                    f"J_z D^-1 Jt^T = {painleve:.3e} <= 0 at mu = {mu}",
                )
            if observation.contact_force[1] <= 0:  # with J_z D^-1 Jt^T > 0: the foot lifts
                # from the slip it was already in (a start, a slipping impact), or from stick
                origin = domain if not log_edge or before is domain else before
                self._restore(previous)
                motion.domain = origin
                return self.liftoff(origin)
        logged = log_edge and before is not domain
        edge = edge_name(before, domain, impact=False) if logged else None
        if (fault := self.log(state_before, edge)) is not None:
            return fault
        self.refresh_guards()
        return None

    def resolve_at_rest(self, before: Domain, *, smooth_edge: bool) -> Fault | None:
        """The stance foot is at rest on the ground: stick, slide the way it must, or lift off.

        Decides ``s->0`` against ``s->s`` (slip reversal) when a slip velocity reaches zero, and
        checks a start or a post-impact state, through :func:`.decisions.choose_contact_modes`
        (which also sees the other foot if it rests on the ground: then double support may follow).
        """
        motion = self.motion
        motion.domain = Domain.STICK if before is Domain.FLIGHT else before  # the foot is down
        return self.resolve_contacts(
            stopped=0, always_log=smooth_edge, origin=before if smooth_edge else Domain.STICK
        )

    def resolve_contacts(
        self,
        *,
        stopped: int | None,
        always_log: bool,
        origin: Domain | None = None,
        forced: dict[int, FootMode] | None = None,
    ) -> Fault | None:
        """Decide every foot's mode at the current state and carry the decision out.

        ``stopped`` is the foot (0 stance, 1 other) whose slip velocity has just reached zero
        (its tangential velocity is removed first). A foot takes part if it is on the ground: the
        stance foot outside flight, the other foot in double support or when it rests at ground
        level. The edge is logged when the modes change, or always with ``always_log`` (``s->0``
        and ``s->s`` keep their names even where the vertex labels agree).
        """
        motion = self.motion
        state_before = self.snapshot()
        if origin is not None:  # the edge is logged as leaving ``origin``
            modes = (
                state_before.modes
                if origin is Domain.DOUBLE
                else (origin.stance_mode, FootMode.FLIGHT)
            )
            state_before = replace(state_before, domain=origin, modes=modes)
        legs = (motion.stance, self.swing_leg)
        terms = self.biped.evaluate(motion.q, motion.qd)
        feet = [terms.feet[leg] for leg in legs]
        on_ground = (
            motion.domain is not Domain.FLIGHT,
            motion.domain is Domain.DOUBLE
            or (
                motion.domain is not Domain.FLIGHT
                and abs(feet[1].position[1]) <= GROUND_TOL
                and abs(feet[1].velocity[1]) <= GROUND_TOL
            ),
        )
        self.project_to_contacts(terms, on_ground, stopped)
        terms = self.biped.evaluate(motion.q, motion.qd)  # (after the projection)
        feet = [terms.feet[leg] for leg in legs]
        velocity = tuple(float(foot.velocity[0]) for foot in feet)
        friction = motion.friction
        mu = tuple(
            float(friction.mu_at(friction.just_ahead(foot.position[0], mode_of(v).slip_direction)))
            for foot, v in zip(feet, velocity, strict=True)
        )
        motion.contacts.mu[...] = mu
        observation = self.bindings.observe(
            motion, Domain.STICK if on_ground[0] else Domain.FLIGHT, motion.held
        )
        if (fault := self.check_finite(observation)) is not None:
            return fault
        decision = choose_contact_modes(
            self._contact_problem(),
            on_ground,
            velocity,  # type: ignore[arg-type]
            mu,  # type: ignore[arg-type]
            forced,
        )
        if isinstance(decision, Verdict):
            return self.fault(decision.reason, decision.detail)
        return self._carry_out(decision, state_before, always_log=always_log)

    def liftoff(self, before: Domain) -> Fault | None:
        """The stance foot's normal force reached zero: flight (or the ``liftoff`` fault)."""
        state_before = self.snapshot()
        if (fault := self._no_flight()) is not None:
            return fault
        self.motion.domain = Domain.FLIGHT
        if (
            fault := self.log(state_before, edge_name(before, Domain.FLIGHT, impact=False))
        ) is not None:
            return fault
        self.refresh_guards()
        return None

    def cross_patch(self, foot: int) -> Fault | None:
        """A sliding foot (0 stance, 1 other) reaches ground of another friction: it meets the
        mu beyond the boundary, and the next boundary ahead. In single support the stance foot's
        forces are checked under the new mu at once (Painleve, lift-off); in double support the
        caller decides both feet's modes again."""
        motion = self.motion
        state_before = self.snapshot()
        sigma = motion.foot_modes[foot].slip_direction
        motion.contacts.cross_patch(foot, sigma, motion.friction)
        if (fault := self.log(state_before, "patch")) is not None:
            return fault
        if motion.domain is Domain.DOUBLE:
            return None
        observation = self.bindings.observe(motion, motion.domain, motion.held)
        if observation.guards[PAINLEVE_GUARD] <= 0:
            return self.fault("painleve", f"J_z D^-1 Jt^T <= 0 on ground with mu = {motion.mu}")
        if observation.contact_force[1] <= 0:
            return self.liftoff(motion.domain)
        self.refresh_guards()
        return None

    def touchdown(self, landing_leg: str) -> Fault | None:
        """``landing_leg`` reaches the ground: an impact if it moves down, else a grazing contact.

        An impact is decided by :func:`.decisions.choose_impact` (the other foot separates or
        stays on the ground, sticking or sliding); the legs are then relabelled so that the
        landing foot is the stance foot. A grazing foot (normal velocity zero or up) gets no
        impulse: if it rests at ground level, the contact problem decides whether it bears load.
        """
        motion = self.motion
        terms = self.biped.evaluate(motion.q, motion.qd)
        landing = terms.feet[landing_leg]
        if not is_grazing(float(landing.velocity[1])):
            return self._impact(landing_leg, terms)
        foot = 0 if landing_leg == motion.stance else 1
        rising = landing.velocity[1] > GROUND_TOL or (
            self.bindings.observe(motion, motion.domain, motion.held).feet_acceleration[foot, 1] > 0
        )
        if rising:  # it leaves again at once: no contact, no event
            self.refresh_guards()
            guard = GuardSlot(Guard.TOUCHDOWN if foot == 1 else Guard.STANCE_TOUCHDOWN)
            index = self.bindings.of(motion).guards.index(guard)
            self.stepper.separating = self.stepper.separating | {index}
            return None
        if motion.domain is Domain.FLIGHT:  # resting on the ground and pressing: single support
            self.relabel(landing_leg)
            motion.domain = Domain.STICK  # (on the ground now; it may slide)
            motion.contacts.mu[0] = motion.friction.mu_at(landing.position[0])
            return self.resolve_contacts(stopped=None, always_log=True, origin=Domain.FLIGHT)
        # resting on the ground beside the stance foot: the contact problem decides
        return self.resolve_contacts(stopped=None, always_log=False)

    def sample(self, stance_mode: FootMode) -> Fault | None:
        """A sample instant: the controller's torque now, from the state and the stance foot's
        contact mode (sticking, slipping or in the air), held with the held input per motor from
        here on, until the next sample one period later."""
        assert self.sample_clock is not None
        motion = self.motion
        reference = self.bindings.reference_torque(motion, stance_mode)
        if not all_finite(reference):
            return self.fault("non_finite", f"the sampled reference torque is {reference.tolist()}")
        motion.reference_sample = reference
        motion.held = reference + motion.held_per_motor[self.bindings.actuator_order(motion.stance)]
        motion.next_sample_s = motion.time + self.sample_clock.period_s
        return None

    # ----------------------------------------------------------------- parts of the rules

    def _impact(self, landing_leg: str, terms) -> Fault | None:
        motion = self.motion
        state_before = self.snapshot()
        before, modes_before = motion.domain, motion.foot_modes
        other_leg = next(leg for leg in self.biped.leg_names if leg != landing_leg)
        landing, other = terms.feet[landing_leg], terms.feet[other_leg]
        mu_landing = motion.friction.mu_at(landing.position[0])
        mu_other = motion.friction.mu_at(other.position[0])
        qd = motion.qd
        outcome = choose_impact(
            terms.mass_matrix,
            (landing.jacobian, other.jacobian),
            qd,
            (mu_landing, mu_other),
            # in flight, the other foot may reach the ground at the same instant
            other_on_ground=before is not Domain.FLIGHT or abs(other.position[1]) <= GROUND_TOL,
        )
        if isinstance(outcome, Verdict):
            if not all_finite(qd):
                return self.fault(
                    "non_finite", f"the impact of the {landing_leg} foot is not finite"
                )
            return self.fault(
                outcome.reason,
                f"impact of the {landing_leg} foot: {outcome.detail}",
                mu_by_leg={landing_leg: mu_landing, other_leg: mu_other},
            )
        n = motion.n
        motion.x[n : 2 * n] = outcome.qd_plus
        motion.impact_loss += state_before.kinetic_energy - self.kinetic_energy()
        motion.impacts += 1
        self.relabel(landing_leg)
        motion.contacts.mu[...] = (mu_landing, mu_other)
        landing_mode, other_mode = outcome.modes
        clock = self.sample_clock
        # The first sample of the step, before the new stance foot's mode is decided under it:
        # from the post-impact state, in the mode the impact left the foot in.
        resample = clock is not None and (clock.resample_at_impact or motion.starting)
        if resample and (fault := self.sample(landing_mode)) is not None:
            return fault
        rebound = float(other.jacobian[1] @ outcome.qd_plus)
        if (
            other_mode is FootMode.FLIGHT
            and before is not Domain.FLIGHT
            and rebound < self.rebound_speed
        ):
            # The other foot would leave so slowly that it lands again at once, and again: the
            # chattering sequence converges to double support, which is taken at once.
            self.project_to_contacts(self.biped.evaluate(motion.q, motion.qd), (True, True), None)
            other_velocity = float(
                self.biped.evaluate(motion.q, motion.qd).feet[other_leg].velocity[0]
            )
            other_mode = mode_of(other_velocity)
            outcome = ImpactOutcome((landing_mode, other_mode), outcome.impulses, motion.qd)
        impulse = (float(outcome.impulses[0, 0]), float(outcome.impulses[0, 1]))
        if other_mode is FootMode.FLIGHT:
            landing_domain = Domain.of_stance(landing_mode)
            motion.domain = landing_domain
            edge = edge_name(before, landing_domain, impact=True, modes_before=modes_before)
            if (fault := self.log(state_before, edge, impulse=impulse)) is not None:
                return fault
            if landing_mode is FootMode.STICK:
                return self.resolve_at_rest(Domain.STICK, smooth_edge=False)
            return self.enter(landing_domain, landing_domain)
        motion.domain, motion.contacts.modes = Domain.DOUBLE, outcome.modes
        edge = edge_name(
            before,
            Domain.DOUBLE,
            impact=True,
            modes_before=modes_before,
            modes_after=outcome.modes,
        )
        if (fault := self.log(state_before, edge, impulse=impulse)) is not None:
            return fault
        return self.resolve_contacts(stopped=None, always_log=False)

    def _carry_out(
        self, modes: FootModes, state_before: Snapshot, *, always_log: bool
    ) -> Fault | None:
        """Enter the decided modes (relabelling if only the other foot stays on the ground)."""
        motion, contacts = self.motion, self.motion.contacts
        stance_mode, other_mode = modes
        if stance_mode is FootMode.FLIGHT and other_mode is not FootMode.FLIGHT:
            self.relabel(self.swing_leg)  # the foot left on the ground is the stance foot
            contacts.swap()
            modes = (other_mode, FootMode.FLIGHT)
            stance_mode, other_mode = modes
        if modes == AIRBORNE:
            if (fault := self._no_flight()) is not None:
                return fault
            domain = Domain.FLIGHT
        elif other_mode is FootMode.FLIGHT:
            domain = Domain.of_stance(stance_mode)
        else:
            domain = Domain.DOUBLE
        motion.domain = domain
        contacts.modes = modes if domain is Domain.DOUBLE else (stance_mode, FootMode.FLIGHT)
        legs = (motion.stance, self.swing_leg)
        for foot, mode in enumerate(motion.foot_modes):
            sigma = mode.slip_direction if mode.kind == "slip" else 0
            x = self._foot_x(legs[foot]) if sigma else 0.0
            contacts.set_boundary(foot, x, sigma, motion.friction)
        before = (state_before.domain, state_before.modes)
        if (
            always_log
            or before != (domain, motion.foot_modes)
            or state_before.stance_leg != motion.stance
        ):
            edge = edge_name(
                state_before.domain,
                domain,
                impact=False,
                modes_before=state_before.modes,
                modes_after=motion.foot_modes,
            )
            if (fault := self.log(state_before, edge)) is not None:
                return fault
        self.refresh_guards()
        return None

    def _contact_problem(self) -> Callable[[FootModes], ContactOutcome]:
        """The contact problem at the current state, in any pair of ``modes`` (stance foot
        first), all under the current labelling of the legs (the torques the controller applies
        now). The state, the held input and the feet's mu are loaded once for the decision, and
        each candidate's modes as it comes (a decision solves up to sixteen)."""
        motion, bindings = self.motion, self.bindings
        observe = bindings.of(motion, Domain.DOUBLE).observe
        bindings.load(observe, motion, motion.x, 0.0, Domain.DOUBLE, motion.held)
        res = observe.res

        def solve(modes: FootModes) -> ContactOutcome:
            bindings.load_modes(observe, motion, modes)
            observe.evaluate()
            return ContactOutcome(
                modes,
                res.contact_forces.reshape(2, 2).copy(),
                res.feet_acceleration.reshape(2, 2).copy(),
                float(res.guards[DOUBLE_PAINLEVE_GUARD]),
                res.torque.copy(),
            )

        return solve

    def _no_flight(self) -> Fault | None:
        """The ``liftoff`` fault of a simulation that does not simulate flight."""
        if self.simulate_flight:
            return None
        return self.fault("liftoff", "the stance foot's normal force reached zero")

    def _restore(self, previous: tuple[Domain, float, float]) -> None:
        """Undo an entry into slip: the domain, and the stance foot's mu and boundary."""
        motion = self.motion
        motion.domain, motion.contacts.mu[0], motion.contacts.boundaries[0] = previous

    def relabel(self, stance_leg: str) -> None:
        """Make ``stance_leg`` the stance leg. A continuous controller's held input stays in
        stance order (it follows the roles); a sampled one's stays on its motors until the next
        sample, as on a robot."""
        motion = self.motion
        if stance_leg == motion.stance:
            return
        if self.bindings.reference is not None:
            to_motors = self.bindings.to_motors
            held = to_motors(motion.stance, motion.held)
            sample = to_motors(motion.stance, motion.reference_sample)
            order = self.bindings.actuator_order(stance_leg)
            motion.held, motion.reference_sample = held[order], sample[order]
        motion.stance = stance_leg

    def project_to_contacts(self, terms, on_ground: tuple[bool, bool], stopped: int | None) -> None:
        """Remove the grounded feet's residual velocities (~1e-13 m/s after an event) exactly:
        normal velocity of every grounded foot, tangential of a foot at rest (or just stopped).
        ``terms`` are the biped's dynamics terms at the current state."""
        motion = self.motion
        rows = []
        for foot, (leg, grounded) in enumerate(
            zip((motion.stance, self.swing_leg), on_ground, strict=True)
        ):
            if not grounded:
                continue
            jac_x, jac_z = terms.feet[leg].jacobian
            rows.append(jac_z)
            if foot == stopped or abs(terms.feet[leg].velocity[0]) <= GROUND_TOL:
                rows.append(jac_x)
        if not rows:
            return
        matrix = np.array(rows)
        _, qd_plus, _ = contact_impulse(terms.mass_matrix, matrix, matrix.T, motion.qd)
        if all_finite(qd_plus):  # (rows of two point feet are independent)
            kinetic_before = terms.kinetic_energy  # (the terms are those of the state now)
            motion.x[motion.n : 2 * motion.n] = qd_plus
            # an inelastic impulse like any other: what it removes is booked as impact loss
            motion.impact_loss += kinetic_before - self.kinetic_energy()

    # ----------------------------------------------------------------- records and faults

    @property
    def swing_leg(self) -> str:
        return self.biped.labellings[self.motion.stance].swing_leg

    def kinetic_energy(self) -> float:
        """J, rotor inertia included."""
        return self.biped.evaluate(self.motion.q, self.motion.qd).kinetic_energy

    def _foot_x(self, leg: str) -> float:
        motion = self.motion
        return float(self.biped.evaluate(motion.q, motion.qd).feet[leg].position[0])

    def refresh_guards(self) -> None:
        """The current domain's guard values, for the next integration call."""
        self.stepper.guards = self.bindings.evaluate_observe(self.motion).res.guards.copy()

    def check_finite(self, observation: Observation) -> Fault | None:
        """A fault if torques, forces or accelerations are NaN or infinite."""
        values = (observation.torque, observation.contact_forces, observation.qdd)
        if all(all_finite(v) for v in values):
            return None
        return self.fault("non_finite", f"non-finite torque or acceleration: {observation}")

    def snapshot(self) -> Snapshot:
        motion = self.motion
        return Snapshot(
            motion.time,
            motion.q,
            motion.qd,
            self.kinetic_energy(),
            motion.stance,
            motion.domain,
            motion.foot_modes,
        )

    def log(
        self, before: Snapshot, edge: str | None, impulse: tuple[float, float] | None = None
    ) -> Fault | None:
        """Record the transition from ``before`` to now as an event; a Zeno fault if the events
        accumulate (:class:`.eventlog.EventLog`)."""
        if edge is None:
            return None
        motion = self.motion
        event = Event(
            time=before.time,
            edge=edge,
            domain_before=before.domain,
            domain_after=motion.domain,
            stance_before=before.stance_leg,
            stance_after=motion.stance,
            q_before=before.q,
            qd_before=before.qd,
            q_after=motion.q,
            qd_after=motion.qd,
            kinetic_energy_before=before.kinetic_energy,
            kinetic_energy_after=self.kinetic_energy(),
            mu=motion.mu,
            impulse=impulse,
            totals=motion.totals,
            modes_before=before.modes,
            modes_after=motion.foot_modes,
        )
        self.stepper.separating = frozenset()  # guards are re-read after every event
        zeno = self.log_book.append(event)
        if zeno is not None:
            return self.fault("zeno", zeno[0], zeno[1])
        return None

    def fault(
        self,
        reason: str,
        detail: str,
        evidence: dict[str, Any] | None = None,
        *,
        mu_by_leg: dict[str, float] | None = None,
    ) -> Fault:
        """End the simulation, logged as the event ``fault:<reason>``, and return the fault (the
        first one, if the simulation has already ended). A ``painleve`` fault carries the
        Painleve quantities of the configuration as its evidence, under the friction the
        decision used (``mu_by_leg``; default: each foot's current mu)."""
        motion = self.motion
        if motion.fault is None:
            state = self.snapshot()
            if reason == "painleve" and evidence is None:
                evidence = self._painleve_evidence(mu_by_leg)
                if evidence:
                    detail += f"; evidence: {describe_painleve(evidence)}"
            motion.fault = Fault(reason, motion.time, detail, evidence or {})
            self.log(state, f"fault:{reason}")  # (a fault event never counts towards Zeno)
        return motion.fault

    def _painleve_evidence(self, mu_by_leg: dict[str, float] | None = None) -> dict[str, Any]:
        """:func:`.contact.painleve_evidence` of the feet at ground level (stance foot first),
        each under the mu the simulator holds for it (a foot just across a patch boundary has
        the mu beyond it, which its position alone, on the boundary, would not tell)."""
        motion = self.motion
        terms = self.biped.evaluate(motion.q, motion.qd)
        legs = (motion.stance, self.swing_leg)
        if mu_by_leg is None:
            mu_by_leg = dict(zip(legs, motion.contacts.mu.tolist(), strict=True))
        grounded = [leg for leg in legs if abs(terms.feet[leg].position[1]) <= GROUND_TOL]
        if not grounded or not all_finite(motion.x):
            return {}
        mu = [float(mu_by_leg[leg]) for leg in grounded]
        jacobians = [np.asarray(terms.feet[leg].jacobian) for leg in grounded]
        return painleve_evidence(terms.mass_matrix, jacobians, mu)
