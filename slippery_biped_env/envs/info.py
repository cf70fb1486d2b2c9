"""The env's ``info`` dict, as a dict whose deep copy costs a fraction of ``copy.deepcopy``'s.

SB3's ``DummyVecEnv`` deep-copies every env's info at every step (``deepcopy(self.buf_infos)``).
The env's info holds two dozen entries (SPEC's keys): floats, strings, small numpy arrays and the
period's event records. ``copy.deepcopy`` walks every one of them through its generic dispatch
and memo, and on this env it cost PPO about a sixth of its step time, more than the env's own
observation, reward and info together. :class:`StepInfo` is a plain ``dict`` (every reader,
wrapper and pickle sees one) that copies what it holds by kind: immutable atoms as they are,
arrays with ``ndarray.copy``, anything else with ``copy.deepcopy``. The copy is as deep as
``copy.deepcopy``'s, so a caller that changes it cannot change the env's.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

__all__ = ["StepInfo"]

#: Values that a deep copy may share: immutable, and holding nothing mutable.
_ATOMS = frozenset({float, int, bool, str, type(None)})


class StepInfo(dict):
    """A step's (or reset's) info: a ``dict`` whose ``copy.deepcopy`` is quick."""

    __slots__ = ()

    def __deepcopy__(self, memo: dict[int, Any]) -> StepInfo:
        copied = StepInfo(self)  # (every entry at once: the atoms are shared, the rest replaced)
        memo[id(self)] = copied
        for key, value in self.items():
            kind = value.__class__
            if kind is np.ndarray:  # (the commonest entry that is not an atom: no call)
                copied[key] = value.copy()
            elif kind not in _ATOMS:
                copied[key] = _copied(value, memo)
        return copied


def _copied(value: Any, memo: dict[int, Any]) -> Any:
    """A deep copy of ``value``: by kind where that is quick, else by ``copy.deepcopy``."""
    kind = value.__class__
    if kind in _ATOMS:
        return value
    if kind is np.ndarray:
        return value.copy()
    if kind is tuple and _ATOMS.issuperset(map(type, value)):  # (map: no generator)
        return value
    if kind is list:  # (the period's events: records of atoms)
        return [_copied(item, memo) for item in value]
    if kind is dict and _ATOMS.issuperset(map(type, value.values())):
        return dict(value)
    return copy.deepcopy(value, memo)
