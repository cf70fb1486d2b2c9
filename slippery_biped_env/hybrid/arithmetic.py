"""Scalar rules written once for numbers and for CasADi expressions.

A few of the simulator's rules (when a sample is due, where a held input ends, how the step
length grows) are evaluated both by the Python loop and inside compiled code
(:mod:`.sample_chain`), which must reproduce the loop's decisions exactly. Each rule is written
once against the three operations below, so the two cannot drift apart: :data:`NUMERIC` runs it
on floats, :data:`SYMBOLIC` builds the same arithmetic as a CasADi expression (IEEE operations
in the same order, so compiled without floating-point contraction it gives the same bits).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca

__all__ = ["NUMERIC", "SYMBOLIC", "Arithmetic"]


def _select_number(condition: Any, if_true: Any, if_false: Any) -> Any:
    return if_true if condition else if_false


@dataclass(frozen=True)
class Arithmetic:
    """``minimum``, ``maximum`` and ``select(condition, if_true, if_false)`` of one kind of value
    (the rest, ``+ - * / ** < <=``, is the values' own)."""

    minimum: Callable[[Any, Any], Any]
    maximum: Callable[[Any, Any], Any]
    select: Callable[[Any, Any, Any], Any]


NUMERIC = Arithmetic(min, max, _select_number)
SYMBOLIC = Arithmetic(ca.fmin, ca.fmax, ca.if_else)
