"""What every compiled domain watches: its guards, by kind and by foot, in output order.

A guard is a function of the state that is positive inside its domain and crosses zero at an
event. The compiled functions return each domain kind's guards as one vector (in the order of
:data:`GUARDS`); the stepper finds which entry crossed and the simulator takes the transition
that the entry's :class:`Guard` and foot name. Both read this one table, so no index or string is
matched across modules.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from slippery_biped_env.hybrid.arithmetic import NUMERIC, Arithmetic

__all__ = [
    "DOUBLE_PAINLEVE_GUARD",
    "ENTRY_STRICT",
    "GUARDS",
    "PAINLEVE_GUARD",
    "Guard",
    "GuardSlot",
    "guard_index",
    "slide_speed",
]


class Guard(str, Enum):
    """The kinds of guard (each with the event it detects)."""

    #: mu lambda_z - lambda_x: lambda_x reaches +mu lambda_z, the foot starts slipping backward.
    SLIP_BACKWARD = "slip_backward"
    #: mu lambda_z + lambda_x: lambda_x reaches -mu lambda_z, the foot starts slipping forward.
    SLIP_FORWARD = "slip_forward"
    #: sigma xd_s: the slip velocity reaches zero.
    STOP = "stop"
    #: lambda_z: the normal force reaches zero.
    LIFTOFF = "liftoff"
    #: J_z D^-1 Jt^T (single support) or det A (double support): a Painleve singularity.
    PAINLEVE = "painleve"
    #: The swing (other) foot's height.
    TOUCHDOWN = "touchdown"
    #: The stance foot's height, in flight.
    STANCE_TOUCHDOWN = "stance_touchdown"
    #: sigma (x_b - x_s): the slipping foot reaches a friction-patch boundary.
    PATCH = "patch"


#: Feet of double support, in the order of the compiled functions' per-foot inputs.
_FOOT_NAMES = ("stance", "other")


@dataclass(frozen=True)
class GuardSlot:
    """One entry of a domain's guard vector: a guard, and the foot it belongs to in double
    support (0 the stance foot, 1 the other; ``None`` in single support and flight, or for the
    whole system)."""

    guard: Guard
    foot: int | None = None

    @property
    def name(self) -> str:
        """``"liftoff"``, or ``"liftoff_other"`` for a foot of double support."""
        if self.foot is None:
            return self.guard.value
        return f"{self.guard.value}_{_FOOT_NAMES[self.foot]}"

    @property
    def is_touchdown(self) -> bool:
        return self.guard in (Guard.TOUCHDOWN, Guard.STANCE_TOUCHDOWN)


def _slots(*guards: Guard) -> tuple[GuardSlot, ...]:
    return tuple(GuardSlot(guard) for guard in guards)


#: Guard slots of each domain kind, in the order the compiled functions return them.
GUARDS: dict[str, tuple[GuardSlot, ...]] = {
    "stick": _slots(Guard.SLIP_BACKWARD, Guard.SLIP_FORWARD, Guard.LIFTOFF, Guard.TOUCHDOWN),
    "slip": _slots(Guard.STOP, Guard.LIFTOFF, Guard.PAINLEVE, Guard.TOUCHDOWN, Guard.PATCH),
    "flight": _slots(Guard.STANCE_TOUCHDOWN, Guard.TOUCHDOWN),
    # Double support, per foot (stance foot first, then the other): the cone guards of a sticking
    # foot, the slip-velocity and patch guards of a slipping one (each 1 where it does not apply),
    # the normal force; then det A of the two-contact problem (the Painleve quantity).
    "double": (
        *(
            GuardSlot(guard, foot)
            for foot in range(2)
            for guard in (
                Guard.SLIP_BACKWARD,
                Guard.SLIP_FORWARD,
                Guard.STOP,
                Guard.LIFTOFF,
                Guard.PATCH,
            )
        ),
        GuardSlot(Guard.PAINLEVE),
    ),
}


def guard_index(kind: str, guard: Guard, foot: int | None = None) -> int:
    """Where ``guard`` (of ``foot``) sits in the guard vector of domain ``kind``."""
    return GUARDS[kind].index(GuardSlot(guard, foot))


#: Index of the Painleve quantity J_z D^-1 Jt^T among the slip guards.
PAINLEVE_GUARD = guard_index("slip", Guard.PAINLEVE)
#: Index of det A, the two-contact Painleve quantity, among the double-support guards.
DOUBLE_PAINLEVE_GUARD = guard_index("double", Guard.PAINLEVE)

#: Guards that may start at zero when their domain is entered but must be positive once it has
#: run for one step (the foot must then slide in its direction, the force must push); any other
#: guard changes sign only by crossing. Touchdown guards are excluded: a foot that has just left
#: the ground starts at zero height, and its upward velocity is checked at the impact itself.
ENTRY_STRICT: dict[str, np.ndarray] = {
    kind: np.array([not slot.is_touchdown for slot in slots]) for kind, slots in GUARDS.items()
}


#: Where each sliding kind of domain holds ``Guard.STOP``: its one foot's slot in single support,
#: the stance foot's and the other's in double support.
_STOP_SLOTS = {
    "slip": (guard_index("slip", Guard.STOP),),
    "double": (guard_index("double", Guard.STOP, 0), guard_index("double", Guard.STOP, 1)),
}


def slide_speed(
    kind: str, guards: Any, sliding: Any = (1.0, 1.0), ops: Arithmetic = NUMERIC
) -> Any:
    """How fast the fastest sliding foot slides, m/s, read off the guards of a domain of ``kind``
    (0 where no foot slides).

    ``Guard.STOP`` is sigma xd_s, the foot's speed in the direction it slides, positive while it
    slides. In double support ``sliding`` flags (1 or 0, stance foot first) the feet that slide:
    a sticking foot's slot holds a placeholder 1. Written once for numbers and for CasADi
    expressions (:mod:`.arithmetic`), because the sample chains and the Python loop must pick
    the same sample (the fastest of a control period, which the friction estimate reads)."""
    if kind == "slip":
        return guards[_STOP_SLOTS["slip"][0]]
    if kind == "double":
        stance, other = _STOP_SLOTS["double"]
        return ops.maximum(sliding[0] * guards[stance], sliding[1] * guards[other])
    return 0.0
