"""Save and restore a simulation: its :class:`~.motion.Motion`, step control and event log.

Like MuJoCo's ``mj_getState``/``mj_setState``: a :class:`~.state.SimulatorState` holds everything
that determines the rest of a simulation, so that restoring it continues bit for bit as the
original would have (the adaptive step the next call starts from and the guards that are
separating included).
"""

from __future__ import annotations

import numpy as np

from slippery_biped_env.hybrid.domains import FootMode
from slippery_biped_env.hybrid.eventlog import EventLog
from slippery_biped_env.hybrid.motion import Motion
from slippery_biped_env.hybrid.state import SimulatorState
from slippery_biped_env.hybrid.stepping import EventStepper

__all__ = ["restore_state", "save_state"]


def save_state(
    motion: Motion,
    stepper: EventStepper,
    log_book: EventLog,
    parameters: np.ndarray,
    *,
    is_reset: bool,
) -> SimulatorState:
    """A copy of everything that determines the rest of the simulation."""
    contacts = motion.contacts
    return SimulatorState(
        state=motion.x.copy(),
        time=motion.time,
        step_size=stepper.step_length,
        held=motion.held.copy(),
        reference_sample=motion.reference_sample.copy(),
        held_per_motor=motion.held_per_motor.copy(),
        next_sample_s=motion.next_sample_s,
        stance_leg=motion.stance,
        domain=motion.domain,
        modes=contacts.modes,
        mu_feet=contacts.mu.copy(),
        boundaries=contacts.boundaries.copy(),
        guards=stepper.guards.copy(),
        impact_loss=motion.impact_loss,
        friction=motion.friction,
        parameters=parameters.copy(),
        events=tuple(log_book.events),
        recent_events=log_book.recent,
        fault=motion.fault,
        separating=stepper.separating,
        stalled=stepper.stalls,
        last_handled_time=stepper.last_event_time,
        is_reset=is_reset,
    )


def restore_state(
    state: SimulatorState, motion: Motion, stepper: EventStepper, log_book: EventLog
) -> None:
    """Back to ``state`` (its controller parameters are the caller's to set)."""
    contacts = motion.contacts
    motion.observed = None
    motion.x, motion.time = state.state.copy(), state.time
    motion.held = state.held.copy()
    motion.reference_sample = state.reference_sample.copy()
    motion.held_per_motor = state.held_per_motor.copy()
    motion.next_sample_s = state.next_sample_s
    motion.stance, motion.domain = state.stance_leg, state.domain
    # (by value: a state saved before modes were FootModes holds Domains of the same names)
    contacts.modes = (FootMode(state.modes[0].value), FootMode(state.modes[1].value))
    contacts.mu, contacts.boundaries = state.mu_feet.copy(), state.boundaries.copy()
    motion.impact_loss, motion.friction = state.impact_loss, state.friction
    motion.fault = state.fault
    log_book.restore(list(state.events), state.recent_events)
    stepper.step_length, stepper.guards = state.step_size, state.guards.copy()
    stepper.separating, stepper.stalls = state.separating, state.stalled
    stepper.last_event_time = state.last_handled_time
