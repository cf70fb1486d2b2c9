"""The paper's claims, checked in simulation and tabulated next to the paper's numbers.

Ma, Or and Ames report (Section III.B and the experiments): the conventional sticky gait falls on
a lubricated surface; the slippery gait, which plans a slipping impact and ~3 cm of stance-foot
slip, walks there and on dry ground, where it converges within 20-30 steps to a new gait with a
higher MCOT+ (0.001 -> 0.0024, 2.4x) and a harder impact. :func:`reproduce` runs exactly those
experiments in the hybrid simulator with the shipped gaits and the IO-linearising controller (the
paper's simulation controller), plus a friction sweep, and returns a table that states for each
claim whether it holds. Our robot parameters differ slightly from the paper's, so the numbers
differ too; the qualitative claims are what must hold, and the table says so when one does not.

The paper's controller acts in continuous time, and so does the reproduction by default. With
``reference_rate`` the same experiments run a second time under the sampled-data controller of
``SlipperyBiped-v2`` (:mod:`slippery_biped_env.hybrid.sampling`), and the table reports every
claim both ways.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from slippery_biped_env.atomic import write_text
from slippery_biped_env.control import InputOutputLinearizing, OutputPD
from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.gait.gait import Gait
from slippery_biped_env.gait.library import load_gait
from slippery_biped_env.gait.poincare import PoincareMap
from slippery_biped_env.hybrid import FrictionField, HybridSimulator
from slippery_biped_env.hybrid.sampling import SampleClock
from slippery_biped_env.hybrid.steps import is_step
from slippery_biped_env.metrics import CONVERGED_STEPS, WALKING_SPEED_FRACTION, mcot_plus

__all__ = ["PAPER", "Reproduction", "StepRecord", "Walk", "reproduce", "walk"]

#: The paper's simulation numbers (Section III.B).
PAPER: dict[str, Any] = {
    "slip_per_step_m": 0.03,
    "mcot_slippery": 0.001,
    "mcot_sticky_ground": 0.0024,
    "mcot_ratio": 2.4,
    "convergence_steps": "20-30",
    "impact_slippery": {"pre": (0.371, -0.237), "post": (0.251, 0.0), "energy": (3.00, 2.63)},
    "impact_sticky_ground": {"pre": (0.563, -0.359), "post": (0.0, 0.0), "energy": (6.87, 5.84)},
}

FALL_HEIGHT_M = 0.6  # centre of mass below this at a touchdown: fallen
MAX_STEP_S = 3.0  # no touchdown within this: stuck or fallen


@dataclass(frozen=True)
class StepRecord:
    """One step, closed by its touchdown."""

    time: float  # s, touchdown
    edges: tuple[str, ...]  # events of the step, its impact last
    landing_velocity_pre: tuple[float, float]  # landing foot (x, z) before the impact, m/s
    landing_velocity_post: tuple[float, float]
    kinetic_energy_pre: float  # J
    kinetic_energy_post: float
    positive_work: float  # J, over the step
    slip_distance: float  # m, over the step
    progress: float  # m, stance-foot advance
    chart: tuple[float, ...]  # Poincare chart of the pre-impact state


@dataclass
class Walk:
    """A walking trial: the steps taken and how it ended.

    ``fell`` is true when the trial ended early: a fall (centre of mass too low, no touchdown)
    or a physics fault of the rigid model (``fault`` then names it, e.g. double support, which a
    real robot would meet as a stumble). Only touchdowns that swap the stance leg are steps.
    """

    gait: str
    mu: float
    controller: str
    steps: list[StepRecord] = field(default_factory=list)
    fell: bool = False
    reason: str = ""
    fault: str | None = None

    @property
    def steps_taken(self) -> int:
        """Walking steps taken (:mod:`..hybrid.steps`)."""
        return len(self.steps)

    def walks_forward(self, step_length_m: float, steps: int) -> bool:
        """Took ``steps`` steps and advanced at least half a nominal step length per step (at the
        gait's step period, half its speed: :func:`..metrics.walks`' fraction)."""
        progress = sum(s.progress for s in self.steps)
        taken = self.steps_taken
        return taken >= steps and progress >= WALKING_SPEED_FRACTION * step_length_m * taken

    def steady(self, window: int = CONVERGED_STEPS) -> list[StepRecord]:
        return self.steps[-window:]

    def mcot_plus(self, mass_kg: float, gravity: float, window: int = CONVERGED_STEPS) -> float:
        """Positive motor work over weight times distance, on the last ``window`` steps."""
        steps = self.steady(window)
        work, distance = sum(s.positive_work for s in steps), sum(s.progress for s in steps)
        return mcot_plus(work, mass_kg, gravity, distance)

    def converged_after(self, tolerance: float = 1e-4) -> int | None:
        """First step from which consecutive pre-impact states agree to ``tolerance`` (chart)."""
        if len(self.steps) < 2:
            return None
        charts = np.array([s.chart for s in self.steps])
        change = np.max(np.abs(np.diff(charts, axis=0)), axis=1)
        for k in range(len(change)):
            if np.all(change[k:] < tolerance):
                return k + 2
        return None


def walk(sim: HybridSimulator, gait: Gait, mu: float, steps: int, controller: str = "io") -> Walk:
    """Start ``gait`` just before touchdown on ground of friction ``mu`` and walk ``steps``."""
    sim.friction = FrictionField.of(mu)
    result = Walk(gait=gait.name, mu=mu, controller=controller)
    chart = PoincareMap(sim)
    sim.reset_at_touchdown(*gait.pre_impact, gait.stance_leg)
    if sim.fault is not None:
        result.fell, result.reason, result.fault = True, sim.fault.reason, sim.fault.reason
        return result
    biped = sim.biped
    last_time, last_totals = 0.0, sim.totals
    last_foot = float(sim.foot_position(sim.stance_leg)[0])
    edges: list[str] = [e.edge for e in sim.events]
    while result.steps_taken < steps:
        outcome = sim.advance(0.01)
        if outcome.fault is not None:
            result.fell, result.reason = True, outcome.fault.reason
            result.fault = outcome.fault.reason
            return result
        if sim.time - last_time > MAX_STEP_S:
            result.fell, result.reason = True, "no touchdown"
            return result
        for event in outcome.events:
            edges.append(event.edge)
            if not is_step(event, last_time):
                continue  # see hybrid.steps: a touchdown of the other foot, not chatter
            before = biped.evaluate(event.q_before, event.qd_before)
            after = biped.evaluate(event.q_after, event.qd_after)
            if before.com[1] < FALL_HEIGHT_M:
                result.fell, result.reason = True, "centre of mass too low"
                return result
            totals = event.totals  # at the impact, not at the end of the control period
            foot = float(after.feet[event.stance_after].position[0])
            result.steps.append(
                StepRecord(
                    time=event.time,
                    edges=tuple(edges),
                    landing_velocity_pre=tuple(before.feet[event.stance_after].velocity),
                    landing_velocity_post=tuple(after.feet[event.stance_after].velocity),
                    kinetic_energy_pre=event.kinetic_energy_before,
                    kinetic_energy_post=event.kinetic_energy_after,
                    positive_work=totals["positive_work"] - last_totals["positive_work"],
                    slip_distance=totals["slip_distance"] - last_totals["slip_distance"],
                    progress=foot - last_foot,
                    chart=tuple(chart.chart(event.q_before, event.qd_before, event.stance_before)),
                )
            )
            last_time, last_totals, last_foot, edges = event.time, totals, foot, []
    return result


@dataclass
class Reproduction:
    """The claims table: one row per claim, with the paper's value, ours, and a verdict."""

    rows: list[dict[str, str]]
    walks: list[Walk]
    settings: dict[str, object]

    @property
    def sampled(self) -> bool:
        """Whether the claims were also checked under the sampled controller."""
        return any("sampled" in row for row in self.rows)

    @property
    def all_hold(self) -> bool:
        verdicts = [row["holds"] for row in self.rows]
        verdicts += [row["holds_sampled"] for row in self.rows if "holds_sampled" in row]
        return all(verdict in ("yes", "n/a") for verdict in verdicts)

    def markdown(self) -> str:
        if self.sampled:
            rate = self.settings["reference_rate_hz"]
            header = (
                f"| claim | paper | continuous | holds | sampled at {rate:g} Hz | holds |\n"
                "|---|---|---|---|---|---|\n"
            )
            body = "".join(
                f"| {r['claim']} | {r['paper']} | {r['simulation']} | {r['holds']} | "
                f"{r.get('sampled', '-')} | {r.get('holds_sampled', '-')} |\n"
                for r in self.rows
            )
        else:
            header = "| claim | paper | simulation | holds |\n|---|---|---|---|\n"
            body = "".join(
                f"| {r['claim']} | {r['paper']} | {r['simulation']} | {r['holds']} |\n"
                for r in self.rows
            )
        settings = ", ".join(f"{k} = {v}" for k, v in self.settings.items())
        return f"# The paper's claims in simulation\n\n{settings}\n\n{header}{body}"

    def save(self, directory: str | Path) -> tuple[Path, Path]:
        """Write ``reproduction.md`` and ``reproduction.json`` atomically."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        data = {
            "settings": self.settings,
            "rows": self.rows,
            "walks": [
                {
                    **{k: v for k, v in asdict(w).items() if k != "steps"},
                    "steps": [asdict(s) for s in w.steps],
                }
                for w in self.walks
            ],
        }
        paths = (directory / "reproduction.md", directory / "reproduction.json")
        text_json = json.dumps(data, indent=1, allow_nan=False)
        for path, text in zip(paths, (self.markdown(), text_json), strict=True):
            write_text(path, text)
        return paths


def _pair(values: tuple[float, float]) -> str:
    return f"({values[0]:.3f}, {values[1]:.3f})"


def reproduce(
    *,
    speed: float = 0.30,
    steps: int = 30,
    sweep: tuple[float, ...] = (0.05, 0.08, 0.1, 0.15, 0.2, 0.3, 0.5, 0.7, 1.0),
    controller: str = "io",
    convergence_steps: int = 100,
    progress: bool = True,
    reference_rate: float | None = None,
) -> Reproduction:
    """Run the experiments and build the claims table (see the module docstring).

    Every trial walks ``steps`` steps, except the slippery gait on dry ground, which walks
    ``max(steps, convergence_steps)`` to see where its new periodic gait settles. With
    ``reference_rate`` (Hz) the experiments run again under the sampled controller, and each
    row gains its ``sampled`` figure and verdict (``holds_sampled``).
    """
    if reference_rate is not None and not (np.isfinite(reference_rate) and reference_rate > 0):
        raise ValueError(f"reference_rate must be a positive number of Hz, not {reference_rate}")
    settings = _settings(speed, steps, controller)
    run = (speed, steps, sweep, controller, convergence_steps, progress)
    rows, walks = _experiments(*run, clock=None)
    if reference_rate is None:
        return Reproduction(rows, walks, settings)
    sampled_rows, sampled_walks = _experiments(*run, clock=SampleClock.from_rate(reference_rate))
    sampled = {row["claim"]: row for row in sampled_rows}
    merged = []
    for row in rows:
        other = sampled.pop(row["claim"], None)
        extra = {"sampled": "-", "holds_sampled": "-"}
        if other is not None:
            extra = {"sampled": other["simulation"], "holds_sampled": other["holds"]}
        merged.append({**row, **extra})
    for claim, other in sampled.items():  # claims only the sampled run reached
        merged.append(
            {
                "claim": claim,
                "paper": other["paper"],
                "simulation": "-",
                "holds": "-",
                "sampled": other["simulation"],
                "holds_sampled": other["holds"],
            }
        )
    for trial in sampled_walks:
        trial.controller = f"{trial.controller}@{reference_rate:g}Hz"
    settings["reference_rate_hz"] = float(reference_rate)
    return Reproduction(merged, walks + sampled_walks, settings)


def _experiments(
    speed: float,
    steps: int,
    sweep: tuple[float, ...],
    controller: str,
    convergence_steps: int,
    progress: bool,
    *,
    clock: SampleClock | None,
) -> tuple[list[dict[str, str]], list[Walk]]:
    """The walking trials and the claims rows, under one controller (sampled on ``clock``)."""
    sticky, slippery = load_gait(f"sticky-{speed:.2f}"), load_gait(f"slippery-{speed:.2f}")
    design_mu, dry_mu = slippery.design_mu, 1.0
    biped = BipedDynamics.from_robot(slippery.robot)
    simulator, feedback = _simulator(biped, slippery, controller, clock)
    mass, gravity = biped.tree.total_mass, -biped.tree.gravity[1]
    trials = [(sticky, design_mu), (slippery, design_mu), (slippery, dry_mu)]
    trials += [(gait, mu) for mu in sweep for gait in (sticky, slippery)]
    walks: dict[tuple[str, float], Walk] = {}
    label = "walking trials" if clock is None else f"walking trials ({clock.rate_hz:g} Hz)"
    for gait, mu in tqdm(trials, desc=label, unit="trial", disable=not progress):
        if (gait.name, mu) not in walks:
            simulator.controller_parameters = feedback.parameters_for(*gait.controller_gait())
            count = max(steps, convergence_steps) if (gait, mu) == (slippery, dry_mu) else steps
            walks[(gait.name, mu)] = walk(simulator, gait, mu, count, controller)
    sticky_slippery = walks[(sticky.name, design_mu)]
    on_ice = walks[(slippery.name, design_mu)]
    on_dry = walks[(slippery.name, dry_mu)]

    rows: list[dict[str, str]] = []

    def row(claim: str, paper: str, simulation: str, holds: bool | None) -> None:
        verdict = "n/a" if holds is None else ("yes" if holds else "NO")
        rows.append({"claim": claim, "paper": paper, "simulation": simulation, "holds": verdict})

    row(
        f"sticky gait on slippery ground (mu = {design_mu}) fails to walk",
        "falls",
        _ending(sticky_slippery),
        not sticky_slippery.walks_forward(sticky.step_length_m, steps),
    )
    for trial, ground in ((on_ice, "slippery"), (on_dry, "sticky")):
        row(
            f"slippery gait walks on {ground} ground (mu = {trial.mu})",
            "walks",
            _ending(trial),
            trial.walks_forward(slippery.step_length_m, steps),
        )
    if on_ice.fell or on_dry.fell:
        return rows, list(walks.values())
    converged = on_dry.converged_after(1e-3)
    row(
        "on sticky ground it converges to a new periodic gait after (steps)",
        "20-30",
        f"{converged} (step-to-step change below 1e-3)"
        if converged
        else f"not within {on_dry.steps_taken}",
        None,
    )
    slip = float(np.mean([s.slip_distance for s in on_ice.steady()]))
    row(
        "stance-foot slip per step (slippery ground)",
        "3 cm",
        f"{100 * slip:.2f} cm",
        0.01 <= slip <= 0.06,
    )
    mcot_ice = on_ice.mcot_plus(mass, gravity)
    mcot_dry = on_dry.mcot_plus(mass, gravity)  # over its last steps: the converged gait
    row("MCOT+ of the slippery gait on slippery ground", "0.001", f"{mcot_ice:.4f}", None)
    row("MCOT+ of the same controller on sticky ground", "0.0024", f"{mcot_dry:.4f}", None)
    row(
        "slipping is cheaper: MCOT+ sticky ground / slippery ground",
        "2.4",
        f"{mcot_dry / mcot_ice:.2f}",
        mcot_dry > mcot_ice,
    )
    for trial, key, label in (
        (on_ice, "impact_slippery", "slippery"),
        (on_dry, "impact_sticky_ground", "sticky"),
    ):
        step = trial.steps[-1]
        paper = PAPER[key]
        row(
            f"landing-foot velocity pre -> post impact, {label} ground (m/s)",
            f"{_pair(paper['pre'])} -> {_pair(paper['post'])}",
            f"{_pair(step.landing_velocity_pre)} -> {_pair(step.landing_velocity_post)}",
            None,
        )
        row(
            f"kinetic energy pre -> post impact, {label} ground (J)",
            f"{paper['energy'][0]:.2f} -> {paper['energy'][1]:.2f}",
            f"{step.kinetic_energy_pre:.2f} -> {step.kinetic_energy_post:.2f}",
            None,
        )
    loss_ice = on_ice.steps[-1].kinetic_energy_pre - on_ice.steps[-1].kinetic_energy_post
    loss_dry = on_dry.steps[-1].kinetic_energy_pre - on_dry.steps[-1].kinetic_energy_post
    row(
        "the slipping impact is softer (kinetic energy lost, J)",
        "0.37 vs 1.03",
        f"{loss_ice:.3f} vs {loss_dry:.3f}",
        loss_ice < loss_dry,
    )
    for gait in (sticky, slippery):
        walking = [
            mu for mu in sweep if walks[(gait.name, mu)].walks_forward(gait.step_length_m, steps)
        ]
        row(
            f"friction range where {gait.name} walks {steps} steps",
            "sticky: dry only; slippery: all surfaces",
            _ranges(walking, sweep),
            None,
        )
    return rows, list(walks.values())


def _ending(trial: Walk) -> str:
    if not trial.fell:
        return f"walked {trial.steps_taken} steps, {sum(s.progress for s in trial.steps):.2f} m"
    kind = "physics fault" if trial.fault else "fall"
    return f"stopped after {trial.steps_taken} steps ({kind}: {trial.reason})"


def _ranges(walking: list[float], sweep: tuple[float, ...]) -> str:
    if not walking:
        return "none of " + ", ".join(f"{m:g}" for m in sweep)
    return "mu in {" + ", ".join(f"{m:g}" for m in walking) + "}"


def _settings(speed: float, steps: int, controller: str) -> dict[str, object]:
    return {"speed_mps": speed, "steps": steps, "controller": controller}


def _simulator(
    biped: BipedDynamics, gait: Gait, controller: str, clock: SampleClock | None = None
) -> tuple[HybridSimulator, InputOutputLinearizing | OutputPD]:
    feedback = gait.reference_controller(controller)
    return HybridSimulator(biped, feedback, friction=1.0, sample_clock=clock), feedback
