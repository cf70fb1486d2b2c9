"""The advance loop: integrate to the next guard zero or sample instant, take the transition, go on.

Between events the state follows the closed-loop ODE of the current contact domain, integrated
by compiled, error-controlled Dormand-Prince steps (:mod:`.integrator`); :mod:`.stepping` adapts
the step and locates the first guard zero, and :class:`~.transitions.TransitionRules` takes the
transition there. Under a sample clock, the event-free sample intervals ahead run in one compiled
call (:mod:`.sample_chain`), and this loop takes what the chain cannot: an event, a mode
decision after a new sample, a shorter step. Every method returns None, or the fault that ended
the simulation (already recorded by the rules).

One Zeno limit is taken here instead of a fault: a slide that starts from rest with zero
acceleration, and so stops again at the same instant, is settled over a microsecond probe in
whichever of stick and slip stays consistent (:meth:`AdvanceLoop.settle_unseen_slide`).
"""

from __future__ import annotations

import numpy as np

from slippery_biped_env.dynamics import CompiledFunction
from slippery_biped_env.hybrid.bindings import reference_mode
from slippery_biped_env.hybrid.decisions import GROUND_TOL
from slippery_biped_env.hybrid.domains import Domain, FootMode, edge_name
from slippery_biped_env.hybrid.events import AdvanceResult, Fault, SlideSample
from slippery_biped_env.hybrid.guards import GUARDS, Guard, GuardSlot, slide_speed
from slippery_biped_env.hybrid.recording import TrajectoryRecorder
from slippery_biped_env.hybrid.sample_chain import CHAIN_KINDS
from slippery_biped_env.hybrid.stepping import reached
from slippery_biped_env.hybrid.transitions import TransitionRules
from slippery_biped_env.hybrid.validation import all_finite

__all__ = ["SLIDE_PROBE_S", "AdvanceLoop"]

#: s, the probe over which a slide that cannot be seen to start is settled (far above the
#: shortest step, 1e-9 s, far below any time scale of the robot or of a sample).
SLIDE_PROBE_S = 1e-6
#: Per domain kind, the guards whose value depends on the input (the cone and the normal
#: force): a new sample may leave them non-positive at once.
_INPUT_GUARD_MASKS = {
    kind: np.array(
        [slot.guard in (Guard.SLIP_BACKWARD, Guard.SLIP_FORWARD, Guard.LIFTOFF) for slot in slots]
    )
    for kind, slots in GUARDS.items()
}


