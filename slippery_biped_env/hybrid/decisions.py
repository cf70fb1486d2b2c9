"""Contact-mode and impact decisions, as pure functions of numbers (paper Section II, with
double support and the rigid-contact ambiguities added).

When a guard fires, or a foot reaches the ground, the simulator must decide what each foot does
next. These functions make that decision and return it, or return a :class:`Verdict` naming the
fault, without side effects, so each rule is testable on its own and the simulator only carries
out what was decided.

A foot's *mode* is a :class:`~.domains.FootMode`: ``STICK``, ``SLIP_FORWARD``/``SLIP_BACKWARD``, or
``FLIGHT`` for a foot off the ground. Modes come in pairs, (stance foot, other foot).

Force level (:func:`choose_contact_modes`): every candidate pair of modes is solved for its contact
forces and foot accelerations (by the caller, with the compiled dynamics) and checked for
consistency: a sticking foot's force strictly inside its cone, a slipping foot's normal force
positive and, when it starts from rest, its acceleration along its slip direction, a lifting foot
accelerating upward, and a positive Painleve quantity. As in single support, the mode in which every
grounded foot at rest sticks is taken whenever it is consistent; otherwise exactly one candidate
must be.

Impact level (:func:`choose_impact`): the landing foot's normal velocity goes to zero; the other
foot, if it is on the ground, either separates (zero impulse, moving up afterwards) or stays
(normal velocity zero, impulse inside its cone or sliding). Every combination is solved with the
general impact law :func:`~.contact.contact_impulse`, and exactly one distinct outcome must be
consistent (the sticking one of the landing foot is preferred, as in the paper's
``S[e^I_0->0]``). The paper's single-support impacts are the special case where the other foot
separates.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from slippery_biped_env.hybrid.contact import contact_impulse
from slippery_biped_env.hybrid.domains import FootMode, FootModes
from slippery_biped_env.hybrid.events import Verdict

__all__ = [
    "GROUND_TOL",
    "ContactOutcome",
    "ImpactOutcome",
    "Verdict",
    "candidate_modes",
    "choose_contact_modes",
    "choose_impact",
    "is_grazing",
]

#: m and m/s: a foot this close to the ground, or moving this slowly along a direction, is on it
#: or at rest along it.
GROUND_TOL = 1e-9

_SLIPS = (FootMode.SLIP_FORWARD, FootMode.SLIP_BACKWARD)
#: Two impact outcomes whose post-impact velocities agree to this (each entry, rad/s or m/s)
#: are one outcome.
_SAME_VELOCITY = 1e-12
_REDUNDANT = (
    "the contacts' constraints are dependent (J D^-1 J^T is singular: more constraint rows than "
    "the body can move, as for a rod lying on both ends)"
)


class ContactOutcome(NamedTuple):
    """The contact problem solved in one candidate pair of modes, at the current state (a named
    tuple: a decision makes up to sixteen).

    ``forces`` and ``accelerations`` are (2, 2): per foot (stance first), (lambda_x, lambda_z) in N
    and the foot's (x, z) acceleration in m/s^2. ``painleve`` is the problem's Painleve quantity
    (``J_z D^-1 Jt^T`` in single-support slip, ``det A`` in double support, 1 where none applies).
    ``torque`` is the applied torque in those modes (N m), if the caller knows it: a controller
    that inverts the dynamics of the mode it assumes (IO linearisation) applies another torque in
    each candidate, and then the candidates need not form one complementarity problem.
    """

    modes: FootModes
    forces: np.ndarray
    accelerations: np.ndarray
    painleve: float
    torque: np.ndarray | None = None


def is_grazing(normal_velocity: float) -> bool:
    """A foot at ground level moving up, or not at all, is not impacting: no impulse."""
    return normal_velocity >= -GROUND_TOL


def candidate_modes(
    on_ground: tuple[bool, bool], tangential_velocity: tuple[float, float]
) -> list[FootModes]:
    """Every pair of modes a pair of feet may take: a grounded foot at rest may stick, slip
    either way or lift; a sliding one may keep sliding (in its direction) or lift."""
    per_foot: list[tuple[FootMode, ...]] = []
    for grounded, velocity in zip(on_ground, tangential_velocity, strict=True):
        if not grounded:
            per_foot.append((FootMode.FLIGHT,))
        elif abs(velocity) <= GROUND_TOL:
            per_foot.append((FootMode.STICK, *_SLIPS, FootMode.FLIGHT))
        else:
            per_foot.append((FootMode.slip(int(np.sign(velocity))), FootMode.FLIGHT))
    return [(first, second) for first, second in itertools.product(*per_foot)]


#: On the cone boundary (relative to mu lambda_z) and at zero slip acceleration (m/s^2) to within
#: these, sticking and slipping from rest are the same motion (see :func:`choose_contact_modes`).
_BOUNDARY_CONE, _BOUNDARY_ACCELERATION = 1e-9, 1e-9


def _foot_consistent(
    mode: FootMode,
    grounded: bool,
    at_rest: bool,
    mu: float,
    force: Sequence[float],
    acceleration: Sequence[float],
    on_boundary: bool = False,
) -> bool:
    if mode is FootMode.FLIGHT:
        return not grounded or acceleration[1] > 0
    force_x, force_z = force
    if mode is FootMode.STICK:  # a resting foot sticks only strictly inside the cone
        if on_boundary:
            return force_z > 0 and abs(force_x) <= mu * force_z * (1 + _BOUNDARY_CONE)
        return force_z > 0 and abs(force_x) < mu * force_z
    sigma = mode.slip_direction
    if on_boundary:
        return force_z > 0 and (not at_rest or sigma * acceleration[0] >= -_BOUNDARY_ACCELERATION)
    return force_z > 0 and (not at_rest or sigma * acceleration[0] > 0)


def choose_contact_modes(
    solve: Callable[[FootModes], ContactOutcome],
    on_ground: tuple[bool, bool],
    tangential_velocity: tuple[float, float],
    mu: tuple[float, float],
    forced: dict[int, FootMode] | None = None,
) -> FootModes | Verdict:
    """The unique consistent pair of modes at the current state, or why there is none.

    ``solve(modes)`` returns the contact problem's solution in those modes. ``forced`` fixes the
    mode of a foot whose guard has just fired (its normal force reached zero: ``FLIGHT``; its
    force reached the cone: the slip direction), which it takes by continuity: at the guard the
    old and the new mode give the same motion, so only the other foot is decided. Sticking of every
    other grounded foot at rest is taken whenever it is consistent (static friction holds);
    otherwise exactly one candidate must be consistent. A failure is ``painleve`` when a slip
    problem on the way had a non-positive Painleve quantity, ``contact_redundant`` when only
    dependent constraints stood in the way, else ``contact_inconsistent`` (no consistent mode) or
    ``contact_ambiguous`` (several).
    """
    decision = _choose(solve, on_ground, tangential_velocity, mu, forced, on_boundary=False)
    if isinstance(decision, Verdict) and decision.reason == "contact_inconsistent":
        # No mode holds strictly: a resting foot may be on the cone boundary with zero slip
        # acceleration, where the strict tests of stick (inside the cone) and of slip (moving
        # off) both fail although the two modes are the same motion. Decided again with the
        # boundary included (sticking first, as static friction); the stepper then sees which
        # way the foot goes, and a slide that cannot be seen to start is settled by the
        # simulator (the Filippov limit).
        again = _choose(solve, on_ground, tangential_velocity, mu, forced, on_boundary=True)
        if not isinstance(again, Verdict):
            return again
    return decision


def _choose(
    solve: Callable[[FootModes], ContactOutcome],
    on_ground: tuple[bool, bool],
    tangential_velocity: tuple[float, float],
    mu: tuple[float, float],
    forced: dict[int, FootMode] | None,
    *,
    on_boundary: bool,
) -> FootModes | Verdict:
    at_rest = tuple(abs(v) <= GROUND_TOL for v in tangential_velocity)
    forced = forced or {}
    free = [i for i in range(2) if i not in forced and on_ground[i]]
    decided = [i for i in range(2) if i not in forced]  # (the feet whose consistency is tested)
    consistent, singular, redundant = [], [], False
    torques = []
    # (A decision tests up to sixteen candidates, and on slippery ground there are decisions in
    # most periods: the loop avoids generators and keyword calls, a fifth of its own time.)
    for modes in candidate_modes(on_ground, tangential_velocity):
        if forced and any(modes[foot] is not mode for foot, mode in forced.items()):
            continue
        outcome = solve(modes)
        if outcome.torque is not None:
            torques.append(outcome.torque)
        if not outcome.painleve > 0:
            if modes[0] in _SLIPS or modes[1] in _SLIPS:
                singular.append(modes)
            else:
                redundant = True
            continue
        # (as floats: the same IEEE operations as on numpy's scalars, a fraction of the cost)
        forces, accelerations = outcome.forces.tolist(), outcome.accelerations.tolist()
        if not all(
            map(math.isfinite, [*forces[0], *forces[1], *accelerations[0], *accelerations[1]])
        ):
            continue
        for i in decided:
            if not _foot_consistent(
                modes[i], on_ground[i], at_rest[i], mu[i], forces[i], accelerations[i], on_boundary
            ):
                break
        else:
            if all(modes[i] is (FootMode.STICK if at_rest[i] else modes[i]) for i in free) and all(
                modes[i] is not FootMode.FLIGHT for i in free
            ):
                return modes  # every grounded foot stays, every resting one sticks: static friction
            consistent.append(modes)
    if len(consistent) == 1:
        return consistent[0]
    names = ", ".join("/".join(mode.value for mode in modes) for modes in consistent) or "none"
    if singular:
        singular_names = ", ".join("/".join(m.value for m in modes) for modes in singular)
        return Verdict(
            "painleve",
            f"the contact problem is singular (Painleve quantity <= 0) in mode(s) "
            f"{singular_names}, and not exactly one other mode is consistent ({names}); "
            f"mu = {mu}",
        )
    if not consistent and redundant:
        return Verdict("contact_redundant", _REDUNDANT)
    if not consistent:
        detail = f"no contact mode is consistent (mu = {mu})"
        spread = np.ptp(np.array(torques), axis=0) if torques else np.zeros(0)
        if spread.size and spread.max() > 1e-9:
            detail += (
                "; the controller's torque differs between the candidate modes (it depends on "
                "the contact mode it assumes), so they are not one complementarity problem"
            )
        return Verdict("contact_inconsistent", detail)
    return Verdict("contact_ambiguous", f"several contact modes are consistent: {names}")


@dataclass(frozen=True)
class ImpactOutcome:
    """A consistent impact: the feet's modes just after it (``FLIGHT``: the other foot separates),
    the impulses (2, 2) in N s per foot (landing foot first) and the post-impact velocity."""

    modes: FootModes
    impulses: np.ndarray
    qd_plus: np.ndarray


def choose_impact(
    mass_matrix: np.ndarray,
    jacobians: Sequence[np.ndarray],
    qd_minus: np.ndarray,
    mu: tuple[float, float],
    other_on_ground: bool,
) -> ImpactOutcome | Verdict:
    """The impact of a landing foot (``jacobians[0]``), with the other foot (``jacobians[1]``)
    on the ground or not.

    Candidates: the landing foot sticks or slides either way; the other foot separates, or (when
    on the ground) sticks or slides. Each is solved with :func:`.contact.contact_impulse` and
    kept if consistent: normal impulses non-negative, a sticking foot's impulse in its closed cone
    and its velocity zero, a sliding foot moving in its direction afterwards, a separating foot
    moving up (or not at all). Outcomes with the same post-impact velocity are one outcome.

    The sticking landings are solved first: once one of them is consistent, the paper's rule
    below discards every sliding landing whatever it gives, so those are not solved (on dry
    ground, a third of the candidates).
    """
    landing_modes = (FootMode.STICK, *_SLIPS)
    other_modes = (
        (FootMode.FLIGHT, FootMode.STICK, *_SLIPS) if other_on_ground else (FootMode.FLIGHT,)
    )
    consistent: list[ImpactOutcome] = []
    singular, redundant = [], False
    rows_of = [(jac_x, jac_z) for jac_x, jac_z in jacobians]  # (J_x, J_z) per foot
    slide_directions: dict[tuple[int, int], np.ndarray] = {}  # Jt per (foot, sigma), as needed
    for modes in itertools.product(landing_modes, other_modes):
        sticking_found = bool(consistent) and consistent[0].modes[0] is FootMode.STICK
        if sticking_found and modes[0] is not FootMode.STICK:
            break  # (the sticking landings come first: see above)
        rows, directions = [], []
        owners: list[tuple[int, int | None]] = []
        for foot, mode in enumerate(modes):
            jac_x, jac_z = rows_of[foot]
            if mode is FootMode.STICK:
                rows += [jac_x, jac_z]
                directions += [jac_x, jac_z]
                owners += [(foot, 0), (foot, 1)]
            elif mode in _SLIPS:
                sigma = mode.slip_direction
                if (foot, sigma) not in slide_directions:
                    slide_directions[foot, sigma] = jac_z - sigma * mu[foot] * jac_x
                rows.append(jac_z)
                directions.append(slide_directions[foot, sigma])
                owners.append((foot, None))
        magnitudes, qd_plus, determinant = contact_impulse(
            mass_matrix, np.array(rows), np.array(directions).T, qd_minus
        )
        if not determinant > 0:
            if any(mode in _SLIPS for mode in modes):
                singular.append(modes)
            else:
                redundant = True
            continue
        impulses = np.zeros((2, 2))
        for (foot, axis), value in zip(owners, magnitudes, strict=True):
            if axis is None:  # slipping: Lambda_x = -sigma mu Lambda_z
                impulses[foot] = (-modes[foot].slip_direction * mu[foot] * value, value)
            else:
                impulses[foot, axis] = value
        distinct = not any(
            bool((np.abs(qd_plus - c.qd_plus) <= _SAME_VELOCITY).all()) for c in consistent
        )
        if distinct and _impact_consistent(
            modes, impulses, jacobians, qd_plus, mu, other_on_ground
        ):
            consistent.append(ImpactOutcome(modes, impulses, qd_plus))
    if len(consistent) > 1:  # the paper's rule: the sticking impact when its impulse is admissible
        sticking = [c for c in consistent if c.modes[0] is FootMode.STICK]
        consistent = sticking if sticking else consistent
    if len(consistent) == 1:
        return consistent[0]
    names = ", ".join("/".join(m.value for m in c.modes) for c in consistent) or "none"
    if singular and not consistent:
        return Verdict(
            "painleve",
            "no impact is consistent and the slipping impact problem is singular "
            f"(det <= 0) in {len(singular)} mode(s); mu = {mu}",
        )
    if not consistent and redundant:
        return Verdict("contact_redundant", _REDUNDANT)
    if not consistent:
        return Verdict("impact_inconsistent", f"no impact outcome is consistent (mu = {mu})")
    return Verdict("impact_ambiguous", f"several impact outcomes are consistent: {names}")


def _impact_consistent(
    modes: FootModes,
    impulses: np.ndarray,
    jacobians: Sequence[np.ndarray],
    qd_plus: np.ndarray,
    mu: tuple[float, float],
    other_on_ground: bool,
) -> bool:
    for foot, mode in enumerate(modes):
        impulse_x, impulse_z = impulses[foot]
        velocity_x, velocity_z = jacobians[foot] @ qd_plus
        if mode is FootMode.FLIGHT:  # separating from the ground, or already in the air
            if other_on_ground and velocity_z < -GROUND_TOL:
                return False
            continue
        elif impulse_z < 0:
            return False
        elif mode is FootMode.STICK:
            if abs(impulse_x) > mu[foot] * impulse_z:
                return False
        elif not mode.slip_direction * velocity_x > 0:
            return False
    return True
