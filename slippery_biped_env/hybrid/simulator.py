"""Event-driven simulation of the biped's stick/slip/flight hybrid dynamics (paper Section II).

:class:`HybridSimulator` is the facade: it starts a simulation, advances it, and saves and
restores it. Four parts share its mutable state (:class:`~.motion.Motion`) and do the work:

* :mod:`.advancing`: the loop between events (adaptive steps, guard location, sample holds and
  the compiled chains of event-free sample intervals);
* :mod:`.transitions`: the rules of the paper's hybrid graph, each returning None or the
  :class:`~.events.Fault` that ended the simulation (no exception is used for control flow);
* :mod:`.foot_contacts`: each foot's mode, friction and patch boundary ahead;
* :mod:`.bindings`: the compiled functions, and how a motion feeds them.

Starts are checked and decided in :mod:`.starting`, inputs in :mod:`.validation`, and states
saved in :mod:`.saving`; the decisions at each event are the pure functions of :mod:`.decisions`.
"""

from __future__ import annotations

import math
import os

import numpy as np

from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.hybrid.advancing import AdvanceLoop
from slippery_biped_env.hybrid.bindings import CompiledBindings
from slippery_biped_env.hybrid.controller import Controller, PassiveController
from slippery_biped_env.hybrid.domains import Domain, FootModes
from slippery_biped_env.hybrid.eventlog import EventLog
from slippery_biped_env.hybrid.events import AdvanceResult, Event, Fault
from slippery_biped_env.hybrid.integrator import DEFAULT_TOLERANCE
from slippery_biped_env.hybrid.motion import Motion
from slippery_biped_env.hybrid.recording import Trajectory, TrajectoryRecorder
from slippery_biped_env.hybrid.sampling import SampleClock
from slippery_biped_env.hybrid.saving import restore_state, save_state
from slippery_biped_env.hybrid.starting import start, start_at_touchdown
from slippery_biped_env.hybrid.state import Observation, SimulationFault, SimulatorState
from slippery_biped_env.hybrid.stepping import EventStepper
from slippery_biped_env.hybrid.terrain import FrictionField
from slippery_biped_env.hybrid.transitions import TransitionRules
from slippery_biped_env.hybrid.validation import (
    check_held,
    check_parameters,
    check_settings,
    check_state,
)

