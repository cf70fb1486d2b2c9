"""The simulator's bindings to its compiled functions: build them, fill their inputs, read them.

Every compiled function of a domain (:mod:`.integrator`) takes the same named inputs: the state,
the held input, the integrated controller's parameters, each grounded foot's mu, slip direction
and patch boundary, and, for a step, its length and tolerance. :meth:`CompiledBindings.load`
fills them from a :class:`~.motion.Motion` in one place, so that the loop, the transitions and
the observations cannot disagree about what a domain is evaluated with. Under a sample clock the
reference torque is compiled too (:class:`~.sampling.ReferenceTorque`), and so are the chains
of event-free sample intervals (:mod:`.sample_chain`).
"""

from __future__ import annotations

import numpy as np

from slippery_biped_env.dynamics import BipedDynamics, CompiledFunction
from slippery_biped_env.hybrid.controller import Controller, PassiveController
from slippery_biped_env.hybrid.domains import Domain, FootMode, FootModes
from slippery_biped_env.hybrid.foot_contacts import FAR
from slippery_biped_env.hybrid.integrator import DomainFunctions, build_domain_functions
from slippery_biped_env.hybrid.motion import Motion
from slippery_biped_env.hybrid.sample_chain import SampleChains
from slippery_biped_env.hybrid.sampling import ReferenceTorque, SampleClock
from slippery_biped_env.hybrid.state import Observation

__all__ = ["CompiledBindings", "reference_mode"]


def reference_mode(stance_mode: FootMode) -> tuple[str, float]:
    """The reference's view of the stance foot's contact mode: its name (sticking, slipping or
    in the air) and sigma (1 where the foot does not slip)."""
    return _REFERENCE_MODES[stance_mode]


#: Each domain's slip direction, and in double support each pair of modes' inputs: which feet
#: touch, which stick, their slip directions and the boundaries of a foot that has none yet
#: (looked up at every load, the event path's most frequent call).
_SLIP_DIRECTIONS = {domain: domain.slip_direction for domain in Domain}


def _constant(values: list[float]) -> np.ndarray:
    """A read-only float array (shared by every load: copied in, never changed)."""
    array = np.array(values, dtype=float)
    array.flags.writeable = False
    return array


_DOUBLE_INPUTS = {
    (first, second): (
        _constant([first is not FootMode.FLIGHT, second is not FootMode.FLIGHT]),
        _constant([first is FootMode.STICK, second is FootMode.STICK]),
        _constant([first.slip_direction, second.slip_direction]),
        _constant([first.slip_direction * FAR, second.slip_direction * FAR]),
    )
    for first in FootMode
    for second in FootMode
}
#: :func:`reference_mode` of every mode (asked at every sample chain).
_REFERENCE_MODES = {mode: (mode.kind, float(mode.slip_direction or 1)) for mode in FootMode}


