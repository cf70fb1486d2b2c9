"""Event-driven simulation of the biped's stick/slip/flight hybrid dynamics (paper Section II).

Between events the state follows the closed-loop ODE of the current contact domain, integrated
by compiled, error-controlled Dormand-Prince steps (:mod:`.integrator`). After every call the
guards are scanned for a sign change; the first one is located by Brent's method on the length of
the step in which it happened, so an event time is as accurate as the integrator, not as coarse
as its step. At the
event the simulator applies the transition of the paper's graph:

* ``0->s``: a cone guard reached zero; the foot slides in the direction the friction force can
  no longer resist;
* ``s->0`` or ``s->s``: the slip velocity reached zero; the stick solution decides, through the
  friction cone, whether the foot sticks or slides back the other way (slip reversal);
* ``I:*->0`` or ``I:*->s``: the swing foot touched down; the sticking impact law applies if its
  impulse lies in the cone, the slipping impact law otherwise; the legs are then relabelled;
* lift-off (``0->f``, ``s->f``) when the normal force reaches zero, and flight until a foot lands.

Every entry into a domain is checked algebraically first (forces inside the cone, positive normal
force, a consistent slip direction, a positive Painleve quantity), so a guard that starts at zero or
already violated is resolved at once instead of being missed. What cannot be resolved ends the
simulation with a named :class:`~.events.Fault`.
"""

from __future__ import annotations

import contextlib
import math
from collections import deque
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.hybrid.contact import slipping_impact, sticking_impact
from slippery_biped_env.hybrid.controller import Controller, PassiveController
from slippery_biped_env.hybrid.domains import Domain, edge_name
from slippery_biped_env.hybrid.events import AdvanceResult, Event, Fault
from slippery_biped_env.hybrid.integrator import (
    ACCOUNTS,
    PAINLEVE_GUARD,
    DomainFunctions,
    build_domain_functions,
)
from slippery_biped_env.hybrid.terrain import FrictionField

__all__ = ["HybridSimulator", "Observation", "SimulationFault", "Trajectory"]

_FAR = 1e12  # m: stands in for "no friction-patch boundary ahead"
_NO_HITS = np.zeros(0, dtype=np.intp)
_GROUND_TOL = 1e-9  # m and m/s: how far a start may be from the contact it claims


class SimulationFault(RuntimeError):
    """Raised when advancing a simulation that a fault has already ended."""


class _Halt(Exception):
    """Unwinds a transition in progress once a fault is set (caught at the public entry points)."""


@dataclass(frozen=True)
class Trajectory:
    """Recorded samples: one row per integration step or event, MuJoCo dof order."""

    time: np.ndarray  # (N,), s
    q: np.ndarray  # (N, n)
    qd: np.ndarray  # (N, n)
    stance_leg: list[str]
    domain: list[Domain]


