"""Periodic-orbit stability of a gait in the hybrid simulator: the Poincare map's multipliers.

The Poincare section is the instant before touchdown (a start that is valid on ground of any
friction, since the impact law is applied under the simulator's own mu). A point of the section is
a pre-impact state with the stance foot at rest at the origin and the swing foot on the ground. It
is charted by nine numbers, in stance order: the pitch, the stance knee and hip and the swing knee
(``phi, q_sk, q_sh, q_nsk``; the swing hip follows from "swing foot on the ground") and the five
angular velocities (the base's linear velocities follow from "stance foot at rest").

``P`` maps a chart point to the next step's: apply the impact, simulate the closed loop until the
next touchdown, relabel. Its fixed point is found by Newton's method with a finite-difference
Jacobian; the eigenvalues of that Jacobian at the fixed point are the orbit's multipliers, and the
orbit is exponentially stable when all lie inside the unit circle.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from slippery_biped_env.control import DEFAULT_PD_GAINS
from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.hybrid import HybridSimulator
from slippery_biped_env.hybrid.integrator import ANALYSIS_TOLERANCE
from slippery_biped_env.hybrid.sampling import SampleClock
from slippery_biped_env.hybrid.steps import is_step

__all__ = [
    "NoConsistentStart",
    "PoincareMap",
    "ReturnMapFailed",
    "StabilityResult",
    "analyse_gait",
]

#: Stance-order angles that chart the section (phi, q_sk, q_sh, q_nsk); q_nsh is solved for.
_FREE_ANGLES = [2, 3, 4, 6]
_SOLVED_ANGLE = 5


class ReturnMapFailed(RuntimeError):
    """One iteration of the Poincare (return) map failed: the closed loop did not reach the next
    touchdown cleanly (a fault or a timeout). Formerly ``StepFailed``, a name that also meant a
    walking step and an env step."""


class NoConsistentStart(ReturnMapFailed):
    """No start consistent with the ground: a chart point that no pre-impact state has (the
    swing foot cannot touch the ground), or an env reset whose draws of the start noise all
    failed (the message names the seed and mu)."""


#: Largest swing-foot height (m) accepted as "on the ground": far above the round-off of the
#: bracketed solve (~1e-16 m), far below anything physical.
_GROUND_TOLERANCE_M = 1e-12


@dataclass(frozen=True)
class StabilityResult:
    """Fixed point, multipliers and per-step figures of the simulated periodic orbit."""

    fixed_point: np.ndarray  # chart coordinates (9,)
    pre_impact_q: np.ndarray  # MuJoCo order, the model's first leg in stance
    pre_impact_qd: np.ndarray
    multipliers: np.ndarray  # complex, sorted by modulus, largest first
    newton_iterations: int
    residual: float  # |P(x*) - x*|
    step_duration_s: float
    step_length_m: float
    peak_cone_usage: float  # max |lambda_x| / lambda_z over the step
    positive_work_j: float  # per step
    slip_distance_m: float  # per step
    edges: tuple[str, ...]  # the events of one step, the closing impact last

    @property
    def max_multiplier(self) -> float:
        return float(np.max(np.abs(self.multipliers)))

    @property
    def stable(self) -> bool:
        return self.max_multiplier < 1.0

    def as_dict(self) -> dict[str, object]:
        return {
            "fixed_point": self.fixed_point.tolist(),
            "pre_impact_q": self.pre_impact_q.tolist(),
            "pre_impact_qd": self.pre_impact_qd.tolist(),
            "multipliers": [[float(z.real), float(z.imag)] for z in self.multipliers],
            "max_multiplier": self.max_multiplier,
            "newton_iterations": self.newton_iterations,
            "residual": self.residual,
            "step_duration_s": self.step_duration_s,
            "step_length_m": self.step_length_m,
            "peak_cone_usage": self.peak_cone_usage,
            "positive_work_j": self.positive_work_j,
            "slip_distance_m": self.slip_distance_m,
            "edges": list(self.edges),
        }


class PoincareMap:
    """The step-to-step map of a simulator whose controller already holds the gait."""

    def __init__(self, simulator: HybridSimulator, *, max_step_s: float = 3.0):
        self.sim = simulator
        self.biped: BipedDynamics = simulator.biped
        self.max_step_s = max_step_s
        first = self.biped.leg_names[0]
        self.labelling = self.biped.labellings[first]
        if self.labelling.n_base != 3:
            raise ValueError("the Poincare chart assumes a planar base (x, z, pitch)")
        self._swing_hip = 0.0  # where the next swing-hip search starts

    # ----------------------------------------------------------------- chart

    def search_near(self, q: np.ndarray) -> None:
        """Start the swing-hip search of :meth:`state` at this pre-impact state (first leg)."""
        self._swing_hip = float(self.labelling.to_stance(q)[_SOLVED_ANGLE])

    def chart(self, q: np.ndarray, qd: np.ndarray, stance_leg: str) -> np.ndarray:
        """Chart coordinates of a pre-impact state (MuJoCo order) with ``stance_leg`` down."""
        labelling = self.biped.labellings[stance_leg]
        q_s, qd_s = labelling.to_stance(q), labelling.to_stance(qd)
        return np.concatenate([q_s[_FREE_ANGLES], qd_s[2:]])

    def state(self, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The pre-impact state (first leg in stance) of a chart point."""
        biped, labelling = self.biped, self.labelling
        q_s = np.zeros(biped.n)
        q_s[_FREE_ANGLES] = point[: len(_FREE_ANGLES)]
        stance, swing = labelling.stance_leg, labelling.swing_leg

        def placed(swing_hip: float) -> np.ndarray:
            q_s[_SOLVED_ANGLE] = swing_hip
            q = labelling.to_mujoco(q_s)
            q[:2] = 0.0
            q[:2] = -biped.evaluate(q, np.zeros(biped.n)).feet[stance].position
            return q

        def swing_height(swing_hip: float) -> float:
            q = placed(swing_hip)
            return float(biped.evaluate(q, np.zeros(biped.n)).feet[swing].position[1])

        hip = _foot_on_ground(swing_height, self._swing_hip)
        self._swing_hip = hip
        q = placed(hip)
        qd_s = np.zeros(biped.n)
        qd_s[2:] = point[len(_FREE_ANGLES) :]
        qd = labelling.to_mujoco(qd_s)
        jacobian = biped.evaluate(q, qd).feet[stance].jacobian
        qd[:2] = 0.0
        qd[:2] = np.linalg.solve(jacobian[:, :2], -jacobian @ qd)
        return q, qd

    # ----------------------------------------------------------------- the map

    def step(self, point: np.ndarray, *, sample_forces: bool = False) -> tuple[np.ndarray, dict]:
        """P(point) and what happened during the step."""
        sim = self.sim
        q, qd = self.state(point)
        try:
            sim.reset_at_touchdown(q, qd, self.labelling.stance_leg)
        except ValueError as error:  # the chart point is not a touchdown state
            raise ReturnMapFailed(f"the chart point is no touchdown state: {error}") from None
        if sim.fault is not None:
            raise ReturnMapFailed(str(sim.fault))
        start_x = float(sim.foot_position(sim.stance_leg)[0])
        start_time = sim.time
        edges = [e.edge for e in sim.events]
        peak = 0.0
        while sim.time < self.max_step_s:
            result = sim.advance(0.002 if sample_forces else 0.01)
            if result.fault is not None:
                raise ReturnMapFailed(str(result.fault))
            ended = any(event.is_impact for event in result.events)  # samples after it: next step
            if sample_forces and not ended and sim.domain.kind != "flight":
                force_x, force_z = sim.observe().contact_force
                peak = max(peak, abs(force_x) / force_z)
            for event in result.events:
                edges.append(event.edge)
                if is_step(event, start_time):  # hybrid.steps: the step ends here
                    totals = event.totals  # at the impact, not at the end of the period
                    end_foot = self.biped.evaluate(event.q_before, event.qd_before)
                    info = {
                        "time": event.time,
                        "step_length": float(end_foot.feet[sim.stance_leg].position[0] - start_x),
                        "peak_cone_usage": peak,
                        "positive_work": totals["positive_work"],
                        "slip_distance": totals["slip_distance"],
                        "edges": tuple(edges),
                        "pre_impact": (event.q_before, event.qd_before),
                    }
                    return self.chart(event.q_before, event.qd_before, event.stance_before), info
        raise ReturnMapFailed(f"no touchdown within {self.max_step_s} s")

    def jacobian(self, point: np.ndarray, step: float = 1e-6) -> np.ndarray:
        """dP/dpoint by central differences."""
        columns = []
        for i in range(point.size):
            delta = np.zeros(point.size)
            delta[i] = step
            forward, _ = self.step(point + delta)
            backward, _ = self.step(point - delta)
            columns.append((forward - backward) / (2 * step))
        return np.column_stack(columns)

    def analyse(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        *,
        tolerance: float = 1e-9,
        max_iterations: int = 12,
        settling_steps: int = 40,
    ) -> StabilityResult:
        """The fixed point from a pre-impact guess, then the multipliers.

        Newton's method from the guess first. A controller that does not enforce the gait's
        orbit exactly (PD) has its own orbit, which may lie too far from the gait's for Newton:
        a full step can leave the chart points that are touchdowns at all (the swing foot at
        ground level but moving up). Then the map itself is iterated from the guess (up to
        ``settling_steps`` walking steps; a stable orbit attracts), and Newton's method restarts
        from there, each step halved while it leaves the touchdown states.
        """
        start = self.chart(q, qd, self.labelling.stance_leg)
        self.search_near(q)
        try:
            point, jacobian, iteration = self._newton(start, tolerance, max_iterations)
        except ReturnMapFailed as first:
            self.search_near(q)
            point = self._settle(start, settling_steps, first)
            point, jacobian, iteration = self._newton(
                point, tolerance, max_iterations, backtrack=True
            )
        image, info = self.step(point, sample_forces=True)
        multipliers = np.linalg.eigvals(jacobian)
        multipliers = multipliers[np.argsort(-np.abs(multipliers))]
        q_star, qd_star = self.state(point)
        return StabilityResult(
            fixed_point=point,
            pre_impact_q=q_star,
            pre_impact_qd=qd_star,
            multipliers=multipliers,
            newton_iterations=iteration,
            residual=float(np.max(np.abs(image - point))),
            step_duration_s=float(info["time"]),
            step_length_m=float(info["step_length"]),
            peak_cone_usage=float(info["peak_cone_usage"]),
            positive_work_j=float(info["positive_work"]),
            slip_distance_m=float(info["slip_distance"]),
            edges=info["edges"],
        )

    def _newton(
        self, point: np.ndarray, tolerance: float, max_iterations: int, *, backtrack: bool = False
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """(fixed point, dP/dpoint there, iterations) by Newton's method on P(x) - x."""
        for iteration in range(1, max_iterations + 1):
            image, _ = self.step(point)
            residual = image - point
            jacobian = self.jacobian(point)
            if np.max(np.abs(residual)) < tolerance:
                return point, jacobian, iteration
            update = np.linalg.solve(jacobian - np.eye(point.size), residual)
            point = self._newton_step(point, update) if backtrack else point - update
        raise ReturnMapFailed(f"Newton's method did not converge in {max_iterations} iterations")

    def _newton_step(self, point: np.ndarray, update: np.ndarray, halvings: int = 6) -> np.ndarray:
        """``point - update``, the update halved until the map is defined at the result."""
        for _ in range(halvings):
            candidate = point - update
            try:
                self.step(candidate)
            except ReturnMapFailed:
                update = 0.5 * update
                continue
            return candidate
        raise ReturnMapFailed(
            f"Newton's method for the fixed point leaves the states from which a step can start "
            f"(the swing foot touching down): even 1/{2**halvings} of its step does"
        )

    def _settle(self, point: np.ndarray, steps: int, cause: ReturnMapFailed) -> np.ndarray:
        """The chart point after up to ``steps`` walking steps from ``point`` (fewer once the
        residual is below 1e-6), for Newton's method to restart from."""
        for _ in range(steps):
            try:
                image, _ = self.step(point)
            except ReturnMapFailed as error:
                raise ReturnMapFailed(
                    f"no fixed point near the gait's orbit: Newton's method from it failed "
                    f"({cause}), and walking on from it failed too ({error})"
                ) from None
            done = np.max(np.abs(image - point)) < 1e-6
            point = image
            if done:
                break
        return point


def _foot_on_ground(height: Callable[[float], float], guess: float) -> float:
    """The swing-hip angle that puts the swing foot on the ground, on the side of ``guess``.

    Turning the swing leg about its hip moves the foot on a circle, so the foot's height is a
    sinusoid of the angle, ``h = a + b cos(t - guess) + c sin(t - guess)``, fitted exactly from four
    samples. Its roots sit on either side of the lowest point (swing foot behind or in front), and
    each is bracketed by the lowest and the highest point: Brent's method inside that bracket
    converges to round-off and cannot diverge (a secant or Newton search can, near the vertical,
    and a tolerance below round-off makes it fail outright). The brackets are checked on the real
    function, so a model for which the sinusoid is only approximate still gets a checked root.
    Raises :class:`NoConsistentStart` when no root exists: the lowest point is above the ground.
    """
    h0, h1, h2, h3 = (height(guess + k * math.pi / 2) for k in range(4))
    cosine, sine = (h0 - h2) / 2, (h1 - h3) / 2
    lowest = guess + math.atan2(sine, cosine) + math.pi
    lowest = guess + math.remainder(lowest - guess, 2 * math.pi)  # within pi of the guess
    # The guess's side of the lowest point: the foot in front of it or behind it.
    end = lowest + (math.pi if math.sin(guess - lowest) >= 0 else -math.pi)
    h_low, h_end = height(lowest), height(end)
    if h_low > 0:
        raise NoConsistentStart(
            f"the swing foot cannot reach the ground: its lowest point is {h_low:.3g} m above it"
        )
    if h_end < 0:
        raise NoConsistentStart(f"the hip is below the ground ({h_end:.3g} m at the highest foot)")
    if h_low == 0 or h_end == 0:
        return lowest if h_low == 0 else end
    angle = brentq(
        height,
        min(lowest, end),
        max(lowest, end),
        xtol=1e-15,
        maxiter=200,
        full_output=True,
        disp=False,
    )[0]
    if not abs(height(angle)) <= _GROUND_TOLERANCE_M:
        raise NoConsistentStart(
            f"no swing-hip angle puts the swing foot on the ground near {angle}"
        )
    return float(angle)


def analyse_gait(
    gait,
    *,
    biped: BipedDynamics | None = None,
    mu: float | None = None,
    pd_gains: tuple[float, float] = DEFAULT_PD_GAINS,
    sample_clock: SampleClock | None = None,
) -> dict[str, object]:
    """Stability of ``gait`` under the IO-linearising and the PD controller, at ``mu``.

    Returns the JSON-ready record stored in ``gait.analysis["stability"]``: per controller the
    fixed point, multipliers and step figures, plus the peak friction-cone usage of the collocated
    orbit (the friction below which a sticky gait must slip). With ``sample_clock`` the
    controllers are sampled (as in ``SlipperyBiped-v2``); the clock restarts at every impact,
    so the map is still a function of the pre-impact state alone.
    """
    biped = biped if biped is not None else BipedDynamics.from_robot(gait.robot)
    mu = gait.design_mu if mu is None else mu
    controllers = {
        name: gait.reference_controller(name, pd_gains=pd_gains) for name in ("io", "pd")
    }
    record: dict[str, object] = {"mu": mu, "pd_gains": list(pd_gains)}
    for name, controller in controllers.items():
        simulator = HybridSimulator(
            biped, controller, friction=mu, tolerance=ANALYSIS_TOLERANCE, sample_clock=sample_clock
        )
        try:
            result = PoincareMap(simulator).analyse(*gait.pre_impact)
        except (ReturnMapFailed, np.linalg.LinAlgError) as error:
            record[name] = {"converged": False, "error": str(error)}
        else:
            record[name] = {"converged": True, **result.as_dict()}
    forces = np.concatenate([phase.force for phase in gait.orbit])
    record["orbit_peak_cone_usage"] = float(np.max(np.abs(forces[:, 0]) / forces[:, 1]))
    return record


def __getattr__(name: str) -> Any:
    """Deprecated names, kept working with a warning."""
    if name == "StepFailed":
        warnings.warn("StepFailed is now ReturnMapFailed", DeprecationWarning, stacklevel=2)
        return ReturnMapFailed
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
