"""How a simulation starts: the checks on a start state, and the first contact decision.

A start is a sample instant of a sampled controller, and its first domain is decided like any
other transition (:class:`~.transitions.TransitionRules`): a foot at rest sticks if the stick
forces lie in the cone and slides otherwise, a double-support start solves the two-contact
problem, and a start at touchdown applies the impact law under the ground's mu. A state that no
start can have (a foot below the ground, or moving into it) is a ``ValueError`` naming what is
wrong; a start that the physics cannot continue is a fault, reported and kept.
"""

from __future__ import annotations

from slippery_biped_env.hybrid.decisions import GROUND_TOL
from slippery_biped_env.hybrid.domains import Domain, FootMode
from slippery_biped_env.hybrid.transitions import TransitionRules, mode_of

__all__ = ["start", "start_at_touchdown"]


def start(rules: TransitionRules, *, flight: bool, sampled: bool) -> None:
    """The first domain of a simulation begun at ``rules.motion``'s state: the stance foot on
    the ground at rest vertically, the other above it, resting on it or leaving it (or, with
    ``flight``, both feet in the air)."""
    motion = rules.motion
    feet = rules.biped.evaluate(motion.q, motion.qd).feet
    stance, swing = feet[motion.stance], feet[rules.swing_leg]
    if flight:
        if min(stance.position[1], swing.position[1]) <= 0:
            raise ValueError("a flight start needs both feet above the ground")
        motion.domain = Domain.FLIGHT
        if not sampled or rules.sample(FootMode.FLIGHT) is None:
            rules.refresh_guards()
        return
    if abs(stance.position[1]) > GROUND_TOL or abs(stance.velocity[1]) > GROUND_TOL:
        raise ValueError(
            f"the stance foot must be on the ground at rest vertically: height "
            f"{stance.position[1]:.3e} m, vertical velocity {stance.velocity[1]:.3e} m/s"
        )
    both = abs(swing.position[1]) <= GROUND_TOL and abs(swing.velocity[1]) <= GROUND_TOL
    if not both:
        _check_swing_clear(swing.position[1], swing.velocity[1])
    motion.contacts.mu[0] = motion.friction.mu_at(stance.position[0])
    stance_mode = mode_of(stance.velocity[0])
    if sampled and rules.sample(stance_mode) is not None:  # a start is a sample instant
        return
    if both:
        motion.contacts.mu[1] = motion.friction.mu_at(swing.position[0])
        motion.domain = Domain.DOUBLE
        motion.contacts.modes = (stance_mode, mode_of(swing.velocity[0]))
        rules.resolve_contacts(stopped=None, always_log=False)
    elif stance_mode is FootMode.STICK:
        rules.resolve_at_rest(Domain.STICK, smooth_edge=False)
    else:
        rules.enter(Domain.of_stance(stance_mode), Domain.STICK, log_edge=False)


def start_at_touchdown(rules: TransitionRules) -> None:
    """A start at the instant the swing foot lands: ``rules.motion`` holds the pre-impact state
    with the old stance leg, and the impact law under the ground's mu gives the first domain."""
    motion = rules.motion
    feet = rules.biped.evaluate(motion.q, motion.qd).feet
    swing = feet[rules.swing_leg]
    if abs(swing.position[1]) > 1e-6 or swing.velocity[1] >= 0:
        raise ValueError(
            "reset_at_touchdown needs the swing foot on the ground and moving down: height "
            f"{swing.position[1]:.3e} m, vertical velocity {swing.velocity[1]:.3e} m/s"
        )
    motion.domain = Domain.STICK
    motion.contacts.mu[0] = motion.friction.mu_at(feet[motion.stance].position[0])
    rules.touchdown(rules.swing_leg)


def _check_swing_clear(height: float, vertical_velocity: float) -> None:
    if height < -GROUND_TOL or (abs(height) <= GROUND_TOL and vertical_velocity < 0):
        raise ValueError(
            f"the swing foot must be above the ground, resting on it or leaving it: height "
            f"{height:.3e} m, vertical velocity {vertical_velocity:.3e} m/s"
        )
