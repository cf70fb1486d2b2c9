"""The exact stick/slip hybrid simulator behind the backend interface (``physics="hybrid"``).

A thin adapter: every call goes straight to :class:`~slippery_biped_env.hybrid.HybridSimulator`,
and the snapshot is one compiled ``observe`` call, as the env made before the interface existed,
so the interface costs no speed and loses no information (the simulator itself stays reachable
as :attr:`HybridBackend.simulator`, with its full event records).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.envs.backend import PeriodReport, PhysicsBackend, Snapshot
from slippery_biped_env.hybrid import FrictionField, HybridSimulator
from slippery_biped_env.hybrid.controller import Controller
from slippery_biped_env.hybrid.domains import FootModes
from slippery_biped_env.hybrid.events import AdvanceResult, Event
from slippery_biped_env.hybrid.sampling import SampleClock
from slippery_biped_env.hybrid.steps import StepCounter

__all__ = ["HybridBackend"]

#: The env integrates to 1e-8 per step (the simulator's default, ``DEFAULT_TOLERANCE``, is 1e-9),
#: which lets the step grow to 2.5 ms between events: twice the speed, energy still balanced to
#: ~1e-7 J per period.
MAX_SUBSTEP_S, SUBSTEPS_PER_CALL, TOLERANCE = 2.5e-3, 4, 1e-8


class HybridBackend:
    """:class:`HybridSimulator` as a :class:`~slippery_biped_env.envs.backend.PhysicsBackend`."""

    def __init__(
        self,
        biped: BipedDynamics,
        controller: Controller,
        *,
        max_substep_s: float = MAX_SUBSTEP_S,
        substeps_per_call: int = SUBSTEPS_PER_CALL,
        tolerance: float = TOLERANCE,
        sample_clock: SampleClock | None = None,
        track_slides: bool = False,
    ):
        self.biped = biped
        self.simulator = HybridSimulator(
            biped,
            controller,
            max_substep=max_substep_s,
            substeps_per_call=substeps_per_call,
            tolerance=tolerance,
            sample_clock=sample_clock,
            track_slides=track_slides,
        )
        self._steps = StepCounter()

    @property
    def controller_parameters(self) -> np.ndarray:
        return self.simulator.controller_parameters

    @controller_parameters.setter
    def controller_parameters(self, values: np.ndarray) -> None:
        self.simulator.controller_parameters = values

    @property
    def q(self) -> np.ndarray:
        return self.simulator.q

    @property
    def qd(self) -> np.ndarray:
        return self.simulator.qd

    @property
    def stance_leg(self) -> str:
        return self.simulator.stance_leg

    def foot_position(self, leg: str) -> np.ndarray:
        return self.simulator.foot_position(leg)

    def set_ground(self, field: FrictionField) -> None:
        self.simulator.friction = field

    def start_at_touchdown(
        self, q: np.ndarray, qd_minus: np.ndarray, stance_leg: str
    ) -> PeriodReport:
        sim = self.simulator
        events = sim.reset_at_touchdown(q, qd_minus, stance_leg)
        self._steps.reset(sim.time)
        records, steps, impacts = self._event_records(events)
        report = PeriodReport(records, steps, impacts=impacts)
        report.impact_loss = sim.totals["impact_loss"]
        if sim.fault is not None:
            report.termination, report.termination_detail = sim.fault.reason, str(sim.fault)
        return report

    def advance(self, duration_s: float, held_input: np.ndarray) -> PeriodReport:
        result: AdvanceResult = self.simulator.advance(duration_s, held_input)
        fastest_slide = None
        if (slide := result.fastest_slide) is not None:
            torque = self.biped.labellings[slide.stance_leg].torques_to_mujoco(slide.torque)
            grounded = self._grounded(slide.stance_leg, slide.modes)
            fastest_slide = (slide.q, slide.qd, slide.qdd, torque, grounded)
        records, steps, impacts = self._event_records(result.events)
        fault = result.fault
        return PeriodReport(  # (positional, as the snapshot below: once every period)
            records,
            steps,
            result.motor_work,
            result.positive_work,
            result.friction_work,
            result.slip_distance,
            result.impact_loss,
            None if fault is None else fault.reason,
            None if fault is None else str(fault),
            impacts,
            fastest_slide,
        )

    def get_state(self) -> dict[str, Any]:
        """The simulator's full state and the step count's, for :meth:`set_state`."""
        return {"simulator": self.simulator.get_state(), "last_step": self._steps.last_step_time}

    def set_state(self, state: dict[str, Any]) -> None:
        self.simulator.set_state(state["simulator"])
        self._steps.last_step_time = state["last_step"]

    def _grounded(self, stance_leg: str, modes: FootModes) -> dict[str, bool]:
        """Which feet are on the ground, by leg, from the (stance foot, other foot) modes."""
        order = (stance_leg, self.biped.labellings[stance_leg].swing_leg)
        return {leg: mode.kind != "flight" for leg, mode in zip(order, modes, strict=True)}

    def _event_records(self, events: list[Event]) -> tuple[list[dict[str, Any]], int, list[Any]]:
        """A period's events as its report gives them: their records, the steps among them
        (:mod:`~slippery_biped_env.hybrid.steps` defines what a step is) and the impacts."""
        if not events:  # (most periods: nothing to count or record)
            return [], 0, []
        impacts = []
        for event in events:
            if event.is_impact and event.modes_after is not None:
                grounded = self._grounded(event.stance_after, event.modes_after)
                impacts.append((event.q_after, event.qd_before, event.qd_after, grounded))
        records = [{"time": event.time, "edge": event.edge} for event in events]
        return records, len(self._steps.steps_in(events)), impacts

    def snapshot(self) -> Snapshot:
        sim = self.simulator
        torque, reference_torque, contact_forces, qdd = sim.readings()
        stance_mode, other_mode = sim.foot_modes
        return Snapshot(  # (positional: eleven keywords cost 0.7 % of an event-free step)
            sim.q,
            sim.qd,
            qdd,
            sim.stance_leg,
            sim.domain.kind,
            (stance_mode.kind, other_mode.kind),
            sim.mu,
            contact_forces,
            torque,
            reference_torque,
            sim.totals,
        )


if TYPE_CHECKING:  # the backend seam: the type checker holds this class to the Protocol
    _BACKEND: type[PhysicsBackend] = HybridBackend
