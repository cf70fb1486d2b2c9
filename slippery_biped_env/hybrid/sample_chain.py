"""Event-free runs of held samples in one compiled call: the sampled simulator's fast path.

Under a sample clock the simulator's Python loop does the same four things at every sample (1 ms
at ``SlipperyBiped-v2``'s rate): evaluate the reference torque, check that the new input keeps
the contact modes (a cone or normal-force guard that is not positive under it needs a new mode
decision), take one error-controlled step to the next sample, and scan that step's guards. Between
events every answer is "go on", and what it costs is Python's bookkeeping, several times the
physics. A *sample chain* does those steps for up to ``slots`` consecutive sample intervals in
one compiled call:

    chain(x, <domain inputs>, tol, time, end_time, next_sample, step_length, reference,
          residual, reference_p, reference_mu, reference_sigma, reference_mode)
        -> (intervals, x_after, time_after, guards_after, step_length_after,
            reference_after, next_sample_after, slide_speed, slide_time, slide_x, slide_held,
            <the domain's observe outputs after them>)

The first interval holds the input the simulator holds now (``reference + residual``, its
sample taken already); every later one starts with a new sample. The chain plans the intervals
as the Python loop does (each ends at the next sample or at ``end_time``), steps each with one
Dormand-Prince step, and keeps the longest prefix in which the Python loop would have done
nothing but step:

* every guard positive at the interval's start, under its new input (else the loop would decide
  the contact modes again), and at its end (else an event lies inside);
* the step's error norm at most one, and the interval no longer than the step length (else the
  loop would take shorter steps);
* every state and torque finite.

Every interval after the first is a conditional call: once one is not kept (or the end is
reached) the rest are skipped, so a chain costs what it keeps, not its ``slots``. It returns how
many intervals it kept and the values after them. The schedule and the step-length
rule are the Python loop's own functions, evaluated symbolically (:mod:`.arithmetic`), and the
step is composed from the very pieces of the loop's compiled functions (the domain's right-hand
side with its guards, its Dormand-Prince core, the controller's reference expression), so a kept
interval is the step that loop would have taken, bit for bit. The first interval not kept is left
to the Python loop, which locates its event, shortens its step or decides the modes again; the
chain is tried again after it. The Python loop therefore remains the reference implementation and
the path of every event; ``HybridSimulator(samples_per_call=None)`` uses it alone.

Of the kept intervals' ends it also returns the one at which a foot slid fastest
(:func:`.guards.slide_speed`, 0 if none slid), with the state there and the input held up to it:
the sample that the robot's friction estimate reads from a slide (the Python loop tracks the
same ends, :meth:`.AdvanceLoop.track_slide`).

The chain also returns what the domain's ``observe`` function gives at the state it leaves,
under the input held there (the same function, so the same numbers). When a chain ends the
control period, that is the observation the env reads next, without another call.

Only the contact domains that last (sticking, slipping, double support) have chains; flight is
left to the Python loop.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from slippery_biped_env.dynamics import CompiledFunction
from slippery_biped_env.hybrid.arithmetic import SYMBOLIC
from slippery_biped_env.hybrid.guards import slide_speed
from slippery_biped_env.hybrid.integrator import OBSERVE_OUTPUTS, DomainFunctions
from slippery_biped_env.hybrid.sampling import STANCE_MODES, ReferenceTorque, SampleClock
from slippery_biped_env.hybrid.stepping import (
    InputLoader,
    grown_step_length,
    reached,
    takes_single_step,
)

__all__ = ["CHAIN_KINDS", "SampleChains"]

#: The domain kinds that have chains.
CHAIN_KINDS = ("stick", "slip", "double")
#: Inputs of a chain after the domain's own (and its tolerance), by name.
_CHAIN_INPUTS = (
    "time",
    "end_time",
    "next_sample",
    "step_length",
    "reference",
    "residual",
    "reference_p",
    "reference_mu",
    "reference_sigma",
    "reference_mode",
)
#: The reference's inputs after (q, qd), among those.
_REFERENCE_INPUTS = ("reference_p", "reference_mu", "reference_sigma", "reference_mode")
#: Its outputs.
_CHAIN_OUTPUTS = (
    "intervals",
    "x_after",
    "time_after",
    "guards_after",
    "step_length_after",
    "reference_after",
    "next_sample_after",
    "slide_speed",
    "slide_time",
    "slide_x",
    "slide_held",
)


class SampleChains:
    """The compiled chains of every (stance leg, domain kind) in :data:`CHAIN_KINDS`.

    Args:
        functions: the simulator's domain functions (their symbolic ``rhs`` and ``core``).
        reference: the sampled controller (its symbolic expression per stance leg).
        clock: the sample clock (its period and slack are compiled in).
        max_substep: the stepper's longest step, s (compiled in).
        slots: sample intervals per call. One more than the samples in a control period covers a
            period whose samples are not aligned with it (after an impact restarts the clock).
        library_name: the compiled library's name (its cache key adds a hash of the source).
    """

    def __init__(
        self,
        functions: dict[tuple[str, str], DomainFunctions],
        reference: ReferenceTorque,
        clock: SampleClock,
        max_substep: float,
        slots: int,
        *,
        library_name: str,
        compile: bool = True,
    ):
        if slots < 1:
            raise ValueError(f"a sample chain needs at least one interval per call, not {slots}")
        self.slots = int(slots)
        self._reference = reference
        keys = [key for key in functions if key[1] in CHAIN_KINDS]
        built = [
            _chain(
                functions[key],
                reference.expressions[key[0]],
                clock,
                float(max_substep),
                self.slots,
                name=library_name,
            )
            for key in keys
        ]
        compiled = CompiledFunction.bundle(built, library_name, compile=compile)
        self._chains = dict(zip(keys, compiled, strict=True))

    def run(
        self,
        key: tuple[str, str],
        load_inputs: InputLoader,
        *,
        state: np.ndarray,
        tolerance: float,
        time: float,
        end_time: float,
        next_sample_s: float,
        step_length: float,
        reference: np.ndarray,
        residual: np.ndarray,
        mu: float,
        reference_mode: tuple[str, float],
    ) -> CompiledFunction | None:
        """The longest event-free prefix of the intervals from ``time`` towards ``end_time``:
        the chain, evaluated, whose outputs (``res``, named as in the module docstring) hold
        what the kept intervals leave until its next evaluation. The caller takes them over at
        once (read there, rather than copied into a result of their own: that cost as much as
        reading them, once per control period). ``None``: not even the first interval is free
        of events.

        ``load_inputs`` fills the domain's inputs (the held input of the first interval among
        them) as for its ``step``. ``reference`` is the torque of the sample held now and
        ``residual`` the caller's held input, both in stance order; every new sample adds
        ``residual`` to a reference that sees ``mu`` and the stance foot's ``reference_mode``
        (its name and sigma, as :class:`ReferenceTorque` takes them).
        """
        chain = self._chains[key]
        arg = chain.arg
        load_inputs(chain, state, 0.0)
        arg.tol[0] = tolerance
        arg.time[0], arg.end_time[0], arg.next_sample[0] = time, end_time, next_sample_s
        arg.step_length[0] = step_length
        arg.reference[...] = reference
        arg.residual[...] = residual
        arg.reference_p[...] = self._reference.parameters
        mode, sigma = reference_mode
        arg.reference_mu[0], arg.reference_sigma[0] = mu, sigma
        arg.reference_mode[0] = STANCE_MODES[mode]
        chain.evaluate()
        return chain if chain.res.intervals[0] else None


def _positive_and_finite(values: ca.MX) -> ca.MX:
    """1 if every entry is positive and finite (min and max skip a NaN; a sum keeps it)."""
    return ca.logic_and(ca.mmin(values) > 0, _finite(values))


def _finite(values: ca.MX) -> ca.MX:
    return ca.fabs(ca.sum1(values)) < ca.inf


def _chain(
    functions: DomainFunctions,
    reference: ca.Function,
    clock: SampleClock,
    max_substep: float,
    slots: int,
    *,
    name: str,
) -> ca.Function:
    """The chain of one (stance leg, domain kind) (see the module docstring)."""
    ops = SYMBOLIC
    rhs, core, observation = functions.rhs, functions.core, functions.observation
    names = [label for label in core.name_in() if label not in ("z", "h", "tol")]
    inputs = [ca.MX.sym(label, core.size1_in(core.index_in(label))) for label in names]
    nx = rhs.size1_in(0)
    n = reference.size1_in(reference.index_in("q"))
    m = reference.size1_out(0)
    x0, tol = ca.MX.sym("x", nx), ca.MX.sym("tol")
    extra = {label: ca.MX.sym(label) for label in _CHAIN_INPUTS}
    for label in ("reference", "residual"):
        extra[label] = ca.MX.sym(label, m)
    extra["reference_p"] = ca.MX.sym("reference_p", reference.size1_in(reference.index_in("p")))
    end_time, residual = extra["end_time"], extra["residual"]
    held_index = names.index("v")

    reference_inputs = [extra[label] for label in _REFERENCE_INPUTS]
    if functions.kind == "double":  # (the feet that slide: on the ground, not sticking)
        contact, stick = inputs[names.index("contact")], inputs[names.index("stick")]
        sliding = [contact[foot] * (1 - stick[foot]) for foot in range(2)]
    else:
        sliding = [ca.MX(1), ca.MX(1)]

    def interval(values: list[ca.MX], first: bool) -> list[ca.MX]:
        """One sample interval: the running values after it (unchanged once not ``kept``)."""
        x, time, next_sample, step_length, sample, kept, intervals, guards_kept, next_kept = values[
            :9
        ]
        held_kept = values[9]  # (the input held in the last kept interval)
        fastest, slide_time, slide_x, slide_held = values[10:14]  # (where a foot slid fastest)
        live = ca.logic_and(kept, ca.logic_not(reached(time, end_time, ops)))
        length = clock.interval_end(next_sample, end_time, ops) - time
        h = ops.select(live, length, 0.0)
        if first:  # the held input, its sample taken already
            torque, held = sample, inputs[held_index]
        else:  # every later interval starts with a sample
            torque = reference(x[:n], x[n : 2 * n], *reference_inputs)
            held = torque + residual
        arguments = list(inputs)
        arguments[held_index] = held
        derivative, at_start = rhs(x, *arguments)
        z_next, at_end, error = core(ca.vertcat(x, derivative), *arguments, h, tol)
        x_next = z_next[:nx]
        clear = ca.logic_and(live, _positive_and_finite(at_start))
        clear = ca.logic_and(clear, _positive_and_finite(at_end))
        clear = ca.logic_and(clear, ca.logic_and(error <= 1.0, _finite(x_next)))
        clear = ca.logic_and(clear, _finite(torque))
        clear = ca.logic_and(clear, takes_single_step(step_length, max_substep, length, ops))
        kept = ca.logic_and(kept, clear)
        x = ops.select(kept, x_next, x)
        speed = slide_speed(functions.kind, at_end, sliding, ops)
        faster = ca.logic_and(kept, speed > fastest)
        fastest = ops.select(faster, speed, fastest)
        slide_time = ops.select(faster, time + length, slide_time)
        slide_x = ops.select(faster, x_next, slide_x)
        slide_held = ops.select(faster, held, slide_held)
        guards_kept = ops.select(kept, at_end, guards_kept)
        step_length = ops.select(
            kept, grown_step_length(step_length, length, error, max_substep, ops), step_length
        )
        sample = ops.select(kept, torque, sample)
        held_kept = ops.select(kept, held, held_kept)
        next_kept = ops.select(kept, next_sample, next_kept)
        intervals = intervals + kept
        time = ops.select(kept, time + length, time)  # (as the stepper adds one step)
        due = clock.is_due(next_sample, time)
        next_sample = ops.select(ca.logic_and(kept, due), time + clock.period_s, next_sample)
        kept = ca.logic_and(kept, due)  # not due: the caller's interval ended before a sample
        return [
            *(x, time, next_sample, step_length, sample, kept, intervals, guards_kept, next_kept),
            *(held_kept, fastest, slide_time, slide_x, slide_held),
        ]

    # Running values of the loop (``kept``: 1 while every interval so far was kept).
    values = [
        x0,
        extra["time"],
        extra["next_sample"],
        extra["step_length"],
        extra["reference"],
        ca.MX(1),
        ca.MX(0),
        ca.MX.zeros(core.size1_out(core.index_out("guards"))),
        extra["next_sample"],
        inputs[held_index],
        ca.MX(0),
        extra["time"],
        x0,
        inputs[held_index],
    ]
    values = interval(values, first=True)
    if slots > 1:
        # Every later interval is one function, called only while the chain is live (kept so
        # far, its end not reached): a chain that stops at an event, or ends before its last
        # slot, costs no more than what it kept. An interval that is not live leaves the running
        # values as they are (all but ``kept``, which only later intervals read, and they are not
        # live either), so skipping it (the identity) gives the chain's outputs unchanged.
        running = [ca.MX.sym(f"v{i}", value.sparsity()) for i, value in enumerate(values)]
        constants = [*inputs, tol, *extra.values()]
        body = ca.Function("interval", [*running, *constants], interval(running, first=False))
        skip = ca.Function("skip", [*running, *constants], running)
        later = ca.Function.conditional("later_interval", [skip], body)
        for _ in range(slots - 1):
            live = ca.logic_and(values[5], ca.logic_not(reached(values[1], end_time, ops)))
            values = list(later(live, *values, *constants))
    x, time, _, step_length, sample, _, intervals, guards_kept, next_kept, held_kept = values[:10]
    fastest, slide_time, slide_x, slide_held = values[10:]
    arguments = list(inputs)
    arguments[held_index] = held_kept
    observed = observation(x, *arguments)  # (where it stopped, under the input held there)
    return ca.Function(
        f"{functions.stance_leg}_{functions.kind}_{name}",
        [x0, *inputs, tol, *extra.values()],
        [
            *(intervals, x, time, guards_kept, step_length, sample, next_kept),
            *(fastest, slide_time, slide_x, slide_held),
            *observed,
        ],
        ["x", *names, "tol", *extra],
        [*_CHAIN_OUTPUTS, *OBSERVE_OUTPUTS],
    )