class CompiledBindings:
    """The compiled functions of one biped and controller, and how a motion feeds them.

    Args:
        biped: the robot's dynamics.
        controller: the feedback; inside the integration, or sampled on ``sample_clock``.
        sample_clock: ``None`` integrates the controller in continuous time; otherwise the
            integrator holds the whole input and the controller is compiled on its own.
        substeps_per_call, samples_per_call: as for :class:`~.simulator.HybridSimulator`
            (``samples_per_call=None``: no chains).
        max_substep, tolerance: the integration's longest step (s) and local error bound.
        compile: generate and compile C (else CasADi's virtual machine).
    """

    def __init__(
        self,
        biped: BipedDynamics,
        controller: Controller,
        sample_clock: SampleClock | None,
        *,
        substeps_per_call: int,
        samples_per_call: int | None,
        max_substep: float,
        tolerance: float,
        compile: bool,
    ):
        self.biped = biped
        self.tolerance = tolerance
        # Sampled: the integrator holds the whole input (no feedback inside it), and the
        # controller is a numeric function evaluated at the sample instants.
        integrated = controller if sample_clock is None else PassiveController()
        self.reference: ReferenceTorque | None = (
            None if sample_clock is None else ReferenceTorque(biped, controller, compile=compile)
        )
        self.functions: dict[tuple[str, str], DomainFunctions] = build_domain_functions(
            biped, integrated, substeps_per_call, compile=compile
        )
        self.chains: SampleChains | None = None
        if self.reference is not None and sample_clock is not None and samples_per_call:
            name_parts = (
                biped.mjmodel_name,
                "chain",
                type(controller).__name__,
                getattr(controller, "phase", ""),
                str(samples_per_call),
            )
            self.chains = SampleChains(
                self.functions,
                self.reference,
                sample_clock,
                max_substep,
                samples_per_call,
                library_name="_".join(part for part in name_parts if part),
                compile=compile,
            )
        self.parameters = np.asarray(controller.default_parameters(), dtype=float)
        self._integrated_parameters = self.parameters if sample_clock is None else np.zeros(0)
        #: Per stance leg, the (low, high) torque limits in stance order (N m).
        self.stance_torque_limits = {
            leg: tuple(biped.torque_limits[biped.labellings[leg].actuator_order].T.copy())
            for leg in biped.leg_names
        }

    def set_parameters(self, values: np.ndarray) -> None:
        """The controller's parameters (checked by the caller), wherever the controller runs."""
        self.parameters = values
        if self.reference is None:
            self._integrated_parameters = values
        else:
            self.reference.set_parameters(values)

    def of(self, motion: Motion, domain: Domain | None = None) -> DomainFunctions:
        """The functions of ``domain`` (default: the current one) under the current stance leg."""
        return self.functions[(motion.stance, (motion.domain if domain is None else domain).kind)]

    def actuator_order(self, stance_leg: str) -> np.ndarray:
        """The motor of each stance-order input (MuJoCo actuator indices)."""
        return self.biped.labellings[stance_leg].actuator_order

    def to_motors(self, stance_leg: str, stance_ordered: np.ndarray) -> np.ndarray:
        return self.biped.labellings[stance_leg].torques_to_mujoco(stance_ordered)

    def load(
        self,
        function,
        motion: Motion,
        state: np.ndarray,
        h: float,
        domain: Domain | None = None,
        held: np.ndarray | None = None,
        modes: FootModes | None = None,
        mu: float | None = None,
    ) -> None:
        """Fill a compiled function's inputs, by name, for ``domain`` (default: the current one)."""
        domain = motion.domain if domain is None else domain
        contacts = motion.contacts
        arg = function.arg
        # (an ellipsis assignment: half the cost of a slice's on arrays this small)
        arg.x[...] = state
        arg.v[...] = motion.held if held is None else held
        if self._integrated_parameters.size:
            arg.p[...] = self._integrated_parameters
        if domain is Domain.DOUBLE:
            arg.mu[...] = contacts.mu
            self.load_modes(function, motion, contacts.modes if modes is None else modes)
        else:
            sigma = _SLIP_DIRECTIONS[domain]
            arg.mu[0] = contacts.mu[0] if mu is None else mu
            arg.sigma[0] = sigma
            arg.x_b[0] = contacts.boundaries[0] if domain is motion.domain else sigma * FAR
        if h:
            arg.h[0] = h
            arg.tol[0] = self.tolerance
        elif hasattr(arg, "h"):
            arg.h[0] = 0.0
            arg.tol[0] = self.tolerance

    @staticmethod
    def load_modes(function, motion: Motion, modes: FootModes) -> None:
        """Fill a double-support function's inputs that say the feet's ``modes`` (which touch,
        which stick, their slip directions and boundaries), leaving the others as they are: a
        contact decision loads the state once and then each candidate's modes."""
        contacts, arg = motion.contacts, function.arg
        contact, stick, sigmas, far = _DOUBLE_INPUTS[modes]
        arg.contact[...] = contact
        arg.stick[...] = stick
        arg.sigma[...] = sigmas
        current = motion.domain is Domain.DOUBLE and modes == contacts.modes
        arg.x_b[...] = contacts.boundaries if current else far

    def evaluate_observe(self, motion: Motion) -> CompiledFunction:
        """The current domain's ``observe`` function, evaluated at the current state under the
        input held now: its outputs (``res``) hold until its next evaluation (read where only a
        few are wanted, such as the guards after a transition or a new sample)."""
        observe = self.of(motion).observe
        self.load(observe, motion, motion.x, 0.0)
        observe.evaluate()
        return observe

    def observe(
        self,
        motion: Motion,
        domain: Domain,
        held: np.ndarray,
        *,
        modes: FootModes | None = None,
        reference_torque: np.ndarray | None = None,
        state: np.ndarray | None = None,
    ) -> Observation:
        """What the domain's ``observe`` function gives at the current state (or ``state``) under
        ``held``; ``reference_torque`` replaces the one computed inside (a sampled reference's)."""
        observe = self.functions[(motion.stance, domain.kind)].observe
        state = motion.x if state is None else state
        self.load(observe, motion, state, 0.0, domain, held, modes=modes)
        observe.evaluate()
        return self.observation_of(observe, reference_torque)

    def observe_now(self, motion: Motion, held: np.ndarray | None) -> Observation:
        """The observation at the current state and domain, under ``held`` (default: the input
        held now), with a sampled reference's torque as the reference torque. The outputs that
        the end of an advance left (:attr:`.Motion.observed`) are read, not evaluated again."""
        sample = self._sampled_reference(motion)
        if held is None and motion.observed is not None:  # evaluated at the period's end
            return self.observation_of(motion.observed, sample)
        held = motion.held if held is None else held
        return self.observe(motion, motion.domain, held, reference_torque=sample)

    def readings(self, motion: Motion) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(torque, reference torque, contact forces, qdd) of :meth:`observe_now` under the
        input held now (copies): what an env reports after every control period. Read from the
        outputs, without building the :class:`Observation` and copying what the env does not
        report (a few per cent of an event-free env step)."""
        observed = motion.observed
        if observed is None:
            observed = self.evaluate_observe(motion)
        res = observed.res
        sample = self._sampled_reference(motion)
        return (
            res.torque.copy(),
            res.reference_torque.copy() if sample is None else sample,
            res.contact_forces.reshape(2, 2).copy(),
            res.qdd.copy(),
        )

    def _sampled_reference(self, motion: Motion) -> np.ndarray | None:
        """The reference torque of a sampled controller's last sample, saturated (stance order,
        N m); None when the controller is in the integrator (its torque is an output there)."""
        if self.reference is None:
            return None
        low, high = self.stance_torque_limits[motion.stance]
        return np.minimum(np.maximum(motion.reference_sample, low), high)

    @staticmethod
    def observation_of(
        observe: CompiledFunction, reference_torque: np.ndarray | None
    ) -> Observation:
        """The :class:`Observation` in the outputs named as ``observe``'s (copies)."""
        res = observe.res
        return Observation(
            res.torque.copy(),
            res.reference_torque.copy() if reference_torque is None else reference_torque,
            res.contact_forces.reshape(2, 2).copy(),
            res.guards.copy(),
            res.qdd.copy(),
            res.feet_acceleration.reshape(2, 2).copy(),
        )

    def reference_torque(self, motion: Motion, stance_mode: FootMode) -> np.ndarray:
        """A sampled controller's torque at the current state (stance order, N m, unsaturated),
        with the stance foot in ``stance_mode``."""
        assert self.reference is not None
        mode, sigma = reference_mode(stance_mode)
        n = motion.n
        q, qd = motion.x[:n], motion.x[n : 2 * n]
        return self.reference(motion.stance, q, qd, motion.mu, mode, sigma)