class AdvanceLoop:
    """Advances the :class:`~.motion.Motion` of ``rules`` in time, through its events.

    ``max_calls_per_advance`` bounds the compiled integration calls of one advance (reset by
    :meth:`begin`); more is a ``substep_budget`` fault.
    """

    def __init__(
        self, rules: TransitionRules, recorder: TrajectoryRecorder, max_calls_per_advance: int
    ):
        self.rules = rules
        self.biped, self.bindings, self.motion = rules.biped, rules.bindings, rules.motion
        self.log_book, self.stepper, self.sample_clock = (
            rules.log_book,
            rules.stepper,
            rules.sample_clock,
        )
        self.recorder = recorder
        self.max_calls_per_advance = max_calls_per_advance
        self.calls = 0  # compiled integration calls in this advance
        #: Fills a compiled function's inputs from the motion (the stepper's and chains' hook).
        bindings, motion = self.bindings, self.motion
        self._load = lambda function, state, h: bindings.load(function, motion, state, h)
        #: Under a sample clock, the held-input intervals since reset taken by compiled chains
        #: and by the Python loop.
        self.interval_counts = {"chain": 0, "loop": 0}
        #: Whether a sampled advance keeps the end of a held-input interval at which a foot slid
        #: fastest (:meth:`track_slide`), and that sample, since the advance began.
        self.track_slides = False
        self.fastest_slide: SlideSample | None = None

    def advance(self, duration: float, held: np.ndarray) -> AdvanceResult:
        """:meth:`.HybridSimulator.advance` of ``duration`` seconds (checked by the caller) with
        the input ``held``: through the events to the end (or to a fault), and what it did."""
        motion, n = self.motion, self.motion.n
        motion.observed = None
        start_time, start_accounts = motion.time, motion.x[2 * n :].copy()
        start_loss = motion.impact_loss
        end_time = motion.time + duration
        # A new advance: its budget of integration calls starts again, and so does the search
        # for its fastest slide.
        self.calls = 0
        self.fastest_slide = None
        if self.sample_clock is None:
            motion.held = held
            fault = self.run_until(end_time, duration)
        else:
            fault = self.run_sampled(end_time, duration, held)
        if fault is None:
            motion.time = end_time  # absorb round-off of the substep sums
        return AdvanceResult.of_accounts(
            self.log_book.take_pending(),
            motion.time - start_time,
            (motion.x[2 * n :] - start_accounts).tolist(),
            motion.impact_loss - start_loss,
            motion.fault,
            self.fastest_slide,
        )

    def run_until(
        self, end_time: float, duration: float, *, until_impact: bool = False
    ) -> Fault | None:
        """Integrate to ``end_time`` with the held input as it is (or to the first impact)."""
        motion = self.motion
        impacts = motion.impacts
        while not reached(motion.time, end_time):
            self.calls += 1
            if self.calls > self.max_calls_per_advance:
                return self.rules.fault(
                    "substep_budget",
                    f"{self.max_calls_per_advance} integration calls did not finish the "
                    f"{duration:.3g} s asked for (stopped at t = {motion.time:.9f} s)",
                )
            if (fault := self.integrate_until(end_time)) is not None:
                return fault
            if until_impact and motion.impacts != impacts:
                return None
        return None

    def run_sampled(self, end_time: float, duration: float, held: np.ndarray) -> Fault | None:
        """Samples of the controller until ``end_time``, each held until the next.

        The clock runs across calls: the next sample is due one period after the last, which
        was taken at the start or at the last impact (the impact samples at once and restarts
        the clock), so the motion after a touchdown depends on the post-impact state alone,
        however the caller splits time into calls. A new held input (an action) takes effect at
        once, added to the reference torque of the sample being held."""
        clock, motion, rules = self.sample_clock, self.motion, self.rules
        assert clock is not None
        motion.held_per_motor = self.bindings.to_motors(motion.stance, held)
        motion.held = motion.reference_sample + held  # (held is in the stance order now)
        due = clock.is_due(motion.next_sample_s, motion.time)
        if due and (fault := rules.sample(motion.foot_modes[0])) is not None:
            return fault
        settled = False  # whether the contact modes are known to hold under the held input
        chain = None  # the chain that ended the advance, if one did
        while not reached(motion.time, end_time):
            # The event-free intervals ahead in one compiled call. Its first interval checks what
            # settling would (the guards under the new input), so it runs before settling.
            if (taken := self.run_chain(end_time)) is not None:
                if reached(motion.time, end_time):
                    chain = taken
                    break
                if (fault := rules.sample(motion.foot_modes[0])) is not None:
                    return fault  # (it stopped at a sample instant)
                settled = False
            # What the chain cannot take: an event, a mode decision, a shorter step.
            if not settled and (fault := self.settle_contacts()[1]) is not None:
                return fault
            stop = clock.interval_end(motion.next_sample_s, end_time)
            fault = self.run_until(stop, duration, until_impact=clock.resample_at_impact)
            if fault is not None:
                return fault
            self.interval_counts["loop"] += 1
            if self.track_slides:
                self.track_slide()
            settled = True
            if clock.is_due(motion.next_sample_s, motion.time):
                if (fault := rules.sample(motion.foot_modes[0])) is not None:
                    return fault
                settled = False
        if clock.is_due(motion.next_sample_s, motion.time):
            if (fault := rules.sample(motion.foot_modes[0])) is not None:
                return fault  # (a chain that ended at a sample instant)
            held_modes, fault = self.settle_contacts()
            if held_modes:
                # Nothing changes the state before the next advance: an observation before it
                # (the env's, after every period) reads these outputs rather than evaluating.
                motion.observed = self.bindings.of(motion).observe
            return fault
        motion.observed = chain  # (its outputs are the observation at this state, under this input)
        return None

    def run_chain(self, end_time: float) -> CompiledFunction | None:
        """The event-free sample intervals ahead in one compiled call (:mod:`.sample_chain`),
        taken over; the chain (its outputs named as ``observe``'s hold the observation at the
        state it left, under the input held there, until it is evaluated again), or None if it
        took none (an event, or a state the chain does not cover, is next)."""
        motion, chains = self.motion, self.bindings.chains
        if (
            chains is None
            or motion.domain.kind not in CHAIN_KINDS
            or self.recorder.enabled
            or self.stepper.separating
        ):
            return None
        residual = motion.held_per_motor[self.bindings.actuator_order(motion.stance)]
        chain = chains.run(
            (motion.stance, motion.domain.kind),
            self._load,
            state=motion.x,
            tolerance=self.bindings.tolerance,
            time=motion.time,
            end_time=end_time,
            next_sample_s=motion.next_sample_s,
            step_length=self.stepper.step_length,
            reference=motion.reference_sample,
            residual=residual,
            mu=motion.mu,
            reference_mode=reference_mode(motion.foot_modes[0]),
        )
        if chain is None:
            return None
        res, stepper = chain.res, self.stepper
        motion.x, motion.time = res.x_after.copy(), float(res.time_after[0])
        self.interval_counts["chain"] += int(res.intervals[0])
        stepper.guards = res.guards_after.copy()
        stepper.step_length = float(res.step_length_after[0])
        motion.reference_sample = reference = res.reference_after.copy()
        motion.next_sample_s = float(res.next_sample_after[0])
        motion.held = reference + residual
        if self.track_slides:
            # (a speed above the fastest so far is above 0: a foot slid, and the slide's
            # outputs hold its sample; _keep_slide copies what it keeps)
            speed = float(res.slide_speed[0])
            if speed > self._fastest_speed:
                self._keep_slide(float(res.slide_time[0]), speed, res.slide_x, res.slide_held)
        return chain

    def track_slide(self) -> None:
        """Keep the current state, the end of a held-input interval (a sample instant, an impact
        or the advance's end), if a foot slides there faster than at any such end of this
        advance so far. The sample chains pick among their kept intervals' ends by the same rule
        (:func:`.guards.slide_speed` on the guards under the input held over the interval, the
        first of equal speeds), so the sample kept is the same whichever took the interval."""
        motion = self.motion
        kind = motion.domain.kind
        if kind not in ("slip", "double"):
            return
        sliding = [
            float(mode not in (FootMode.STICK, FootMode.FLIGHT)) for mode in motion.contacts.modes
        ]
        speed = float(slide_speed(kind, self.stepper.guards, sliding))
        if speed > self._fastest_speed:
            self._keep_slide(motion.time, speed, motion.x, motion.held)

    @property
    def _fastest_speed(self) -> float:
        return 0.0 if self.fastest_slide is None else self.fastest_slide.speed

    def _keep_slide(self, time: float, speed: float, state: np.ndarray, held: np.ndarray) -> None:
        """The :class:`.SlideSample` at ``state`` (of the current domain) under ``held``. Both
        may be a chain's output buffers, which its next evaluation overwrites: what the sample
        keeps is copied."""
        motion, n = self.motion, self.motion.n
        observation = self.bindings.observe(motion, motion.domain, held, state=state)
        self.fastest_slide = SlideSample(
            time=time,
            speed=speed,
            q=state[:n].copy(),
            qd=state[n : 2 * n].copy(),
            qdd=observation.qdd,
            torque=observation.torque,
            stance_leg=motion.stance,
            modes=motion.foot_modes,
        )

    def settle_contacts(self) -> tuple[bool, Fault | None]:
        """After a new sample: decide the contact modes again if the new input leaves the
        current ones (a cone or normal-force guard not positive): the contact problem now has
        a known input. First: True if they hold (the domain's ``observe`` function then holds
        its outputs at the current state and input); second: the fault of the decision."""
        motion = self.motion
        kind = motion.domain.kind
        guards = self.bindings.evaluate_observe(motion).res.guards
        if (guards[_INPUT_GUARD_MASKS[kind]] <= 0).any():
            return False, self.rules.resolve_contacts(stopped=None, always_log=False)
        self.stepper.guards = guards.copy()
        return True, None

    def integrate_until(self, end_time: float) -> Fault | None:
        """One compiled call towards ``end_time`` (:class:`.stepping.EventStepper`), then the
        transition of the guard that reached zero in it, if one did."""
        motion, bindings = self.motion, self.bindings
        outcome = self.stepper.advance(
            bindings.of(motion),
            self._load,
            motion.x,
            motion.time,
            end_time,
        )
        if self.recorder.enabled and outcome.substeps.shape[1]:  # (off the hot path)
            self.recorder.steps(
                outcome.start_time,
                outcome.step_length,
                outcome.substeps,
                motion.stance,
                motion.domain,
                bindings.to_motors(motion.stance, motion.held),
            )
        motion.x, motion.time = outcome.state.copy(), outcome.time
        if outcome.fault is not None:
            reason, detail = outcome.fault.reason, outcome.fault.detail
            if reason == "step_underflow":
                observation = bindings.observe(motion, motion.domain, motion.held)
                detail += f" (contact force {observation.contact_force} N)"
            return self.rules.fault(reason, detail)
        if outcome.located:
            self.record_sample()
        if outcome.guard is None:
            return None
        if self.unseen_slide(outcome.guard):
            settled, fault = self.settle_unseen_slide(end_time)
            if settled:
                return fault
        return self.rules.handle(outcome.guard)

    def unseen_slide(self, slot: GuardSlot) -> bool:
        """A slide entered from rest at this very instant stops again at once: its acceleration
        is zero to round-off, so no step, however short, sees the foot move."""
        motion = self.motion
        if slot.guard is not Guard.STOP or motion.domain.kind != "slip":
            return False
        events = self.log_book.events
        if (
            not events
            or events[-1].time != motion.time
            or events[-1].domain_after is not motion.domain
        ):
            return False
        velocity = self.biped.evaluate(motion.q, motion.qd).feet[motion.stance].velocity[0]
        return abs(float(velocity)) <= GROUND_TOL

    def settle_unseen_slide(self, end_time: float) -> tuple[bool, Fault | None]:
        """The limit of a slide that cannot be seen to start (:meth:`unseen_slide`).

        Left alone, the slide stops at once, the foot at rest slides again, and the events
        accumulate at one instant (``zeno``). At rest with zero slip acceleration the stick
        solution lies on the cone boundary: sticking and slipping give the same motion there,
        and the sequence converges to whichever of the two stays consistent as time goes on
        (the Filippov solution). Both are tried over a probe of ``SLIDE_PROBE_S``, sticking first
        (static friction), each kept only if every guard of its domain is positive at the end;
        the probe, far shorter than any time scale of the robot, becomes the first step of the
        mode kept. False (neither mode holds over the probe: the fault stands) leaves the state
        untouched; second, the fault that logging the edge may bring (Zeno)."""
        motion = self.motion
        probe = min(SLIDE_PROBE_S, end_time - motion.time)
        if probe <= 0:
            return False, None
        before = self.rules.snapshot()
        for domain in (Domain.STICK, motion.domain):
            step = self.bindings.of(motion, domain).step
            self.bindings.load(step, motion, motion.x, probe, domain)
            step.evaluate()
            res = step.res
            if not (all_finite(res.x_next) and res.error[0] <= 1.0):
                continue
            if not (res.guards > 0).all():
                continue
            motion.x, motion.time = res.x_next.copy(), motion.time + probe
            if domain is not motion.domain:
                motion.domain = domain
                edge = edge_name(before.domain, domain, impact=False)
                if (fault := self.rules.log(before, edge)) is not None:
                    return True, fault
            self.stepper.guards = res.guards.copy()
            self.record_sample()
            return True, None
        return False, None

    def record_sample(self) -> None:
        """The current state in the trajectory recording, if one is kept."""
        if not self.recorder.enabled:
            return
        motion = self.motion
        self.recorder.sample(
            motion.time,
            motion.x,
            motion.stance,
            motion.domain,
            self.bindings.to_motors(motion.stance, motion.held),
        )
