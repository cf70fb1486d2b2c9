"""Trajectory recording: every integration step and event of a simulation, for plots and tests."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slippery_biped_env.hybrid.domains import Domain

__all__ = ["Trajectory", "TrajectoryRecorder"]


@dataclass(frozen=True)
class Trajectory:
    """Recorded samples: one row per integration step or event, MuJoCo dof order."""

    time: np.ndarray  # (N,), s
    q: np.ndarray  # (N, n)
    qd: np.ndarray  # (N, n)
    stance_leg: list[str]
    domain: list[Domain]
    #: (N, m): the input held at each row, per motor (MuJoCo actuator order, N m, before
    #: saturation): the held input of ``advance``, plus a sampled controller's torque.
    held_input: np.ndarray


class TrajectoryRecorder:
    """Keeps blocks of states (columns of the simulator's state ``(q, qd, accounts)``)."""

    def __init__(self, n: int, enabled: bool):
        self.n = n
        self.enabled = enabled
        self._blocks: list[tuple[np.ndarray, np.ndarray, str, Domain, np.ndarray]] = []

    def clear(self) -> None:
        self._blocks = []

    def sample(
        self,
        time: float,
        state: np.ndarray,
        stance_leg: str,
        domain: Domain,
        held_input: np.ndarray,
    ) -> None:
        """One state, at an event or a start (``held_input`` per motor)."""
        if self.enabled:
            block = (np.array([time]), state[:, None].copy(), stance_leg, domain, held_input.copy())
            self._blocks.append(block)

    def steps(
        self,
        start_time: float,
        h: float,
        states: np.ndarray,
        stance_leg: str,
        domain: Domain,
        held_input: np.ndarray,
    ) -> None:
        """The substeps of one compiled call, of length ``h`` each, from ``start_time``."""
        if self.enabled and states.shape[1]:
            times = start_time + h * np.arange(1, states.shape[1] + 1)
            self._blocks.append((times, states.copy(), stance_leg, domain, held_input.copy()))

    def trajectory(self) -> Trajectory:
        if not self.enabled:
            raise RuntimeError("construct the simulator with record=True to keep a trajectory")
        n = self.n
        states = np.concatenate([x for _, x, _, _, _ in self._blocks], axis=1)
        return Trajectory(
            time=np.concatenate([t for t, _, _, _, _ in self._blocks]),
            q=states[:n].T.copy(),
            qd=states[n : 2 * n].T.copy(),
            stance_leg=[leg for t, _, leg, _, _ in self._blocks for _ in t],
            domain=[domain for t, _, _, domain, _ in self._blocks for _ in t],
            held_input=np.array([u for t, _, _, _, u in self._blocks for _ in t]),
        )
