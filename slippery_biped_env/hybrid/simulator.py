"""Event-driven simulation of the biped's stick/slip/flight hybrid dynamics (paper Section II).

Between events the state follows the closed-loop ODE of the current contact domain, integrated
by compiled, error-controlled Dormand-Prince steps (:mod:`.integrator`); :mod:`.stepping` adapts
the step and locates the first guard zero (:mod:`.guards` names what each guard watches). At the
event the simulator applies the transition of the paper's graph:

* ``0->s``: a cone guard reached zero; the foot slides in the direction the friction force can
  no longer resist;
* ``s->0`` or ``s->s``: the slip velocity reached zero; the stick solution decides, through the
  friction cone, whether the foot sticks or slides back the other way (slip reversal);
* ``I:*->0`` or ``I:*->s``: the swing foot touched down; the sticking impact law applies if its
  impulse lies in the cone, the slipping impact law otherwise; the legs are then relabelled;
* lift-off (``0->f``, ``s->f``) when the normal force reaches zero, and flight until a foot lands;
* double support (``I:s->d0s``, ``d00->d0s``, ``d0s->s``, ...): when a foot lands while the other
  stays on the ground, both contacts are simulated, each foot sticking, slipping or leaving, with
  the forces of the two-contact Coulomb problem. A foot that reaches the ground without moving
  down is a grazing contact, not an impact.

What happens at each event is decided by the pure functions of :mod:`.decisions`; this class
carries the decisions out and keeps the state. The event log with its Zeno window is
:mod:`.eventlog`, the substep recording :mod:`.recording`.

Zeno limits taken instead of faults: a foot whose rebound after an impact is slower than
``rebound_speed`` is held on the ground (the chattering impacts converge to double support), and a
slide that starts from rest with zero acceleration, and so stops again at the same instant, is
settled over a microsecond probe in whichever of stick and slip stays consistent (the two coincide
on the cone boundary: the Filippov solution), instead of repeating at one instant.

Every entry into a domain is checked algebraically first (forces inside the cone, positive normal
force, a consistent slip direction, a positive Painleve quantity), so a guard that starts at zero or
already violated is resolved at once instead of being missed. What cannot be resolved ends the
simulation with a named :class:`~.events.Fault`.
"""

from __future__ import annotations

import contextlib
import math
import os
from dataclasses import dataclass, replace
from typing import Any, NoReturn

import numpy as np

from slippery_biped_env.dynamics import BipedDynamics, CompiledFunction
from slippery_biped_env.hybrid.contact import (
    contact_impulse,
    describe_painleve,
    painleve_evidence,
)
from slippery_biped_env.hybrid.controller import Controller, PassiveController
from slippery_biped_env.hybrid.decisions import (
    GROUND_TOL,
    ContactOutcome,
    ImpactOutcome,
    Verdict,
    choose_contact_modes,
    choose_impact,
    is_grazing,
)
from slippery_biped_env.hybrid.domains import Domain, FootModes, edge_name
from slippery_biped_env.hybrid.eventlog import EventLog
from slippery_biped_env.hybrid.events import AdvanceResult, Event, Fault
from slippery_biped_env.hybrid.guards import (
    DOUBLE_PAINLEVE_GUARD,
    GUARDS,
    PAINLEVE_GUARD,
    Guard,
    GuardSlot,
)
from slippery_biped_env.hybrid.integrator import ACCOUNTS, DomainFunctions, build_domain_functions
from slippery_biped_env.hybrid.recording import Trajectory, TrajectoryRecorder
from slippery_biped_env.hybrid.sample_chain import CHAIN_KINDS, SampleChains
from slippery_biped_env.hybrid.sampling import ReferenceTorque, SampleClock
from slippery_biped_env.hybrid.state import Observation, SimulationFault, SimulatorState
from slippery_biped_env.hybrid.stepping import EventStepper, reached
from slippery_biped_env.hybrid.terrain import FrictionField

__all__ = ["HybridSimulator", "Observation", "SimulationFault", "SimulatorState", "Trajectory"]

_FAR = 1e12  # m: stands in for "no friction-patch boundary ahead"
#: s, the probe over which a slide that cannot be seen to start is settled (far above the
#: shortest step, 1e-9 s, far below any time scale of the robot or of a sample).
_SLIDE_PROBE_S = 1e-6
_GROUND_TOL = GROUND_TOL  # m and m/s: how far a start may be from the contact it claims
_AIRBORNE: FootModes = (Domain.FLIGHT, Domain.FLIGHT)
#: Per domain kind, the guards whose value depends on the input (the cone and the normal
#: force): a new sample may leave them non-positive at once.
_INPUT_GUARD_MASKS = {
    kind: np.array(
        [slot.guard in (Guard.SLIP_BACKWARD, Guard.SLIP_FORWARD, Guard.LIFTOFF) for slot in slots]
    )
    for kind, slots in GUARDS.items()
}
#: The mode a foot takes, by continuity, when one of these guards of its fires.
_FORCED_MODES = {
    Guard.LIFTOFF: Domain.FLIGHT,
    Guard.SLIP_BACKWARD: Domain.SLIP_BACKWARD,
    Guard.SLIP_FORWARD: Domain.SLIP_FORWARD,
}


class _Halt(Exception):
    """Unwinds a transition in progress once a fault is set (caught at the public entry points)."""


@dataclass(frozen=True)
class _Snapshot:
    """The state just before a transition, for its event record."""

    time: float
    q: np.ndarray
    qd: np.ndarray
    kinetic_energy: float
    stance_leg: str
    domain: Domain
    modes: FootModes