__all__ = ["HybridSimulator", "Observation", "SimulationFault", "SimulatorState", "Trajectory"]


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
        track_slides: under a sample clock, report in each advance's result the sample at
            which a grounded foot slid fastest (:class:`~.events.SlideSample`), which a friction
            estimate reads: a slide of a few milliseconds often lies between two advances' ends.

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
        tolerance: float = DEFAULT_TOLERANCE,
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
        track_slides: bool = False,
    ):
        check_settings(
            max_substep=max_substep,
            substeps_per_call=substeps_per_call,
            tolerance=tolerance,
            min_substep=min_substep,
            rebound_speed=rebound_speed,
            max_calls_per_advance=max_calls_per_advance,
        )
        self.biped = biped
        self.controller = controller if controller is not None else PassiveController()
        self.sample_clock = sample_clock
        if os.environ.get("SLIPPERY_BIPED_SAMPLE_CHAINS", "1") == "0":
            samples_per_call = None
        self._bindings = CompiledBindings(
            biped,
            self.controller,
            sample_clock,
            substeps_per_call=int(substeps_per_call),
            samples_per_call=samples_per_call,
            max_substep=float(max_substep),
            tolerance=float(tolerance),
            compile=compile,
        )
        self._n, self._m = biped.n, biped.tree.actuation.shape[1]
        self._motion = Motion(self._n, self._m, biped.leg_names[0], FrictionField.of(friction))
        self._stepper = EventStepper(
            max_substep=float(max_substep),
            min_substep=float(min_substep),
            substeps_per_call=int(substeps_per_call),
            single_step_remainders=sample_clock is not None,
        )
        self._stepper.guards = np.ones(len(self._bindings.of(self._motion).guards))
        self._log_book = EventLog(zeno_window, zeno_max_events)
        self._recorder = TrajectoryRecorder(self._n, record)
        self._rules = TransitionRules(
            biped,
            self._bindings,
            self._motion,
            self._log_book,
            self._stepper,
            sample_clock,
            simulate_flight=simulate_flight,
            rebound_speed=float(rebound_speed),
        )
        self._loop = AdvanceLoop(self._rules, self._recorder, int(max_calls_per_advance))
        self._loop.track_slides = bool(track_slides) and sample_clock is not None
        self._is_reset = False

    # ----------------------------------------------------------------- state and accessors

    @property
    def friction(self) -> FrictionField:
        """The ground; it may be replaced between resets (compiled functions take mu as input)."""
        return self._motion.friction

    @friction.setter
    def friction(self, field: FrictionField) -> None:
        self._motion.friction = field
        self._motion.observed = None

    @property
    def time(self) -> float:
        return self._motion.time

    @property
    def q(self) -> np.ndarray:
        """Generalised coordinates, MuJoCo dof order (a copy)."""
        return self._motion.q

    @property
    def qd(self) -> np.ndarray:
        return self._motion.qd

    @property
    def stance_leg(self) -> str:
        return self._motion.stance

    @property
    def swing_leg(self) -> str:
        return self._rules.swing_leg

    @property
    def domain(self) -> Domain:
        return self._motion.domain

    @property
    def foot_modes(self) -> FootModes:
        """What each foot does, (stance foot, other foot): a :class:`.FootMode`, ``STICK``,
        ``SLIP_FORWARD``, ``SLIP_BACKWARD`` or ``FLIGHT`` for a foot off the ground."""
        return self._motion.foot_modes

    @property
    def mu(self) -> float:
        """Friction coefficient under the stance foot."""
        return self._motion.mu

    @property
    def fault(self) -> Fault | None:
        return self._motion.fault

    @property
    def events(self) -> list[Event]:
        """Every event since the last reset, in order."""
        return list(self._log_book.events)

    @property
    def sample_interval_counts(self) -> dict[str, int]:
        """Under a sample clock, the held-input intervals since reset taken by compiled chains
        (``"chain"``) and by the Python loop (``"loop"``, every event among them)."""
        return dict(self._loop.interval_counts)

    @property
    def totals(self) -> dict[str, float]:
        """Running integrals since reset (see :data:`.integrator.ACCOUNTS`) and impact losses."""
        return self._motion.totals

    @property
    def controller_parameters(self) -> np.ndarray:
        return self._bindings.parameters.copy()

    @controller_parameters.setter
    def controller_parameters(self, values: np.ndarray) -> None:
        values = check_parameters(values, self.controller.parameter_count)
        self._motion.observed = None
        self._bindings.set_parameters(values)

    def stance_coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) in the paper's stance order."""
        labelling = self.biped.labellings[self._motion.stance]
        return labelling.to_stance(self.q), labelling.to_stance(self.qd)

    def foot_position(self, leg: str) -> np.ndarray:
        return self.biped.evaluate(self.q, self.qd).feet[leg].position

    def energy(self) -> tuple[float, float]:
        """(kinetic, potential) mechanical energy now, J (rotor inertia included)."""
        terms = self.biped.evaluate(self.q, self.qd)
        return terms.kinetic_energy, terms.potential_energy

    def observe(self, held_input: np.ndarray | None = None) -> Observation:
        """Torques, contact force, guards and accelerations at the current state, under the
        input held now or under ``held_input`` (stance order, N m)."""
        held = None if held_input is None else check_held(held_input, self._m)
        return self._bindings.observe_now(self._motion, held)

    def readings(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`observe`'s torque, reference torque, contact forces and qdd, in that order
        (copies): the part of it an env reports after every control period, at less cost."""
        return self._bindings.readings(self._motion)

    def get_state(self) -> SimulatorState:
        """The full state of the simulation, to restore later with :meth:`set_state`."""
        return save_state(
            self._motion,
            self._stepper,
            self._log_book,
            self._bindings.parameters,
            is_reset=self._is_reset,
        )

    def set_state(self, state: SimulatorState) -> None:
        """Continue from a state taken by :meth:`get_state` (of this or an identical simulator).

        The trajectory recording, if any, restarts at the restored state.
        """
        if state.state.shape != self._motion.x.shape or (
            state.parameters.shape != self._bindings.parameters.shape
        ):
            raise ValueError("the state belongs to a simulator of another model or controller")
        restore_state(state, self._motion, self._stepper, self._log_book)
        self.controller_parameters = state.parameters
        self._is_reset = state.is_reset
        self._recorder.clear()
        self._loop.record_sample()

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
        A fault at the start is reported (:attr:`fault`), the state kept (:mod:`.starting`).
        """
        q, qd = check_state(q, qd, stance_leg, self._n, self.biped.leg_names)
        self._begin(q, qd, stance_leg, time)
        start(self._rules, flight=flight, sampled=self.sample_clock is not None)
        return self._started()

    def reset_at_touchdown(
        self, q: np.ndarray, qd_minus: np.ndarray, stance_leg: str, *, time: float = 0.0
    ) -> list[Event]:
        """Start at the instant the swing foot lands, and apply the impact law under this mu.

        (q, qd_minus) is the pre-impact state with ``stance_leg`` the old stance leg; the new
        stance leg after the impact is the other one. This is how a gait is started on ground of
        any friction: a slippery gait's sliding post-impact state is no valid start on dry ground.
        """
        q, qd_minus = check_state(q, qd_minus, stance_leg, self._n, self.biped.leg_names)
        self._begin(q, qd_minus, stance_leg, time)
        start_at_touchdown(self._rules)
        return self._started()

    def _begin(self, q: np.ndarray, qd: np.ndarray, stance_leg: str, time: float) -> None:
        self._motion.restart(q, qd, stance_leg, time)
        self._stepper.restart()  # a run must not depend on the step size of the last one
        self._log_book.clear()
        self._recorder.clear()
        self._is_reset = True
        self._loop.interval_counts = {"chain": 0, "loop": 0}
        self._loop.record_sample()

    def _started(self) -> list[Event]:
        """The start is decided: the events it took."""
        self._motion.starting = False
        return self._log_book.take_pending()

    # ----------------------------------------------------------------- advancing

    def advance(self, duration: float, held_input: np.ndarray | None = None) -> AdvanceResult:
        """Simulate ``duration`` seconds with ``held_input`` (stance order, N m) held constant.

        Without a sample clock, ``held_input`` is held in stance order (it follows the legs when
        they are relabelled) and the controller acts continuously. Under a sample clock it is
        held per motor, added at every sample to the controller's torque of that sample.
        Stops early, with ``result.fault`` set, if a physics fault ends the simulation.
        """
        motion = self._motion
        if not self._is_reset:
            raise RuntimeError("call reset() before advance()")
        if motion.fault is not None:
            raise SimulationFault(f"the simulation has ended: {motion.fault}")
        if not (math.isfinite(duration) and duration >= 0):
            raise ValueError(f"duration must be a non-negative number of seconds, not {duration}")
        return self._loop.advance(duration, check_held(held_input, self._m))

    def trajectory(self) -> Trajectory:
        """Every recorded substep since reset (needs ``record=True``), events included."""
        return self._recorder.trajectory()