@dataclass(frozen=True)
class Observation:
    """Quantities at the current state (torques in stance order, after saturation)."""

    torque: np.ndarray  # N m, applied (controller + held input, saturated)
    reference_torque: np.ndarray  # N m, the controller alone, saturated
    contact_force: np.ndarray  # (lambda_x, lambda_z) at the stance foot, N
    guards: np.ndarray
    qdd: np.ndarray  # MuJoCo dof order
    foot_acceleration: np.ndarray  # (x, z) of the stance foot, J qdd + Jdot qd, m/s^2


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
        record: keep every substep's state, for plots and tests (:meth:`trajectory`).

    ``friction`` (a :class:`FrictionField`) may be replaced between resets: compiled functions
    take mu as an input, so another ground needs no recompilation.
        compile: generate and compile C for the integrators (else CasADi's virtual machine).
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
        record: bool = False,
        compile: bool = True,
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
        self._h = self.max_substep
        self.substeps_per_call = int(substeps_per_call)
        self.simulate_flight = simulate_flight
        self.zeno_window = float(zeno_window)
        self.zeno_max_events = int(zeno_max_events)
        self.record = record
        self._functions: dict[tuple[str, str], DomainFunctions] = build_domain_functions(
            biped, self.controller, self.substeps_per_call, compile=compile
        )
        self._n = biped.n
        self._m = biped.tree.actuation.shape[1]
        self._parameters = np.asarray(self.controller.default_parameters(), dtype=float)
        self._held = np.zeros(self._m)
        self._x = np.zeros(2 * self._n + len(ACCOUNTS))
        self._time = 0.0
        self._stance = biped.leg_names[0]
        self._domain = Domain.STICK
        self._mu = self.friction.default_mu
        self._boundary = _FAR
        self._guards = np.ones(len(self._domain_functions().guard_names))
        self._impact_loss = 0.0
        self._events: list[Event] = []
        self._recent_event_times: deque[float] = deque()
        self._fault: Fault | None = None
        self._pending: list[Event] = []
        self._samples: list[tuple[np.ndarray, np.ndarray, str, Domain]] = []
        self._is_reset = False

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
    def mu(self) -> float:
        """Friction coefficient under the stance foot."""
        return self._mu

    @property
    def fault(self) -> Fault | None:
        return self._fault

    @property
    def events(self) -> list[Event]:
        """Every event since the last reset, in order."""
        return list(self._events)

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
        return self._observe(self._domain, held)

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
        slides (or a fault is reported if no consistent motion exists, e.g. Painleve). With
        ``flight=True`` both feet must be in the air. Returns the events taken at the start.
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
            self._refresh_guards()
            return self._take_pending()
        if abs(stance.position[1]) > _GROUND_TOL or abs(stance.velocity[1]) > _GROUND_TOL:
            raise ValueError(
                f"the stance foot must be on the ground at rest vertically: height "
                f"{stance.position[1]:.3e} m, vertical velocity {stance.velocity[1]:.3e} m/s"
            )
        self._check_swing_clear(swing.position[1], swing.velocity[1])
        self._mu = self.friction.mu_at(stance.position[0])
        slip_velocity = stance.velocity[0]
        with contextlib.suppress(_Halt):  # a fault at the start: reported, the state kept
            if abs(slip_velocity) <= _GROUND_TOL:
                self._resolve_at_rest(Domain.STICK, smooth_edge=False)
            else:
                sliding = Domain.slip(int(np.sign(slip_velocity)))
                self._enter(sliding, Domain.STICK, log_edge=False)
        return self._take_pending()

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
        with contextlib.suppress(_Halt):
            self._impact(self.swing_leg)
        return self._take_pending()

    def _begin(self, q: np.ndarray, qd: np.ndarray, stance_leg: str, time: float) -> None:
        self._x = np.concatenate([q, qd, np.zeros(len(ACCOUNTS))])
        self._time = float(time)
        self._h = self.max_substep  # a run must not depend on the step size of the last one
        self._held = np.zeros(self._m)
        self._boundary = _FAR
        self._mu = self.friction.default_mu
        self._stance = stance_leg
        self._domain = Domain.STICK
        self._impact_loss = 0.0
        self._events = []
        self._pending = []
        self._recent_event_times.clear()
        self._fault = None
        self._samples = []
        self._is_reset = True
        self._record_sample()

    # ----------------------------------------------------------------- advancing

    def advance(self, duration: float, held_input: np.ndarray | None = None) -> AdvanceResult:
        """Simulate ``duration`` seconds with ``held_input`` (stance order, N m) held constant.

        Stops early, with ``result.fault`` set, if a physics fault ends the simulation.
        """
        if not self._is_reset:
            raise RuntimeError("call reset() before advance()")
        if self._fault is not None:
            raise SimulationFault(f"the simulation has ended: {self._fault}")
        if not (math.isfinite(duration) and duration >= 0):
            raise ValueError(f"duration must be a non-negative number of seconds, not {duration}")
        self._held = self._check_held(held_input)
        start_time, start_accounts = self._time, self._x[2 * self._n :].copy()
        start_loss = self._impact_loss
        end_time = self._time + duration
        while self._fault is None and end_time - self._time > 1e-13 * max(1.0, end_time):
            try:
                self._integrate_until(end_time)
            except _Halt:
                break
        if self._fault is None:
            self._time = end_time  # absorb round-off of the substep sums
        delta = self._x[2 * self._n :] - start_accounts
        return AdvanceResult(
            events=self._take_pending(),
            duration=self._time - start_time,
            impact_loss=self._impact_loss - start_loss,
            fault=self._fault,
            **dict(zip(ACCOUNTS, delta.tolist(), strict=True)),
        )

    def _integrate_until(self, end_time: float) -> None:
        """One compiled call of ``substeps_per_call`` steps, or up to the first event in it.

        The step length adapts between calls: a call whose error estimate exceeds the tolerance
        (before its first event) is repeated with shorter steps; a comfortable one lets the next
        call take longer ones, up to ``max_substep``.
        """
        functions = self._domain_functions()
        integrate = functions.integrate
        n_sub = self.substeps_per_call
        while True:
            h = min(self._h, self.max_substep, (end_time - self._time) / n_sub)
            self._load_inputs(integrate.inputs, self._x, h)
            integrate.evaluate()
            states, guards, errors = integrate.outputs
            crossed = guards <= 0
            if crossed.any():  # (the common case, every guard positive throughout, skips this)
                # After the first step every guard must be positive, except a touchdown guard that
                # entered at zero; later, a guard fires when it goes from positive to non-positive.
                crossed[:, 0] &= (self._guards > 0) | functions.entry_strict
                crossed[:, 1:] &= guards[:, :-1] > 0
                hits = np.flatnonzero(crossed.any(axis=0))
            else:
                hits = _NO_HITS
            checked = n_sub if hits.size == 0 else int(hits[0]) + 1
            lifting = functions.entry_strict | (self._guards > 0) | (guards[:, 0] > 0)
            if not lifting.all() and (hits.size == 0 or hits[0] > 0):
                # A foot that entered at ground level (just lifted off) is back at or below it
                # after one step: it returns within that step. Shorten the step until the foot
                # is seen above the ground, so that its next landing is located like any other.
                if h > self.min_substep:
                    self._h = max(self.min_substep, 0.2 * h)
                    continue
                guard = functions.guard_names[int(np.flatnonzero(~lifting)[0])]
                if guard == "touchdown":  # the old stance foot does not leave the ground
                    self._set_fault(
                        "double_support",
                        f"the {self.swing_leg} foot, just off the ground, is back on it within"
                        f" {h:.1e} s",
                    )
                self._handle(guard)  # a foot in flight that never rises: it lands at once
                return
            worst = float(errors[0, :checked].max())
            # The compiled error norm (an fmax) skips a NaN; a NaN state stays NaN once it appears.
            if not np.isfinite(states[:, checked - 1]).all():
                worst = math.nan
            if worst <= 1.0:  # NaN fails this test
                break
            if h <= self.min_substep:
                if not np.isfinite(worst):
                    self._set_fault("non_finite", "the state or a guard became NaN or infinite")
                else:
                    self._set_fault(
                        "step_underflow",
                        f"the error tolerance cannot be met with steps of {h:.1e} s (contact "
                        f"force {self.observe().contact_force} N)",
                    )
                return
            shrink = 0.2 if not np.isfinite(worst) else max(0.2, 0.9 * worst ** (-0.2))
            self._h = max(self.min_substep, h * shrink)
        growth = 5.0 if worst == 0 else min(5.0, 0.9 * worst ** (-0.2))
        limited_by_end = h < self._h  # a short remainder, not the error, set this step
        self._h = min(self.max_substep, max(self._h, h * growth) if limited_by_end else h * growth)
        if hits.size == 0:
            self._record_samples(h, states)
            self._x = states[:, -1].copy()
            self._time += n_sub * h
            self._guards = guards[:, -1].copy()
            return
        k = int(hits[0])
        self._record_samples(h, states[:, :k])
        start = self._x if k == 0 else states[:, k - 1].copy()
        self._x = start.copy()
        self._time += k * h
        if k > 0:
            self._guards = guards[:, k - 1].copy()
        self._locate_and_handle(functions, start, h, np.flatnonzero(crossed[:, k]))

    def _locate_and_handle(
        self, functions: DomainFunctions, start: np.ndarray, h: float, candidates: np.ndarray
    ) -> None:
        """Find the earliest guard zero in (0, h] and take that event."""
        step = functions.step
        self._load_inputs(step.inputs, start, 0.0)
        step_length = step.inputs[6]

        def guard_after(length: float, index: int) -> float:
            step_length[0] = length
            step.evaluate()
            return float(step.outputs[1][index])

        roots = {}
        for index in (int(i) for i in candidates):
            # The compiled loop and the single step round differently, so a guard that is ~0 at
            # either end of the step may show no sign change here: the zero is at that end.
            if guard_after(0.0, index) <= 0:
                roots[index] = 0.0
            elif guard_after(h, index) > 0:
                roots[index] = h
            else:
                roots[index] = brentq(
                    guard_after, 0.0, h, args=(index,), xtol=1e-15, rtol=4 * np.finfo(float).eps
                )
        index = min(roots, key=lambda i: (roots[i], i))
        step_length[0] = roots[index]
        step.evaluate()
        self._x = step.outputs[0].copy()
        self._guards = step.outputs[1].copy()
        self._time += roots[index]
        self._record_sample()
        self._handle(functions.guard_names[index])

    def _handle(self, guard: str) -> None:
        domain = self._domain
        if guard in ("slip_backward", "slip_forward"):
            # Continuity: at the cone boundary the slip solution equals the stick solution.
            self._enter(Domain.slip(-1 if guard == "slip_backward" else 1), domain)
        elif guard == "stop":
            self._resolve_at_rest(domain, smooth_edge=True)
        elif guard == "liftoff":
            self._liftoff(domain)
        elif guard == "painleve":
            self._set_fault("painleve", "J_z D^-1 Jt^T reached zero during slip")
        elif guard == "touchdown":
            self._impact(self.swing_leg)
        elif guard == "stance_touchdown":
            self._impact(self._stance)
        elif guard == "patch":
            self._cross_patch()
        else:  # pragma: no cover - the guard tables and this method are kept together
            raise AssertionError(f"unhandled guard {guard!r}")

    # ----------------------------------------------------------------- transitions

    def _enter(self, domain: Domain, before: Domain, *, log_edge: bool = True) -> None:
        """Enter ``domain`` by a smooth transition (state unchanged) after checking consistency."""
        state_before = self._snapshot()
        previous = (self._domain, self._mu, self._boundary)
        self._domain = domain
        if domain.kind == "slip":
            foot_x = self._foot_x()
            self._mu = self.friction.mu_at(foot_x)
            self._set_boundary_ahead(foot_x)
            observation = self._observe(domain, self._held)
            painleve = observation.guards[PAINLEVE_GUARD]
            if not np.all(np.isfinite(observation.qdd)) or painleve <= 0:
                mu = self._mu
                self._domain, self._mu, self._boundary = previous  # the entry did not happen
                if not self._non_finite(observation):
                    self._set_fault(
                        "painleve",
                        f"entering slip (sigma = {domain.slip_direction:+d}) with "
                        f"J_z D^-1 Jt^T = {painleve:.3e} <= 0 at mu = {mu}",
                    )
                return
            if observation.contact_force[1] <= 0:  # with J_z D^-1 Jt^T > 0: the foot lifts
                # from the slip it was already in (a start, a slipping impact), or from stick
                origin = domain if not log_edge or before is domain else before
                self._domain, self._mu, self._boundary = previous
                self._domain = origin
                self._liftoff(origin)
                return
        if log_edge and before is not domain:
            self._log(state_before, before, edge_name(before, domain, impact=False))
        self._refresh_guards()

    def _resolve_at_rest(self, before: Domain, *, smooth_edge: bool) -> None:
        """The stance foot is at rest on the ground: stick, slide the way it must, or lift off.

        Decides ``s->0`` against ``s->s`` (slip reversal) when a slip velocity reaches zero, and
        checks a start or a post-impact state. Sticking is taken whenever its forces lie inside the
        cone; otherwise exactly one of slip forward, slip backward and lift-off must be
        consistent (positive Painleve quantity and normal force with the foot accelerating in
        its slip direction; or, for lift-off, the free foot accelerating upward), else the
        contact problem is inconsistent or indeterminate: a Painleve fault.
        """
        state_before = self._snapshot()
        self._project_foot_to_rest()
        self._mu = self.friction.mu_at(self._foot_x())
        stick = self._observe(Domain.STICK, self._held)
        if self._non_finite(stick):
            return
        force_x, force_z = stick.contact_force
        origin = before if smooth_edge else Domain.STICK
        if force_z > 0 and abs(force_x) < self._mu * force_z:
            self._domain = Domain.STICK
            if smooth_edge:
                self._log(state_before, before, edge_name(before, Domain.STICK, impact=False))
            self._refresh_guards()
            return
        consistent = []
        for sigma in (1, -1):
            slip = self._observe(Domain.slip(sigma), self._held)
            painleve, normal = slip.guards[PAINLEVE_GUARD], slip.contact_force[1]
            if painleve > 0 and normal > 0 and sigma * slip.foot_acceleration[0] > 0:
                consistent.append(Domain.slip(sigma))
        if self._observe(Domain.FLIGHT, self._held).foot_acceleration[1] > 0:
            consistent.append(Domain.FLIGHT)
        if len(consistent) != 1:
            self._domain = before
            names = ", ".join(domain.value for domain in consistent) or "none"
            self._set_fault(
                "painleve",
                f"the stick forces lie outside the cone (lambda = ({force_x:.4g}, {force_z:.4g})"
                f" N, "
                f"mu = {self._mu}) and not exactly one other contact mode is consistent ({names})",
            )
            return
        if consistent[0] is Domain.FLIGHT:
            self._domain = origin
            self._liftoff(origin)
            return
        self._domain = consistent[0]
        self._set_boundary_ahead(self._foot_x())
        self._log(state_before, origin, edge_name(origin, self._domain, impact=False))
        self._refresh_guards()

    def _liftoff(self, before: Domain) -> None:
        state_before = self._snapshot()
        if not self.simulate_flight:
            self._set_fault("liftoff", "the stance foot's normal force reached zero")
            return
        self._domain = Domain.FLIGHT
        self._log(state_before, before, edge_name(before, Domain.FLIGHT, impact=False))
        self._refresh_guards()

    def _cross_patch(self) -> None:
        state_before = self._snapshot()
        sigma = self._domain.slip_direction
        crossed = self._boundary
        self._mu = self.friction.mu_beyond(crossed, sigma)
        self._set_boundary_ahead(crossed)
        self._log(state_before, self._domain, "patch")
        observation = self._observe(self._domain, self._held)
        if observation.guards[PAINLEVE_GUARD] <= 0:
            self._set_fault("painleve", f"J_z D^-1 Jt^T <= 0 on ground with mu = {self._mu}")
        elif observation.contact_force[1] <= 0:
            self._liftoff(self._domain)
        else:
            self._refresh_guards()

    def _impact(self, landing_leg: str) -> None:
        """Touchdown of ``landing_leg``: sticking or slipping impact, then relabelling."""
        state_before = self._snapshot()
        before = self._domain
        q, qd = self.q, self.qd
        terms = self.biped.evaluate(q, qd)
        landing = terms.feet[landing_leg]
        mu = self.friction.mu_at(landing.position[0])
        mass, jacobian = ca.DM(terms.mass_matrix), ca.DM(landing.jacobian)
        stick = sticking_impact(mass, jacobian, ca.DM(qd))
        impulse_x, impulse_z = np.asarray(stick.impulse).ravel()
        if not (np.isfinite(impulse_x) and np.isfinite(impulse_z)):
            self._set_fault("non_finite", f"the impact of the {landing_leg} foot is not finite")
            return
        # Sticking impact when its impulse lies in the closed cone (the paper's S[e^I_0->0]);
        # a resting foot sticks only strictly inside it (on the boundary it starts to slide).
        if impulse_z >= 0 and abs(impulse_x) <= mu * impulse_z:
            outcome, after = stick, Domain.STICK
        else:
            candidates = []
            for sigma in (1, -1):
                slip = slipping_impact(mass, jacobian, ca.DM(qd), mu, sigma)
                slip_velocity = float(landing.jacobian[0] @ np.asarray(slip.qd_plus).ravel())
                normal = float(slip.impulse[1])
                if float(slip.painleve) > 0 and normal >= 0 and sigma * slip_velocity > 0:
                    candidates.append((sigma, slip))
            if len(candidates) != 1:
                self._set_fault(
                    "painleve",
                    f"impact of the {landing_leg} foot: the sticking impulse ({impulse_x:.4g}, "
                    f"{impulse_z:.4g}) N s leaves the cone (mu = {mu}) and "
                    f"{'no' if not candidates else 'more than one'} slipping impact is consistent",
                )
                return
            sigma, outcome = candidates[0]
            after = Domain.slip(sigma)
        qd_plus = np.asarray(outcome.qd_plus).ravel()
        trailing_leg = next(leg for leg in self.biped.leg_names if leg != landing_leg)
        trailing = self.biped.evaluate(q, qd_plus).feet[trailing_leg]
        if trailing.position[1] <= _GROUND_TOL and trailing.velocity[1] <= 0:
            self._set_fault(
                "double_support",
                f"after the {landing_leg} foot's impact the {trailing_leg} foot moves at "
                f"{trailing.velocity[1]:.4g} m/s vertically and does not leave the ground",
            )
            return
        self._x[self._n : 2 * self._n] = qd_plus
        kinetic_before = state_before[3]
        self._impact_loss += kinetic_before - self.energy()[0]
        self._stance = landing_leg
        self._domain = after
        self._mu = mu
        impulse_x, impulse_z = (float(v) for v in np.asarray(outcome.impulse).ravel())
        impulse = (impulse_x, impulse_z)
        self._log(state_before, before, edge_name(before, after, impact=True), impulse=impulse)
        if after is Domain.STICK:
            self._resolve_at_rest(Domain.STICK, smooth_edge=False)
        else:
            self._enter(after, after)

    # ----------------------------------------------------------------- helpers

    def _domain_functions(self, domain: Domain | None = None) -> DomainFunctions:
        domain = self._domain if domain is None else domain
        return self._functions[(self._stance, domain.kind)]

    def _load_inputs(
        self,
        inputs: list[np.ndarray],
        state: np.ndarray,
        h: float,
        domain: Domain | None = None,
        held: np.ndarray | None = None,
    ) -> None:
        domain = self._domain if domain is None else domain
        inputs[0][:] = state
        inputs[1][:] = self._held if held is None else held
        inputs[2][0] = self._mu
        inputs[3][0] = domain.slip_direction
        inputs[4][:] = self._parameters
        inputs[5][0] = self._boundary if domain is self._domain else domain.slip_direction * _FAR
        if len(inputs) > 6:
            inputs[6][0] = h
            inputs[7][0] = self.tolerance

    def _set_boundary_ahead(self, beyond: float) -> None:
        """The next friction-patch boundary strictly past ``beyond`` in the slip direction."""
        sigma = self._domain.slip_direction
        boundary = self.friction.next_boundary(beyond, sigma) if sigma else math.inf
        self._boundary = float(np.clip(boundary, -_FAR, _FAR)) if sigma else _FAR

    def _foot_x(self) -> float:
        return float(self.foot_position(self._stance)[0])

    def _observe(self, domain: Domain, held: np.ndarray) -> Observation:
        observe = self._functions[(self._stance, domain.kind)].observe
        self._load_inputs(observe.inputs, self._x, 0.0, domain, held)
        observe.evaluate()
        return Observation(*(array.copy() for array in observe.outputs))

    def _non_finite(self, observation: Observation) -> bool:
        """True, with a fault set, if torques, forces or accelerations are NaN or infinite."""
        values = (observation.torque, observation.contact_force, observation.qdd)
        if all(np.all(np.isfinite(v)) for v in values):
            return False
        self._set_fault("non_finite", f"non-finite torque or acceleration: {observation}")
        return True

    def _refresh_guards(self) -> None:
        self._guards = self._observe(self._domain, self._held).guards

    def _project_foot_to_rest(self) -> None:
        """Remove the stance foot's residual velocity (~1e-13 m/s after an event) exactly."""
        q, qd = self.q, self.qd
        terms = self.biped.evaluate(q, qd)
        jacobian = terms.feet[self._stance].jacobian
        impact = sticking_impact(ca.DM(terms.mass_matrix), ca.DM(jacobian), ca.DM(qd))
        self._x[self._n : 2 * self._n] = np.asarray(impact.qd_plus).ravel()

    def _snapshot(self) -> tuple[float, np.ndarray, np.ndarray, float, str]:
        return (self._time, self.q, self.qd, self.energy()[0], self._stance)

    def _log(
        self,
        before: tuple[float, np.ndarray, np.ndarray, float, str],
        domain_before: Domain,
        edge: str | None,
        impulse: tuple[float, float] | None = None,
    ) -> None:
        if edge is None:
            return
        time, q_before, qd_before, kinetic_before, stance_before = before
        event = Event(
            time=time,
            edge=edge,
            domain_before=domain_before,
            domain_after=self._domain,
            stance_before=stance_before,
            stance_after=self._stance,
            q_before=q_before,
            qd_before=qd_before,
            q_after=self.q,
            qd_after=self.qd,
            kinetic_energy_before=kinetic_before,
            kinetic_energy_after=self.energy()[0],
            mu=self._mu,
            impulse=impulse,
            totals=self.totals,
        )
        self._events.append(event)
        self._pending.append(event)
        self._recent_event_times.append(time)
        while self._recent_event_times and self._recent_event_times[0] < time - self.zeno_window:
            self._recent_event_times.popleft()
        if len(self._recent_event_times) > self.zeno_max_events:
            self._set_fault(
                "zeno",
                f"{len(self._recent_event_times)} events within {self.zeno_window} s",
            )

    def _set_fault(self, reason: str, detail: str) -> None:
        """End the simulation, logged as the event ``fault:<reason>``; stops the transition in
        progress (no later step of it may change the state or log more events)."""
        if self._fault is None:
            state = self._snapshot()
            self._fault = Fault(reason=reason, time=self._time, detail=detail)
            self._log(state, self._domain, f"fault:{reason}")
        raise _Halt

    def _take_pending(self) -> list[Event]:
        pending, self._pending = self._pending, []
        return pending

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
        if height < -_GROUND_TOL or (abs(height) <= _GROUND_TOL and vertical_velocity <= 0):
            raise ValueError(
                f"the swing foot must be above the ground or leaving it: height {height:.3e} m, "
                f"vertical velocity {vertical_velocity:.3e} m/s (double support is not a start)"
            )

    # ----------------------------------------------------------------- recording

    def trajectory(self) -> Trajectory:
        """Every recorded substep since reset (needs ``record=True``), events included."""
        if not self.record:
            raise RuntimeError("construct the simulator with record=True to keep a trajectory")
        times = np.concatenate([t for t, _, _, _ in self._samples])
        states = np.concatenate([x for _, x, _, _ in self._samples], axis=1)
        stance = [leg for t, _, leg, _ in self._samples for _ in t]
        domains = [domain for t, _, _, domain in self._samples for _ in t]
        return Trajectory(
            time=times,
            q=states[: self._n].T.copy(),
            qd=states[self._n : 2 * self._n].T.copy(),
            stance_leg=stance,
            domain=domains,
        )

    def _record_sample(self) -> None:
        if self.record:
            self._samples.append(
                (np.array([self._time]), self._x[:, None].copy(), self._stance, self._domain)
            )

    def _record_samples(self, h: float, states: np.ndarray) -> None:
        """Keep the substeps of one call (before the time is advanced past them)."""
        if self.record and states.shape[1]:
            times = self._time + h * np.arange(1, states.shape[1] + 1)
            self._samples.append((times, states.copy(), self._stance, self._domain))
