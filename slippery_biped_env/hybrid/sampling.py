"""Sampled-data control: the reference torque computed at a fixed rate and held per motor.

A real controller does not act in continuous time. It reads the state and the stance foot's
contact mode at a sample instant, computes its torque, and holds that torque on each motor until
the next sample. This module holds the two pieces that make the hybrid simulator (and any other
backend) do the same:

* :class:`ReferenceTorque`: a reference controller as a plain numeric function of the state,

      reference_torque(q, qd, p, mu, sigma, mode) -> u_ref (stance order, N m, unsaturated)

  built from the *same* CasADi expression that the continuous simulator fuses into its integrator
  (``Controller.torque`` on a :class:`~slippery_biped_env.hybrid.ControlContext`), one compiled
  function per stance leg. ``mode`` is the stance foot's contact mode: 0 sticking, 1 slipping in
  direction ``sigma``, 2 in the air. PD on the outputs needs no dynamics; input-output
  linearisation inverts the affine dynamics ``qdd = f + G u`` of that mode, just as inside the
  simulator's single-support domains (in double support the stance foot's own mode, as there).
  Saturation and any held input are the caller's.
* :class:`SampleClock`: when samples are taken.

Why sampling removes the closed-loop contact faults: a continuous IO law's torque depends on the
contact mode it assumes, so the simulator must find a (torque, mode) pair that agree, and on ice
often none exists (``contact_inconsistent``). With the torque held, the contact problem at every
instant has a known input: its mode is unique except in a genuine Painleve configuration.

The clock (see :class:`SampleClock`) runs at a fixed period from the start of every control
period and is restarted by every impact (event-triggered resampling): the first sample of a step
is taken at its touchdown, from the post-impact state and the new stance foot's mode. Two reasons.
The return map of a walking step then depends on the post-impact state alone, so a gait's orbit is
a fixed point and its Poincare multipliers are comparable with the continuous controller's
(with a free-running clock the clock phase at touchdown would be a further coordinate of the map,
one that does not converge). And the torque that a stale sample would hold is worst at the
impact, where stance and swing swap roles and the contact mode changes. Between impacts the clock
is the robot's: a touchdown that is no impact (a grazing contact) or a relabelling in double
support happens inside a sample, and each motor keeps its torque until the next sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from slippery_biped_env.dynamics import BipedDynamics, CompiledFunction
from slippery_biped_env.hybrid.arithmetic import NUMERIC, Arithmetic
from slippery_biped_env.hybrid.contact import domain_dynamics
from slippery_biped_env.hybrid.controller import ControlContext, Controller
from slippery_biped_env.hybrid.domains import Domain

__all__ = ["STANCE_MODES", "ReferenceTorque", "SampleClock"]

#: Relative tolerance on "the rate divides the period": periods are sums of floats.
_DIVIDES_TOL = 1e-9


@dataclass(frozen=True)
class SampleClock:
    """When a sampled controller samples: every ``period_s`` seconds from the start of each
    control period, and at every impact (see the module docstring for why).

    Args:
        period_s: the sample period (s), the inverse of the rate.
        resample_at_impact: restart the clock at every impact (the default); False runs it free
            from the start of each control period, as a robot without a contact trigger would,
            so a touchdown may fall inside a sample.
    """

    period_s: float
    resample_at_impact: bool = True

    def __post_init__(self) -> None:
        if not (isinstance(self.period_s, (int, float)) and math.isfinite(self.period_s)):
            raise ValueError(
                f"the sample period must be a finite number of seconds, not {self.period_s!r}"
            )
        if self.period_s <= 0:
            raise ValueError(f"the sample period must be positive, not {self.period_s!r} s")

    @classmethod
    def from_rate(cls, rate_hz: float, *, resample_at_impact: bool = True) -> SampleClock:
        return cls(1.0 / float(rate_hz), resample_at_impact=resample_at_impact)

    @property
    def rate_hz(self) -> float:
        return 1.0 / self.period_s

    @property
    def slack_s(self) -> float:
        """A sample due this close after a time (s) is taken at that time (round-off of sums)."""
        return 1e-9 * self.period_s

    def is_due(self, next_sample_s: Any, time_s: Any) -> Any:
        """Whether the sample due at ``next_sample_s`` is taken at ``time_s``."""
        return next_sample_s <= time_s + self.slack_s

    def interval_end(self, next_sample_s: Any, end_time_s: Any, ops: Arithmetic = NUMERIC) -> Any:
        """Where the input held now ends: at the next sample, or at ``end_time_s`` (the end of
        the caller's interval) if that comes first or within the slack of it."""
        stop = ops.minimum(next_sample_s, end_time_s)
        return ops.select(stop >= end_time_s - self.slack_s, end_time_s, stop)

    def divides(self, duration_s: float) -> bool:
        """Whether ``duration_s`` is a whole number of sample periods."""
        count = duration_s / self.period_s
        return round(count) >= 1 and abs(count - round(count)) <= _DIVIDES_TOL * max(1.0, count)


#: The ``mode`` input's values, by name.
STANCE_MODES = {"stick": 0, "slip": 1, "flight": 2}


class ReferenceTorque:
    """``u_ref`` of ``controller`` for either stance leg, compiled with :class:`CompiledFunction`.

    ``parameters`` are the controller's (``controller.default_parameters()`` unless given).
    """

    def __init__(
        self,
        biped: BipedDynamics,
        controller: Controller,
        parameters: np.ndarray | None = None,
        *,
        compile: bool = True,
    ):
        self.biped = biped
        self.parameters = (
            controller.default_parameters() if parameters is None else np.asarray(parameters)
        )
        if self.parameters.size != controller.parameter_count:
            raise ValueError(
                f"the controller takes {controller.parameter_count} parameters, "
                f"got {self.parameters.size}"
            )
        sym = biped.symbolic
        actuation = ca.DM(sym.B)
        params = ca.SX.sym("p", controller.parameter_count)
        mu, sigma, mode = ca.SX.sym("mu"), ca.SX.sym("sigma"), ca.SX.sym("mode")
        functions = []
        for stance_leg in biped.leg_names:
            labelling = biped.labellings[stance_leg]
            foot = sym.feet[stance_leg]
            sticking, slipping, flying = (
                domain_dynamics(
                    sym.D, sym.H, actuation, foot.jacobian, foot.jacobian_dot_qd, domain, mu, sigma
                )
                for domain in (Domain.STICK, Domain.SLIP_FORWARD, Domain.FLIGHT)
            )

            def select(field: str, sticking=sticking, slipping=slipping, flying=flying) -> ca.SX:
                grounded = ca.if_else(
                    mode < 0.5, getattr(sticking, field), getattr(slipping, field)
                )
                return ca.if_else(mode < 1.5, grounded, getattr(flying, field))

            order, act_order = labelling.dof_order, labelling.actuator_order
            context = ControlContext(
                dynamics=sym,
                labelling=labelling,
                domain=Domain.STICK,  # the kind only; IO reads the selected dynamics below
                q_mujoco=sym.q,
                qd_mujoco=sym.qd,
                q=sym.q[order],
                qd=sym.qd[order],
                drift=select("drift")[order],
                input_matrix=select("input_matrix")[order, act_order],
                mu=mu,
                slip_direction=sigma,
            )
            functions.append(
                ca.Function(
                    f"{biped.mjmodel_name}_{stance_leg}_reference_torque",
                    [sym.q, sym.qd, params, mu, sigma, mode],
                    [controller.torque(context, params)],
                    ["q", "qd", "p", "mu", "sigma", "mode"],
                    ["reference_torque"],
                )
            )
        phase = getattr(controller, "phase", "")
        name = f"{biped.mjmodel_name}_reference_{type(controller).__name__}_{phase}"
        compiled = CompiledFunction.bundle(functions, name, compile=compile)
        self._functions = dict(zip(biped.leg_names, compiled, strict=True))
        #: The symbolic function of each stance leg, to compose further compiled functions from
        #: (:mod:`.sample_chain`): ``(q, qd, p, mu, sigma, mode) -> reference_torque``.
        self.expressions: dict[str, ca.Function] = dict(
            zip(biped.leg_names, functions, strict=True)
        )
        self.set_parameters(self.parameters)

    def set_parameters(self, parameters: np.ndarray) -> None:
        """New controller parameters (a gait, gains): no recompilation."""
        parameters = np.asarray(parameters, dtype=float).ravel()
        if parameters.shape != self.parameters.shape:
            raise ValueError(
                f"the controller takes {self.parameters.size} parameters, got {parameters.size}"
            )
        self.parameters = parameters
        for function in self._functions.values():
            function.arg.p[...] = parameters

    def __call__(
        self,
        stance_leg: str,
        q: np.ndarray,
        qd: np.ndarray,
        mu: float,
        mode: str = "stick",
        sigma: float = 1.0,
    ) -> np.ndarray:
        """u_ref in stance order (N m, before saturation); writes into bound buffers, no copies
        of the inputs beyond one assignment each."""
        function = self._functions[stance_leg]
        arg = function.arg
        # (an ellipsis assignment and index writes: a slice's costs two to six times as much)
        arg.q[...], arg.qd[...] = q, qd
        arg.mu[0], arg.sigma[0], arg.mode[0] = mu, sigma, STANCE_MODES[mode]
        function.evaluate()
        return function.outputs[0].copy()