class HybridSimulator:
    """The exact stick/slip hybrid simulator of a planar biped on Coulomb-friction ground.

    Args:
        biped: the robot's dynamics.
        controller: feedback evaluated inside the integration (default: no torque).
        friction: a coefficient mu, or a :class:`FrictionField` with patches.
        max_substep: longest integration step, s.
        substeps_per_call: integration steps per compiled call (a compile-time constant).
        tolerance: local error allowed per step, relative to ``1 + |x_i|`` for every q and qd.
        min_substep: shortest step, s; needing a shorter one to meet the tolerance is a fault.
        simulate_flight: simulate lift-off and flight; if False, lift-off is a fault.
        zeno_window, zeno_max_events: more than ``zeno_max_events`` events within ``zeno_window``
            seconds is a Zeno (chattering) fault.
        rebound_speed: m/s; an impact after which the other foot would leave the ground slower
            than this holds that foot on the ground instead (double support). Such a foot lands
            again within microseconds, again and again: the chattering sequence converges to
            double support, and this takes its limit at once. The velocity it removes (a
            D-orthogonal projection, so kinetic energy can only drop) is booked as impact loss.
        max_calls_per_advance: compiled integration calls one :meth:`advance` may take (each of
            ``substeps_per_call`` steps); more is a ``substep_budget`` fault, so stiff settings
            or an unforeseen loop end with a named reason instead of hanging (a walking 10 ms
            period takes a few calls).
        record: keep every substep's state, for plots and tests (:meth:`trajectory`).
        sample_clock: run ``controller`` as a sampled-data controller on this clock
            (:mod:`.sampling`): its torque is computed at each sample instant from the state and
            the stance foot's contact mode then, and held on each motor, with the held input of
            :meth:`advance`, until the next sample; between samples the dynamics are integrated
            with that constant input. ``None`` (the default) evaluates the controller inside the
            integration, in continuous time.
        samples_per_call: under a sample clock, sample intervals that one compiled call may
            take while no event happens (:mod:`.sample_chain`); one more than the samples in a
            control period lets one call cover a period. ``None`` runs every sample through the
            Python loop (the reference implementation, and the path of every event anyway), as
            does the environment variable ``SLIPPERY_BIPED_SAMPLE_CHAINS=0``.
        compile: generate and compile C for the integrators (else CasADi's virtual machine).

    ``friction`` (a :class:`FrictionField`) may be replaced between resets: compiled functions
    take mu as an input, so another ground needs no recompilation.
    """

    def __init__(
        self,
        biped: BipedDynamics,
        controller: Controller | None = None,
        *,
        friction: float | FrictionField = 1.0,
        max_substep: float = 1e-3,
        substeps_per_call: int = 10,
        tolerance: float = 1e-9,
        min_substep: float = 1e-9,
        simulate_flight: bool = True,
        zeno_window: float = 1e-3,
        zeno_max_events: int = 12,
        rebound_speed: float = 1e-3,
        max_calls_per_advance: int = 20_000,
        record: bool = False,
        compile: bool = True,
        sample_clock: SampleClock | None = None,
        samples_per_call: int | None = 11,
    ):
        if not (math.isfinite(max_substep) and max_substep > 0):
            raise ValueError(f"max_substep must be a positive number of seconds, not {max_substep}")
        if substeps_per_call < 1:
            raise ValueError(f"substeps_per_call must be at least 1, not {substeps_per_call}")
        self.biped = biped
        self.controller = controller if controller is not None else PassiveController()
        self.friction = FrictionField.of(friction)
        self.max_substep = float(max_substep)
        self.min_substep = float(min_substep)
        self.tolerance = float(tolerance)
        if not (0 < self.tolerance < 1 and 0 < self.min_substep <= self.max_substep):
            raise ValueError("need 0 < tolerance < 1 and 0 < min_substep <= max_substep")
        self.substeps_per_call = int(substeps_per_call)
        self._stepper = EventStepper(
            max_substep=self.max_substep,
            min_substep=self.min_substep,
            substeps_per_call=self.substeps_per_call,
            single_step_remainders=sample_clock is not None,
        )
        self.simulate_flight = simulate_flight
        self.zeno_window = float(zeno_window)
        self.zeno_max_events = int(zeno_max_events)
        if not (math.isfinite(rebound_speed) and rebound_speed >= 0):
            raise ValueError(
                f"rebound_speed must be a non-negative speed in m/s, not {rebound_speed}"
            )
        self.rebound_speed = float(rebound_speed)
        if max_calls_per_advance < 1:
            raise ValueError(
                f"max_calls_per_advance must be at least 1, not {max_calls_per_advance}"
            )
        self.max_calls_per_advance = int(max_calls_per_advance)
        self.record = record
        self.sample_clock = sample_clock
        # Sampled: the integrator holds the whole input (no feedback inside it), and the
        # controller is a numeric function evaluated at the sample instants.
        integrated = self.controller if sample_clock is None else PassiveController()
        self._reference: ReferenceTorque | None = (
            None
            if sample_clock is None
            else ReferenceTorque(biped, self.controller, compile=compile)
        )
        self._functions: dict[tuple[str, str], DomainFunctions] = build_domain_functions(
            biped, integrated, self.substeps_per_call, compile=compile
        )
        if os.environ.get("SLIPPERY_BIPED_SAMPLE_CHAINS", "1") == "0":
            samples_per_call = None
        self._chains: SampleChains | None = None
        if (
            self._reference is not None
            and sample_clock is not None
            and samples_per_call is not None
        ):
            self._chains = SampleChains(
                self._functions,
                self._reference,
                sample_clock,
                self.max_substep,
                samples_per_call,
                library_name="_".join(
                    part
                    for part in (
                        biped.mjmodel_name,
                        "chain",
                        type(self.controller).__name__,
                        getattr(self.controller, "phase", ""),
                        str(samples_per_call),
                    )
                    if part
                ),
                compile=compile,
            )
        self._interval_counts = {"chain": 0, "loop": 0}
        #: Per stance leg, the (low, high) torque limits in stance order (N m).
        self._stance_torque_limits = {
            leg: tuple(biped.torque_limits[biped.labellings[leg].actuator_order].T.copy())
            for leg in biped.leg_names
        }
        self._n = biped.n
        self._m = biped.tree.actuation.shape[1]
        self._parameters = np.asarray(self.controller.default_parameters(), dtype=float)
        self._integrated_parameters = self._parameters if sample_clock is None else np.zeros(0)
        #: The input held constant now, stance order (N m): the held input of :meth:`advance`,
        #: plus, under a sample clock, the reference torque of the last sample.
        self._held = np.zeros(self._m)
        #: Under a sample clock: the reference torque of the last sample, stance order (N m).
        self._reference_sample = np.zeros(self._m)
        self._impacts = 0  # impacts since reset (a sample clock restarts at each)
        #: Under a sample clock: the held input of the current advance, per motor (N m).
        self._held_per_motor = np.zeros(self._m)
        self._next_sample_s = math.inf  # s, when a sample clock takes its next sample
        self._starting = False
        self._x = np.zeros(2 * self._n + len(ACCOUNTS))
        self._time = 0.0
        self._stance = biped.leg_names[0]
        self._domain = Domain.STICK
        #: Per-foot modes in double support (stance foot, other foot), with each foot's mu and
        #: patch boundary ahead; in single support only the stance foot's entries are used.
        self._modes: FootModes = (Domain.STICK, Domain.FLIGHT)
        self._mu_feet = np.full(2, self.friction.default_mu)
        self._boundaries = np.full(2, _FAR)
        self._stepper.guards = np.ones(len(self._domain_functions().guards))
        self._impact_loss = 0.0
        self._log_book = EventLog(zeno_window, zeno_max_events)
        self._fault: Fault | None = None
        self._recorder = TrajectoryRecorder(self._n, record)
        self._is_reset = False
        #: The ``observe`` function that holds its outputs at the current state, if one does
        #: (set at the end of an advance, cleared by anything that changes the state).
        self._observed: CompiledFunction | None = None

    # ----------------------------------------------------------------- state and accessors

    @property
    def time(self) -> float:
        return self._time

    @property
    def q(self) -> np.ndarray:
        """Generalised coordinates, MuJoCo dof order (a copy)."""
        return self._x[: self._n].copy()

    @property
    def qd(self) -> np.ndarray:
        return self._x[self._n : 2 * self._n].copy()

    @property
    def stance_leg(self) -> str:
        return self._stance

    @property
    def swing_leg(self) -> str:
        return self.biped.labellings[self._stance].swing_leg

    @property
    def domain(self) -> Domain:
        return self._domain

    @property
    def foot_modes(self) -> FootModes:
        """What each foot does, (stance foot, other foot): ``STICK``, a slip domain, or ``FLIGHT``
        for a foot off the ground."""
        if self._domain is Domain.DOUBLE:
            return self._modes
        if self._domain is Domain.FLIGHT:
            return _AIRBORNE
        return (self._domain, Domain.FLIGHT)

    @property
    def mu(self) -> float:
        """Friction coefficient under the stance foot."""
        return float(self._mu_feet[0])

    @property
    def _mu(self) -> float:
        return float(self._mu_feet[0])

    @_mu.setter
    def _mu(self, value: float) -> None:
        self._mu_feet[0] = value

    @property
    def _boundary(self) -> float:
        return float(self._boundaries[0])

    @_boundary.setter
    def _boundary(self, value: float) -> None:
        self._boundaries[0] = value

    @property
    def fault(self) -> Fault | None:
        return self._fault

    @property
    def events(self) -> list[Event]:
        """Every event since the last reset, in order."""
        return list(self._log_book.events)

    @property
    def sample_interval_counts(self) -> dict[str, int]:
        """Under a sample clock, the held-input intervals since reset taken by compiled chains
        (``"chain"``) and by the Python loop (``"loop"``, every event among them)."""
        return dict(self._interval_counts)

    @property
    def totals(self) -> dict[str, float]:
        """Running integrals since reset (see :data:`.integrator.ACCOUNTS`) and impact losses."""
        values = dict(zip(ACCOUNTS, self._x[2 * self._n :].tolist(), strict=True))
        values["impact_loss"] = self._impact_loss
        return values

    @property
    def controller_parameters(self) -> np.ndarray:
        return self._parameters.copy()

    @controller_parameters.setter
    def controller_parameters(self, values: np.ndarray) -> None:
        values = np.asarray(values, dtype=float).ravel()
        if values.size != self.controller.parameter_count:
            raise ValueError(
                f"the controller takes {self.controller.parameter_count} parameters, "
                f"got {values.size}"
            )
        if not np.all(np.isfinite(values)):
            raise ValueError("controller parameters must be finite")
        self._parameters = values
        self._observed = None
        if self._reference is None:
            self._integrated_parameters = values
        else:
            self._reference.set_parameters(values)

    def stance_coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) in the paper's stance order."""
        labelling = self.biped.labellings[self._stance]
        return labelling.to_stance(self.q), labelling.to_stance(self.qd)

    def foot_position(self, leg: str) -> np.ndarray:
        return self.biped.evaluate(self.q, self.qd).feet[leg].position

    def energy(self) -> tuple[float, float]:
        """(kinetic, potential) mechanical energy now, J (rotor inertia included)."""
        terms = self.biped.evaluate(self.q, self.qd)
        return terms.kinetic_energy, terms.potential_energy

    def observe(self, held_input: np.ndarray | None = None) -> Observation:
        """Torques, contact force, guards and accelerations at the current state."""
        held = self._held if held_input is None else self._check_held(held_input)
        sample = None
        if self._reference is not None:  # the controller is not in the integrator: its sample
            low, high = self._stance_torque_limits[self._stance]
            sample = np.minimum(np.maximum(self._reference_sample, low), high)
        observe = self._functions[(self._stance, self._domain.kind)].observe
        if held_input is None and self._observed is observe:  # evaluated at the period's end
            return self._observation_of(observe, sample)
        return self._observe(self._domain, held, reference_torque=sample)

    def get_state(self) -> SimulatorState:
        """The full state of the simulation, to restore later with :meth:`set_state`."""
        return SimulatorState(
            state=self._x.copy(),
            time=self._time,
            step_size=self._stepper.step_length,
            held=self._held.copy(),
            reference_sample=self._reference_sample.copy(),
            held_per_motor=self._held_per_motor.copy(),
            next_sample_s=self._next_sample_s,
            stance_leg=self._stance,
            domain=self._domain,
            modes=self._modes,
            mu_feet=self._mu_feet.copy(),
            boundaries=self._boundaries.copy(),
            guards=self._stepper.guards.copy(),
            impact_loss=self._impact_loss,
            friction=self.friction,
            parameters=self._parameters.copy(),
            events=tuple(self._log_book.events),
            recent_events=self._log_book.recent,
            fault=self._fault,
            separating=self._stepper.separating,
            stalled=self._stepper.stalls,
            last_handled_time=self._stepper.last_event_time,
            is_reset=self._is_reset,
        )

    def set_state(self, state: SimulatorState) -> None:
        """Continue from a state taken by :meth:`get_state` (of this or an identical simulator).

        The trajectory recording, if any, restarts at the restored state.
        """
        if state.state.shape != self._x.shape or state.parameters.shape != self._parameters.shape:
            raise ValueError("the state belongs to a simulator of another model or controller")
        self._observed = None
        self._x = state.state.copy()
        self._time, self._stepper.step_length = state.time, state.step_size
        self._held = state.held.copy()
        self._reference_sample = state.reference_sample.copy()
        self._held_per_motor = state.held_per_motor.copy()
        self._next_sample_s = state.next_sample_s
        self._stance, self._domain, self._modes = state.stance_leg, state.domain, state.modes
        self._mu_feet, self._boundaries = state.mu_feet.copy(), state.boundaries.copy()
        self._stepper.guards = state.guards.copy()
        self._impact_loss = state.impact_loss
        self.friction = state.friction
        self.controller_parameters = state.parameters
        self._log_book.restore(list(state.events), state.recent_events)
        self._fault = state.fault
        stepper = self._stepper
        stepper.separating, stepper.stalls = state.separating, state.stalled
        stepper.last_event_time, self._is_reset = state.last_handled_time, state.is_reset
        self._recorder.clear()
        self._record_sample()

    # ----------------------------------------------------------------- starting

    def reset(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        stance_leg: str,
        *,
        time: float = 0.0,
        flight: bool = False,
    ) -> list[Event]:
        """Start from (q, qd) (MuJoCo order) with ``stance_leg`` on the ground.

        The stance foot must touch the ground with zero normal velocity; it sticks if its
        tangential velocity is zero and the stick forces lie in the friction cone, and otherwise
        slides (or a fault is reported if no consistent motion exists, e.g. Painleve). The other
        foot is either above the ground, or on it at rest vertically (a double-support start).
        With ``flight=True`` both feet must be in the air. Returns the events taken at the start.
        """
        q, qd = self._check_state(q, qd)
        if stance_leg not in self.biped.labellings:
            raise ValueError(f"unknown stance leg {stance_leg!r}: one of {self.biped.leg_names}")
        self._begin(q, qd, stance_leg, time)
        feet = self.biped.evaluate(q, qd).feet
        stance, swing = feet[stance_leg], feet[self.swing_leg]
        if flight:
            if min(stance.position[1], swing.position[1]) <= 0:
                raise ValueError("a flight start needs both feet above the ground")
            self._domain = Domain.FLIGHT
            if self._reference is not None:
                self._sample(Domain.FLIGHT)
            self._refresh_guards()
            self._starting = False
            return self._log_book.take_pending()
        if abs(stance.position[1]) > _GROUND_TOL or abs(stance.velocity[1]) > _GROUND_TOL:
            raise ValueError(
                f"the stance foot must be on the ground at rest vertically: height "
                f"{stance.position[1]:.3e} m, vertical velocity {stance.velocity[1]:.3e} m/s"
            )
        both = abs(swing.position[1]) <= _GROUND_TOL and abs(swing.velocity[1]) <= _GROUND_TOL
        if not both:
            self._check_swing_clear(swing.position[1], swing.velocity[1])
        sliding = abs(stance.velocity[0]) > _GROUND_TOL
        self._mu = self.friction.mu_at(stance.position[0])
        with contextlib.suppress(_Halt):  # a fault at the start: reported, the state kept
            if self._reference is not None:  # a start is a sample instant
                self._sample(self._domain_of(stance.velocity[0]))
            if both:
                self._mu_feet[1] = self.friction.mu_at(swing.position[0])
                self._domain = Domain.DOUBLE
                self._modes = (
                    self._domain_of(stance.velocity[0]),
                    self._domain_of(swing.velocity[0]),
                )
                self._resolve_contacts(stopped=None, always_log=False)
            elif not sliding:
                self._resolve_at_rest(Domain.STICK, smooth_edge=False)
            else:
                sliding_domain = Domain.slip(int(np.sign(stance.velocity[0])))
                self._enter(sliding_domain, Domain.STICK, log_edge=False)
        self._starting = False
        return self._log_book.take_pending()

    def reset_at_touchdown(
        self, q: np.ndarray, qd_minus: np.ndarray, stance_leg: str, *, time: float = 0.0
    ) -> list[Event]:
        """Start at the instant the swing foot lands, and apply the impact law under this mu.

        (q, qd_minus) is the pre-impact state with ``stance_leg`` the old stance leg; the new
        stance leg after the impact is the other one. This is how a gait is started on ground of
        any friction: a slippery gait's sliding post-impact state is no valid start on dry ground.
        """
        q, qd_minus = self._check_state(q, qd_minus)
        if stance_leg not in self.biped.labellings:
            raise ValueError(f"unknown stance leg {stance_leg!r}: one of {self.biped.leg_names}")
        self._begin(q, qd_minus, stance_leg, time)
        swing = self.biped.evaluate(q, qd_minus).feet[self.swing_leg]
        if abs(swing.position[1]) > 1e-6 or swing.velocity[1] >= 0:
            raise ValueError(
                "reset_at_touchdown needs the swing foot on the ground and moving down: height "
                f"{swing.position[1]:.3e} m, vertical velocity {swing.velocity[1]:.3e} m/s"
            )
        self._domain = Domain.STICK
        self._mu = self.friction.mu_at(self.foot_position(stance_leg)[0])
        with contextlib.suppress(_Halt):
            self._touchdown(self.swing_leg)
        self._starting = False
        return self._log_book.take_pending()

    def _begin(self, q: np.ndarray, qd: np.ndarray, stance_leg: str, time: float) -> None:
        self._observed = None
        self._x = np.concatenate([q, qd, np.zeros(len(ACCOUNTS))])
        self._time = float(time)
        self._stepper.restart()  # a run must not depend on the step size of the last one
        self._held = np.zeros(self._m)
        self._reference_sample = np.zeros(self._m)
        self._impacts = 0
        self._boundaries[:] = _FAR
        self._mu_feet[:] = self.friction.default_mu
        self._stance = stance_leg
        self._domain = Domain.STICK
        self._modes = (Domain.STICK, Domain.FLIGHT)
        self._impact_loss = 0.0
        self._log_book.clear()
        self._fault = None
        self._recorder.clear()
        self._is_reset = True
        self._interval_counts = {"chain": 0, "loop": 0}
        self._starting = True  # until the start is decided (a start is a sample instant)
        self._held_per_motor = np.zeros(self._m)
        self._next_sample_s = self._time  # a start is a sample instant
        self._record_sample()

    # ----------------------------------------------------------------- advancing

    def advance(self, duration: float, held_input: np.ndarray | None = None) -> AdvanceResult:
        """Simulate ``duration`` seconds with ``held_input`` (stance order, N m) held constant.

        Without a sample clock, ``held_input`` is held in stance order (it follows the legs when
        they are relabelled) and the controller acts continuously. Under a sample clock it is
        held per motor, added at every sample to the controller's torque of that sample.
        Stops early, with ``result.fault`` set, if a physics fault ends the simulation.
        """
        if not self._is_reset:
            raise RuntimeError("call reset() before advance()")
        if self._fault is not None:
            raise SimulationFault(f"the simulation has ended: {self._fault}")
        if not (math.isfinite(duration) and duration >= 0):
            raise ValueError(f"duration must be a non-negative number of seconds, not {duration}")
        held = self._check_held(held_input)
        self._observed = None
        start_time, start_accounts = self._time, self._x[2 * self._n :].copy()
        start_loss = self._impact_loss
        end_time = self._time + duration
        self._calls = 0
        with contextlib.suppress(_Halt):
            if self.sample_clock is None:
                self._held = held
                self._run_until(end_time, duration)
            else:
                self._run_sampled(end_time, duration, held)
        if self._fault is None:
            self._time = end_time  # absorb round-off of the substep sums
        delta = self._x[2 * self._n :] - start_accounts
        return AdvanceResult(
            events=self._log_book.take_pending(),
            duration=self._time - start_time,
            impact_loss=self._impact_loss - start_loss,
            fault=self._fault,
            **dict(zip(ACCOUNTS, delta.tolist(), strict=True)),
        )

    def _run_until(self, end_time: float, duration: float, *, until_impact: bool = False) -> None:
        """Integrate to ``end_time`` with the held input as it is (or to the first impact)."""
        impacts = self._impacts
        while self._fault is None and not reached(self._time, end_time):
            self._calls += 1
            if self._calls > self.max_calls_per_advance:
                self._set_fault(
                    "substep_budget",
                    f"{self.max_calls_per_advance} integration calls did not finish the "
                    f"{duration:.3g} s asked for (stopped at t = {self._time:.9f} s)",
                )
            self._integrate_until(end_time)
            if until_impact and self._impacts != impacts:
                return

    def _run_sampled(self, end_time: float, duration: float, held: np.ndarray) -> None:
        """Samples of the controller until ``end_time``, each held until the next.

        The clock runs across calls: the next sample is due one period after the last, which
        was taken at the start or at the last impact (:meth:`_impact` samples at once and
        restarts the clock), so the motion after a touchdown depends on the post-impact state
        alone, however the caller splits time into calls. A new held input (an action) takes
        effect at once, added to the reference torque of the sample being held."""
        clock = self.sample_clock
        assert clock is not None
        self._held_per_motor = self._to_motors(held)
        self._held = self._reference_sample + self._held_per_motor[self._actuator_order()]
        if clock.is_due(self._next_sample_s, self._time):
            self._sample(self.foot_modes[0])
        settled = False  # whether the contact modes are known to hold under the held input
        while self._fault is None and not reached(self._time, end_time):
            # The event-free intervals ahead in one compiled call. Its first interval checks what
            # settling would (the guards under the new input), so it runs before settling.
            if self._run_chain(end_time):
                if self._fault is not None or reached(self._time, end_time):
                    break
                self._sample(self.foot_modes[0])  # it stopped at a sample instant
                settled = False
            # What the chain cannot take: an event, a mode decision, a shorter step.
            if not settled:
                self._settle_contacts()
            stop = clock.interval_end(self._next_sample_s, end_time)
            self._run_until(stop, duration, until_impact=clock.resample_at_impact)
            self._interval_counts["loop"] += 1
            settled = True
            if self._fault is None and clock.is_due(self._next_sample_s, self._time):
                self._sample(self.foot_modes[0])
                settled = False
        if self._fault is None and clock.is_due(self._next_sample_s, self._time):
            self._sample(self.foot_modes[0])  # (a chain that ended at a sample instant)
            if self._settle_contacts():
                # Nothing changes the state before the next advance: an observation before it
                # (the env's, after every period) reads these outputs rather than evaluating.
                self._observed = self._functions[(self._stance, self._domain.kind)].observe

    def _run_chain(self, end_time: float) -> bool:
        """The event-free sample intervals ahead in one compiled call (:mod:`.sample_chain`);
        False if it took none (an event, or a state the chain does not cover, is next)."""
        if (
            self._chains is None
            or self._domain.kind not in CHAIN_KINDS
            or self._recorder.enabled
            or self._stepper.separating
        ):
            return False
        residual = self._held_per_motor[self._actuator_order()]
        run = self._chains.run(
            (self._stance, self._domain.kind),
            self._load_inputs,
            state=self._x,
            tolerance=self.tolerance,
            time=self._time,
            end_time=end_time,
            next_sample_s=self._next_sample_s,
            step_length=self._stepper.step_length,
            reference=self._reference_sample,
            residual=residual,
            mu=self._mu,
            reference_mode=self._reference_mode(self.foot_modes[0]),
        )
        if run is None:
            return False
        self._x, self._time = run.state, run.time
        self._interval_counts["chain"] += run.intervals
        self._stepper.guards, self._stepper.step_length = run.guards, run.step_length
        self._reference_sample, self._next_sample_s = run.reference, run.next_sample_s
        self._held = run.reference + residual
        return True

    @staticmethod
    def _reference_mode(stance_mode: Domain) -> tuple[str, float]:
        """The reference's view of the stance foot's contact mode: its name (sticking, also
        for the stick-like modes of double support; slipping; in the air) and sigma."""
        mode = stance_mode.kind if stance_mode.kind in ("slip", "flight") else "stick"
        return mode, float(stance_mode.slip_direction or 1)

    def _sample(self, stance_mode: Domain) -> None:
        """The controller's torque now, from the state and the stance foot's contact mode
        (sticking, slipping or in the air), held with the held input per motor from here on,
        until the next sample one period later."""
        assert self._reference is not None and self.sample_clock is not None
        mode, sigma = self._reference_mode(stance_mode)
        q, qd = self._x[: self._n], self._x[self._n : 2 * self._n]
        reference = self._reference(self._stance, q, qd, self._mu, mode, sigma)
        if not np.all(np.isfinite(reference)):
            self._set_fault("non_finite", f"the sampled reference torque is {reference.tolist()}")
        self._reference_sample = reference
        self._held = reference + self._held_per_motor[self._actuator_order()]
        self._next_sample_s = self._time + self.sample_clock.period_s

    def _settle_contacts(self) -> bool:
        """After a new sample: decide the contact modes again if the new input leaves the
        current ones (a cone or normal-force guard not positive): the contact problem now has
        a known input. True if they hold: the domain's ``observe`` function then holds its
        outputs at the current state and input."""
        kind = self._domain.kind
        observe = self._functions[(self._stance, kind)].observe
        self._load_inputs(observe, self._x, 0.0)
        observe.evaluate()
        guards = observe.res.guards
        if (guards[_INPUT_GUARD_MASKS[kind]] <= 0).any():
            self._resolve_contacts(stopped=None, always_log=False)
            return False
        self._stepper.guards = guards.copy()
        return True

    def _integrate_until(self, end_time: float) -> None:
        """One compiled call towards ``end_time`` (:class:`.stepping.EventStepper`), then the
        transition of the guard that reached zero in it, if one did."""
        outcome = self._stepper.advance(
            self._domain_functions(), self._load_inputs, self._x, self._time, end_time
        )
        if self._recorder.enabled and outcome.substeps.shape[1]:  # (off the hot path)
            self._recorder.steps(
                outcome.start_time,
                outcome.step_length,
                outcome.substeps,
                self._stance,
                self._domain,
                self._to_motors(self._held),
            )
        self._x, self._time = outcome.state.copy(), outcome.time
        if outcome.fault is not None:
            reason, detail = outcome.fault
            if reason == "step_underflow":
                detail += f" (contact force {self.observe().contact_force} N)"
            self._set_fault(reason, detail)
        if outcome.located:
            self._record_sample()
        if outcome.guard is not None:
            if self._unseen_slide(outcome.guard) and self._settle_unseen_slide(end_time):
                return
            self._handle(outcome.guard)

    def _unseen_slide(self, slot: GuardSlot) -> bool:
        """A slide entered from rest at this very instant stops again at once: its acceleration
        is zero to round-off, so no step, however short, sees the foot move."""
        if slot.guard is not Guard.STOP or self._domain.kind != "slip":
            return False
        events = self._log_book.events
        if (
            not events
            or events[-1].time != self._time
            or events[-1].domain_after is not self._domain
        ):
            return False
        velocity = self.biped.evaluate(self.q, self.qd).feet[self._stance].velocity[0]
        return abs(float(velocity)) <= _GROUND_TOL

    def _settle_unseen_slide(self, end_time: float) -> bool:
        """The limit of a slide that cannot be seen to start (:meth:`_unseen_slide`).

        Left alone, the slide stops at once, the foot at rest slides again, and the events
        accumulate at one instant (``zeno``). At rest with zero slip acceleration the stick
        solution lies on the cone boundary: sticking and slipping give the same motion there,
        and the sequence converges to whichever of the two stays consistent as time goes on
        (the Filippov solution). Both are tried over a probe of ``_SLIDE_PROBE_S``, sticking first
        (static friction), each kept only if every guard of its domain is positive at the end;
        the probe, far shorter than any time scale of the robot, becomes the first step of the
        mode kept. False (neither mode holds over the probe: the fault stands) leaves the state
        untouched."""
        probe = min(_SLIDE_PROBE_S, end_time - self._time)
        if probe <= 0:
            return False
        before = self._snapshot()
        for domain in (Domain.STICK, self._domain):
            step = self._functions[(self._stance, domain.kind)].step
            self._load_inputs(step, self._x, probe, domain)
            step.evaluate()
            res = step.res
            if not (np.all(np.isfinite(res.x_next)) and res.error[0] <= 1.0):
                continue
            if not (res.guards > 0).all():
                continue
            self._x, self._time = res.x_next.copy(), self._time + probe
            if domain is not self._domain:
                self._domain = domain
                self._log(before, edge_name(before.domain, domain, impact=False))
            self._stepper.guards = res.guards.copy()
            self._record_sample()
            return True
        return False

    def _handle(self, slot: GuardSlot) -> None:
        """Take the transition of the guard that reached zero (see the module docstring)."""
        guard, domain = slot.guard, self._domain
        if guard is Guard.PAINLEVE:
            if domain is Domain.DOUBLE:
                self._set_fault("painleve", "det A of the two-contact slip problem reached zero")
            self._set_fault("painleve", "J_z D^-1 Jt^T reached zero during slip")
        elif domain is Domain.DOUBLE:
            assert slot.foot is not None  # every other double-support guard is a foot's
            if guard is Guard.PATCH:
                self._cross_patch_double(slot.foot)
            self._resolve_contacts(
                stopped=slot.foot if guard is Guard.STOP else None,
                always_log=False,
                forced={slot.foot: _FORCED_MODES[guard]} if guard in _FORCED_MODES else None,
            )
        elif guard in (Guard.SLIP_BACKWARD, Guard.SLIP_FORWARD):
            # Continuity: at the cone boundary the slip solution equals the stick solution.
            self._enter(_FORCED_MODES[guard], domain)
        elif guard is Guard.STOP:
            self._resolve_at_rest(domain, smooth_edge=True)
        elif guard is Guard.LIFTOFF:
            self._liftoff(domain)
        elif guard is Guard.TOUCHDOWN:
            self._touchdown(self.swing_leg)
        elif guard is Guard.STANCE_TOUCHDOWN:
            self._touchdown(self._stance)
        elif guard is Guard.PATCH:
            self._cross_patch()
        else:  # pragma: no cover - every Guard is handled above
            raise AssertionError(f"unhandled guard {slot.name!r} in {domain}")

    # ----------------------------------------------------------------- transitions

    def _enter(self, domain: Domain, before: Domain, *, log_edge: bool = True) -> None:
        """Enter ``domain`` by a smooth transition (state unchanged) after checking consistency."""
        state_before = self._snapshot()
        previous = (self._domain, self._mu, self._boundary)
        self._domain = domain
        if domain.kind == "slip":
            foot_x = self.friction.just_ahead(self._foot_x(), domain.slip_direction)
            self._mu = self.friction.mu_at(foot_x)
            self._set_boundary_ahead(foot_x)
            observation = self._observe(domain, self._held)
            painleve = observation.guards[PAINLEVE_GUARD]
            if not np.all(np.isfinite(observation.qdd)) or painleve <= 0:
                mu = self._mu
                self._domain, self._mu, self._boundary = previous  # the entry did not happen
                self._check_finite(observation)
                self._set_fault(
                    "painleve",
                    f"entering slip (sigma = {domain.slip_direction:+d}) with "
                    f"J_z D^-1 Jt^T = {painleve:.3e} <= 0 at mu = {mu}",
                )
            if observation.contact_force[1] <= 0:  # with J_z D^-1 Jt^T > 0: the foot lifts
                # from the slip it was already in (a start, a slipping impact), or from stick
                origin = domain if not log_edge or before is domain else before
                self._domain, self._mu, self._boundary = previous
                self._domain = origin
                self._liftoff(origin)
                return
        if log_edge and before is not domain:
            self._log(state_before, edge_name(before, domain, impact=False))
        self._refresh_guards()

    def _resolve_at_rest(self, before: Domain, *, smooth_edge: bool) -> None:
        """The stance foot is at rest on the ground: stick, slide the way it must, or lift off.

        Decides ``s->0`` against ``s->s`` (slip reversal) when a slip velocity reaches zero, and
        checks a start or a post-impact state, through :func:`.decisions.choose_contact_modes`
        (which also sees the other foot if it rests on the ground: then double support may follow).
        """
        self._domain = Domain.STICK if before is Domain.FLIGHT else before  # the foot is down
        self._resolve_contacts(
            stopped=0, always_log=smooth_edge, origin=before if smooth_edge else Domain.STICK
        )

    def _resolve_contacts(
        self,
        *,
        stopped: int | None,
        always_log: bool,
        origin: Domain | None = None,
        forced: dict[int, Domain] | None = None,
    ) -> None:
        """Decide every foot's mode at the current state and carry the decision out.

        ``stopped`` is the foot (0 stance, 1 other) whose slip velocity has just reached zero
        (its tangential velocity is removed first). A foot takes part if it is on the ground: the
        stance foot outside flight, the other foot in double support or when it rests at ground
        level. The edge is logged when the modes change, or always with ``always_log`` (``s->0``
        and ``s->s`` keep their names even where the vertex labels agree).
        """
        state_before = self._snapshot()
        if origin is not None:  # the edge is logged as leaving ``origin``
            modes = state_before.modes if origin is Domain.DOUBLE else (origin, Domain.FLIGHT)
            state_before = replace(state_before, domain=origin, modes=modes)
        legs = (self._stance, self.swing_leg)
        terms = self.biped.evaluate(self.q, self.qd)
        feet = [terms.feet[leg] for leg in legs]
        on_ground = (
            self._domain is not Domain.FLIGHT,
            self._domain is Domain.DOUBLE
            or (
                self._domain is not Domain.FLIGHT
                and abs(feet[1].position[1]) <= _GROUND_TOL
                and abs(feet[1].velocity[1]) <= _GROUND_TOL
            ),
        )
        self._project_to_contacts(terms, on_ground, stopped)
        feet = [self.biped.evaluate(self.q, self.qd).feet[leg] for leg in legs]
        velocity = tuple(float(foot.velocity[0]) for foot in feet)
        mu = tuple(
            float(
                self.friction.mu_at(
                    self.friction.just_ahead(foot.position[0], self._domain_of(v).slip_direction)
                )
            )
            for foot, v in zip(feet, velocity, strict=True)
        )
        self._mu_feet[:] = mu
        self._check_finite(
            self._observe(Domain.STICK if on_ground[0] else Domain.FLIGHT, self._held)
        )
        decision = choose_contact_modes(
            self._solve_contacts,
            on_ground,
            velocity,  # type: ignore[arg-type]
            mu,  # type: ignore[arg-type]
            forced,
        )
        if isinstance(decision, Verdict):
            self._set_fault(decision.reason, decision.detail)
        self._carry_out(decision, state_before, always_log=always_log)

    def _carry_out(self, modes: FootModes, state_before: _Snapshot, *, always_log: bool) -> None:
        """Enter the decided modes (relabelling if only the other foot stays on the ground)."""
        stance_mode, other_mode = modes
        if stance_mode is Domain.FLIGHT and other_mode is not Domain.FLIGHT:
            self._relabel(self.swing_leg)  # the foot left on the ground is the stance foot
            self._mu_feet[:] = self._mu_feet[::-1].copy()
            modes = (other_mode, Domain.FLIGHT)
            stance_mode, other_mode = modes
        if modes == _AIRBORNE:
            if not self.simulate_flight:
                self._set_fault("liftoff", "the stance foot's normal force reached zero")
            domain = Domain.FLIGHT
        elif other_mode is Domain.FLIGHT:
            domain = stance_mode
        else:
            domain = Domain.DOUBLE
        self._domain = domain
        self._modes = modes if domain is Domain.DOUBLE else (stance_mode, Domain.FLIGHT)
        for foot, mode in enumerate(self.foot_modes):
            self._boundaries[foot] = _FAR
            if mode.kind == "slip":
                x = float(self.foot_position((self._stance, self.swing_leg)[foot])[0])
                x = self.friction.just_ahead(x, mode.slip_direction)
                boundary = self.friction.next_boundary(x, mode.slip_direction)
                self._boundaries[foot] = float(np.clip(boundary, -_FAR, _FAR))
        before = (state_before.domain, state_before.modes)
        if (
            always_log
            or before != (domain, self.foot_modes)
            or state_before.stance_leg != self._stance
        ):
            edge = edge_name(
                state_before.domain,
                domain,
                impact=False,
                modes_before=state_before.modes,
                modes_after=self.foot_modes,
            )
            self._log(state_before, edge)
        self._refresh_guards()

    def _solve_contacts(self, modes: FootModes) -> ContactOutcome:
        """The contact problem in ``modes`` (stance foot first) at the current state, all under
        the current labelling of the legs (the torques the controller applies now)."""
        observation = self._observe(Domain.DOUBLE, self._held, modes=modes)
        return ContactOutcome(
            modes,
            observation.contact_forces,
            observation.feet_acceleration,
            observation.guards[DOUBLE_PAINLEVE_GUARD],
            observation.torque,
        )

    def _liftoff(self, before: Domain) -> None:
        state_before = self._snapshot()
        if not self.simulate_flight:
            self._set_fault("liftoff", "the stance foot's normal force reached zero")
        self._domain = Domain.FLIGHT
        self._log(state_before, edge_name(before, Domain.FLIGHT, impact=False))
        self._refresh_guards()

    def _cross_patch(self) -> None:
        state_before = self._snapshot()
        sigma = self._domain.slip_direction
        crossed = self._boundary
        self._mu = self.friction.mu_beyond(crossed, sigma)
        self._set_boundary_ahead(crossed)
        self._log(state_before, "patch")
        observation = self._observe(self._domain, self._held)
        if observation.guards[PAINLEVE_GUARD] <= 0:
            self._set_fault("painleve", f"J_z D^-1 Jt^T <= 0 on ground with mu = {self._mu}")
        elif observation.contact_force[1] <= 0:
            self._liftoff(self._domain)
        else:
            self._refresh_guards()

    def _cross_patch_double(self, foot: int) -> None:
        """A slipping foot in double support reaches ground of another friction."""
        state_before = self._snapshot()
        crossed = float(self._boundaries[foot])
        sigma = self._modes[foot].slip_direction
        self._mu_feet[foot] = self.friction.mu_beyond(crossed, sigma)
        self._boundaries[foot] = float(
            np.clip(self.friction.next_boundary(crossed, sigma), -_FAR, _FAR)
        )
        self._log(state_before, "patch")

    def _touchdown(self, landing_leg: str) -> None:
        """``landing_leg`` reaches the ground: an impact if it moves down, else a grazing contact.

        An impact is decided by :func:`.decisions.choose_impact` (the other foot separates or
        stays on the ground, sticking or sliding); the legs are then relabelled so that the
        landing foot is the stance foot. A grazing foot (normal velocity zero or up) gets no
        impulse: if it rests at ground level, the contact problem decides whether it bears load.
        """
        terms = self.biped.evaluate(self.q, self.qd)
        landing = terms.feet[landing_leg]
        if not is_grazing(float(landing.velocity[1])):
            self._impact(landing_leg, terms)
            return
        foot = 0 if landing_leg == self._stance else 1
        rising = landing.velocity[1] > _GROUND_TOL or (
            self._observe(self._domain, self._held).feet_acceleration[foot, 1] > 0
        )
        if rising:  # it leaves again at once: no contact, no event
            self._refresh_guards()
            guard = GuardSlot(Guard.TOUCHDOWN if foot == 1 else Guard.STANCE_TOUCHDOWN)
            index = self._domain_functions().guards.index(guard)
            self._stepper.separating = self._stepper.separating | {index}
        elif self._domain is Domain.FLIGHT:  # resting on the ground and pressing: single support
            self._relabel(landing_leg)
            self._domain = Domain.STICK  # (on the ground now; it may slide)
            self._mu = self.friction.mu_at(landing.position[0])
            self._resolve_contacts(stopped=None, always_log=True, origin=Domain.FLIGHT)
        else:  # resting on the ground beside the stance foot: the contact problem decides
            self._resolve_contacts(stopped=None, always_log=False)

    def _impact(self, landing_leg: str, terms) -> None:
        state_before = self._snapshot()
        before, modes_before = self._domain, self.foot_modes
        other_leg = next(leg for leg in self.biped.leg_names if leg != landing_leg)
        landing, other = terms.feet[landing_leg], terms.feet[other_leg]
        mu_landing = self.friction.mu_at(landing.position[0])
        mu_other = self.friction.mu_at(other.position[0])
        qd = self.qd
        outcome = choose_impact(
            terms.mass_matrix,
            (landing.jacobian, other.jacobian),
            qd,
            (mu_landing, mu_other),
            # in flight, the other foot may reach the ground at the same instant
            other_on_ground=before is not Domain.FLIGHT or abs(other.position[1]) <= _GROUND_TOL,
        )
        if isinstance(outcome, Verdict):
            if not np.all(np.isfinite(qd)):
                self._set_fault("non_finite", f"the impact of the {landing_leg} foot is not finite")
            self._set_fault(
                outcome.reason,
                f"impact of the {landing_leg} foot: {outcome.detail}",
                mu_by_leg={landing_leg: mu_landing, other_leg: mu_other},
            )
        self._x[self._n : 2 * self._n] = outcome.qd_plus
        self._impact_loss += state_before.kinetic_energy - self.energy()[0]
        self._impacts += 1
        self._relabel(landing_leg)
        self._mu_feet[:] = (mu_landing, mu_other)
        landing_mode, other_mode = outcome.modes
        if self.sample_clock is not None and (
            self.sample_clock.resample_at_impact or self._starting
        ):
            # The first sample of the step, before the new stance foot's mode is decided under
            # it: from the post-impact state, in the mode the impact left the foot in.
            self._sample(landing_mode)
        rebound = float(other.jacobian[1] @ outcome.qd_plus)
        if (
            other_mode is Domain.FLIGHT
            and before is not Domain.FLIGHT
            and rebound < self.rebound_speed
        ):
            # The other foot would leave so slowly that it lands again at once, and again: the
            # chattering sequence converges to double support, which is taken at once.
            self._project_to_contacts(self.biped.evaluate(self.q, self.qd), (True, True), None)
            other_velocity = float(self.biped.evaluate(self.q, self.qd).feet[other_leg].velocity[0])
            other_mode = self._domain_of(other_velocity)
            outcome = ImpactOutcome((landing_mode, other_mode), outcome.impulses, self.qd)
        if other_mode is Domain.FLIGHT:
            self._domain = landing_mode
            impulse = (float(outcome.impulses[0, 0]), float(outcome.impulses[0, 1]))
            self._log(
                state_before,
                edge_name(before, landing_mode, impact=True, modes_before=modes_before),
                impulse=impulse,
            )
            if landing_mode is Domain.STICK:
                self._resolve_at_rest(Domain.STICK, smooth_edge=False)
            else:
                self._enter(landing_mode, landing_mode)
            return
        self._domain, self._modes = Domain.DOUBLE, outcome.modes
        impulse = (float(outcome.impulses[0, 0]), float(outcome.impulses[0, 1]))
        self._log(
            state_before,
            edge_name(
                before,
                Domain.DOUBLE,
                impact=True,
                modes_before=modes_before,
                modes_after=outcome.modes,
            ),
            impulse=impulse,
        )
        self._resolve_contacts(stopped=None, always_log=False)

    # ----------------------------------------------------------------- helpers

    def _actuator_order(self, stance_leg: str | None = None) -> np.ndarray:
        """The motor of each stance-order input (MuJoCo actuator indices)."""
        return self.biped.labellings[
            self._stance if stance_leg is None else stance_leg
        ].actuator_order

    def _to_motors(self, stance_ordered: np.ndarray) -> np.ndarray:
        return self.biped.labellings[self._stance].torques_to_mujoco(stance_ordered)

    def _relabel(self, stance_leg: str) -> None:
        """Make ``stance_leg`` the stance leg. A continuous controller's held input stays in
        stance order (it follows the roles); a sampled one's stays on its motors until the next
        sample, as on a robot."""
        if stance_leg == self._stance:
            return
        if self._reference is not None:
            held, sample = self._to_motors(self._held), self._to_motors(self._reference_sample)
            order = self._actuator_order(stance_leg)
            self._held, self._reference_sample = held[order], sample[order]
        self._stance = stance_leg

    @staticmethod
    def _domain_of(tangential_velocity: float) -> Domain:
        if abs(tangential_velocity) <= _GROUND_TOL:
            return Domain.STICK
        return Domain.slip(int(np.sign(tangential_velocity)))

    def _domain_functions(self, domain: Domain | None = None) -> DomainFunctions:
        domain = self._domain if domain is None else domain
        return self._functions[(self._stance, domain.kind)]

    def _load_inputs(
        self,
        function,
        state: np.ndarray,
        h: float,
        domain: Domain | None = None,
        held: np.ndarray | None = None,
        modes: FootModes | None = None,
        mu: float | None = None,
    ) -> None:
        """Fill a compiled function's inputs, by name, for ``domain`` (default: the current one)."""
        domain = self._domain if domain is None else domain
        arg = function.arg
        arg.x[:] = state
        arg.v[:] = self._held if held is None else held
        arg.p[:] = self._integrated_parameters
        if domain is Domain.DOUBLE:
            modes = self._modes if modes is None else modes
            arg.mu[:] = self._mu_feet
            arg.contact[:] = [mode is not Domain.FLIGHT for mode in modes]
            arg.stick[:] = [mode is Domain.STICK for mode in modes]
            arg.sigma[:] = [mode.slip_direction for mode in modes]
            current = modes == self._modes and self._domain is Domain.DOUBLE
            arg.x_b[:] = self._boundaries if current else [m.slip_direction * _FAR for m in modes]
        else:
            arg.mu[0] = self._mu if mu is None else mu
            arg.sigma[0] = domain.slip_direction
            arg.x_b[0] = self._boundary if domain is self._domain else domain.slip_direction * _FAR
        if h:
            arg.h[0] = h
            arg.tol[0] = self.tolerance
        elif hasattr(arg, "h"):
            arg.h[0] = 0.0
            arg.tol[0] = self.tolerance

    def _set_boundary_ahead(self, beyond: float) -> None:
        """The next friction-patch boundary strictly past ``beyond`` in the slip direction."""
        sigma = self._domain.slip_direction
        boundary = self.friction.next_boundary(beyond, sigma) if sigma else math.inf
        self._boundary = float(np.clip(boundary, -_FAR, _FAR)) if sigma else _FAR

    def _foot_x(self) -> float:
        return float(self.foot_position(self._stance)[0])

    def _observe(
        self,
        domain: Domain,
        held: np.ndarray,
        *,
        modes: FootModes | None = None,
        stance: str | None = None,
        mu: float | None = None,
        reference_torque: np.ndarray | None = None,
    ) -> Observation:
        """What the domain's ``observe`` function gives at the current state under ``held``;
        ``reference_torque`` replaces the one computed inside (a sampled reference's)."""
        observe = self._functions[(self._stance if stance is None else stance, domain.kind)].observe
        self._load_inputs(observe, self._x, 0.0, domain, held, modes=modes, mu=mu)
        observe.evaluate()
        return self._observation_of(observe, reference_torque)

    @staticmethod
    def _observation_of(
        observe: CompiledFunction, reference_torque: np.ndarray | None
    ) -> Observation:
        """The :class:`Observation` in ``observe``'s outputs (copies)."""
        res = observe.res
        return Observation(
            torque=res.torque.copy(),
            reference_torque=(
                res.reference_torque.copy() if reference_torque is None else reference_torque
            ),
            contact_forces=res.contact_forces.reshape(2, 2).copy(),
            guards=res.guards.copy(),
            qdd=res.qdd.copy(),
            feet_acceleration=res.feet_acceleration.reshape(2, 2).copy(),
        )

    def _check_finite(self, observation: Observation) -> None:
        """A fault if torques, forces or accelerations are NaN or infinite."""
        values = (observation.torque, observation.contact_forces, observation.qdd)
        if not all(np.all(np.isfinite(v)) for v in values):
            self._set_fault("non_finite", f"non-finite torque or acceleration: {observation}")

    def _refresh_guards(self) -> None:
        self._stepper.guards = self._observe(self._domain, self._held).guards

    def _project_to_contacts(
        self, terms, on_ground: tuple[bool, bool], stopped: int | None
    ) -> None:
        """Remove the grounded feet's residual velocities (~1e-13 m/s after an event) exactly:
        normal velocity of every grounded foot, tangential of a foot at rest (or just stopped)."""
        rows = []
        for foot, (leg, grounded) in enumerate(
            zip((self._stance, self.swing_leg), on_ground, strict=True)
        ):
            if not grounded:
                continue
            jac_x, jac_z = terms.feet[leg].jacobian
            rows.append(jac_z)
            if foot == stopped or abs(terms.feet[leg].velocity[0]) <= _GROUND_TOL:
                rows.append(jac_x)
        if not rows:
            return
        matrix = np.array(rows)
        _, qd_plus, _ = contact_impulse(terms.mass_matrix, matrix, matrix.T, self.qd)
        if np.all(np.isfinite(qd_plus)):  # (rows of two point feet are independent)
            kinetic_before = self.energy()[0]
            self._x[self._n : 2 * self._n] = qd_plus
            # an inelastic impulse like any other: what it removes is booked as impact loss
            self._impact_loss += kinetic_before - self.energy()[0]

    def _snapshot(self) -> _Snapshot:
        return _Snapshot(
            self._time,
            self.q,
            self.qd,
            self.energy()[0],
            self._stance,
            self._domain,
            self.foot_modes,
        )

    def _log(
        self,
        before: _Snapshot,
        edge: str | None,
        impulse: tuple[float, float] | None = None,
    ) -> None:
        if edge is None:
            return
        event = Event(
            time=before.time,
            edge=edge,
            domain_before=before.domain,
            domain_after=self._domain,
            stance_before=before.stance_leg,
            stance_after=self._stance,
            q_before=before.q,
            qd_before=before.qd,
            q_after=self.q,
            qd_after=self.qd,
            kinetic_energy_before=before.kinetic_energy,
            kinetic_energy_after=self.energy()[0],
            mu=self._mu,
            impulse=impulse,
            totals=self.totals,
            modes_before=before.modes,
            modes_after=self.foot_modes,
        )
        self._stepper.separating = frozenset()  # guards are re-read after every event
        zeno = self._log_book.append(event)
        if zeno is not None:
            self._set_fault("zeno", zeno[0], zeno[1])

    def _set_fault(
        self,
        reason: str,
        detail: str,
        evidence: dict[str, Any] | None = None,
        *,
        mu_by_leg: dict[str, float] | None = None,
    ) -> NoReturn:
        """End the simulation, logged as the event ``fault:<reason>``; stops the transition in
        progress (no later step of it may change the state or log more events). A ``painleve``
        fault carries the Painleve quantities of the configuration as its evidence, under the
        friction the decision used (``mu_by_leg``; default: each foot's current mu)."""
        if self._fault is None:
            state = self._snapshot()
            if reason == "painleve" and evidence is None:
                evidence = self._painleve_evidence(mu_by_leg)
                if evidence:
                    detail += f"; evidence: {describe_painleve(evidence)}"
            self._fault = Fault(reason, self._time, detail, evidence or {})
            self._log(state, f"fault:{reason}")
        raise _Halt

    def _painleve_evidence(self, mu_by_leg: dict[str, float] | None = None) -> dict[str, Any]:
        """:func:`.contact.painleve_evidence` of the feet at ground level (stance foot first),
        each under the mu the simulator holds for it (a foot just across a patch boundary has
        the mu beyond it, which its position alone, on the boundary, would not tell)."""
        terms = self.biped.evaluate(self.q, self.qd)
        legs = (self._stance, self.swing_leg)
        if mu_by_leg is None:
            mu_by_leg = dict(zip(legs, self._mu_feet.tolist(), strict=True))
        grounded = [leg for leg in legs if abs(terms.feet[leg].position[1]) <= _GROUND_TOL]
        if not grounded or not np.all(np.isfinite(self._x)):
            return {}
        mu = [float(mu_by_leg[leg]) for leg in grounded]
        jacobians = [np.asarray(terms.feet[leg].jacobian) for leg in grounded]
        return painleve_evidence(terms.mass_matrix, jacobians, mu)

    def _check_held(self, held_input: np.ndarray | None) -> np.ndarray:
        if held_input is None:
            return np.zeros(self._m)
        held = np.asarray(held_input, dtype=float)
        if held.shape != (self._m,):
            raise ValueError(f"the held input must have shape ({self._m},), not {held.shape}")
        if not np.all(np.isfinite(held)):
            raise ValueError(f"the held input must be finite, got {held.tolist()}")
        return held

    def _check_state(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        for name, value in (("q", q), ("qd", qd)):
            if value.shape != (self._n,):
                raise ValueError(f"{name} must have shape ({self._n},), not {value.shape}")
            if not np.all(np.isfinite(value)):
                raise ValueError(f"{name} must be finite, got {value.tolist()}")
        return q.copy(), qd.copy()

    def _check_swing_clear(self, height: float, vertical_velocity: float) -> None:
        if height < -_GROUND_TOL or (abs(height) <= _GROUND_TOL and vertical_velocity < 0):
            raise ValueError(
                f"the swing foot must be above the ground, resting on it or leaving it: height "
                f"{height:.3e} m, vertical velocity {vertical_velocity:.3e} m/s"
            )

    # ----------------------------------------------------------------- recording

    def trajectory(self) -> Trajectory:
        """Every recorded substep since reset (needs ``record=True``), events included."""
        return self._recorder.trajectory()

    def _record_sample(self) -> None:
        if not self._recorder.enabled:
            return
        self._recorder.sample(
            self._time, self._x, self._stance, self._domain, self._to_motors(self._held)
        )
