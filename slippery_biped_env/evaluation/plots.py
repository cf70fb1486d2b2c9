"""The report's figures, as PNG files: rates and costs across friction and speed, and the paper's
figures of one gait (phase portraits, Fig. 6; snapshots of a slipping step, Figs. 4/5; and a
timeline of contact domains and events, which the paper draws as its domain graph).

Each function takes data already computed (cells of :mod:`.summary`, rollouts of
:mod:`.rollouts`) and one output path; files are written atomically.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import itertools

import matplotlib.pyplot as plt
import mujoco
import numpy as np
from matplotlib.patches import Patch

from slippery_biped_env.control import bezier, bezier_derivative
from slippery_biped_env.evaluation.results import atomic_path
from slippery_biped_env.evaluation.rollouts import JOINTS, Rollout
from slippery_biped_env.evaluation.summary import Cell

__all__ = [
    "mcot_vs_mu",
    "mcot_vs_speed",
    "mus_for_speed_plot",
    "phase_portraits",
    "slipping_step",
    "timeline",
    "walk_rate_vs_mu",
]

_DOMAIN_COLOURS = {"stick": "#4c72b0", "slip": "#dd8452", "flight": "#55a868", "double": "#c44e52"}
_OTHER_COLOUR = "#999999"
_SIDES = ("left", "right")  # leg names of the shipped robot's bodies (left_thigh, ...)


def _save(figure: plt.Figure, path: Path) -> Path:
    with atomic_path(path) as temporary:
        figure.savefig(temporary, format="png", dpi=120, bbox_inches="tight")
    plt.close(figure)
    return path


def _styles(policies: list[str]) -> dict[str, dict]:
    """One colour per policy; references solid with circles, agents dashed with squares."""
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    styles = {}
    for index, policy in enumerate(policies):
        reference = policy.startswith("reference-")
        styles[policy] = {
            "color": colours[index % len(colours)],
            "linestyle": "-" if reference else "--",
            "marker": "o" if reference else "s",
        }
    return styles


def _offsets(policies: list[str], spread: float = 0.04) -> dict[str, float]:
    """Multiplicative x offsets (log axis) so that error bars at one mu do not hide each other."""
    n = len(policies)
    return {p: 10 ** (spread * (i - (n - 1) / 2) / max(n - 1, 1)) for i, p in enumerate(policies)}


def _mu_axis(axes: plt.Axes, grid: list[float]) -> None:
    axes.set_xscale("log")
    axes.set_xticks(grid)
    axes.set_xticklabels([f"{m:g}" for m in grid])
    axes.minorticks_off()
    axes.set_xlabel("friction coefficient mu (log scale)")
    axes.grid(True, alpha=0.3)


def walk_rate_vs_mu(table: list[Cell], path: Path) -> Path:
    """Walk rate per policy against friction, with 95 % Wilson intervals."""
    policies = sorted({c.policy for c in table})
    grid = sorted({c.mu for c in table})
    styles, offsets = _styles(policies), _offsets(policies)
    figure, axes = plt.subplots(figsize=(10, 4.8))
    for policy in policies:
        rows = sorted((c for c in table if c.policy == policy), key=lambda c: c.mu)
        x = np.array([c.mu for c in rows]) * offsets[policy]
        rate = np.array([c.walk_rate for c in rows])
        low, high = np.array([c.walk_rate_ci95 for c in rows]).T
        n = rows[0].episodes
        axes.errorbar(
            x,
            rate,
            yerr=[rate - low, high - rate],
            capsize=3,
            label=f"{policy} (n = {n}/mu)",
            **styles[policy],
        )
    _mu_axis(axes, grid)
    axes.set_ylim(-0.03, 1.03)
    axes.set_ylabel("walk rate (survived at >= half the nominal speed)")
    axes.set_title("Walk rate vs friction, 95 % Wilson intervals")
    axes.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))  # beside the bars
    return _save(figure, path)


def mcot_vs_mu(table: list[Cell], path: Path) -> Path:
    """MCOT+ median and interquartile range of the walking episodes, per policy and friction."""
    policies = sorted({c.policy for c in table})
    grid = sorted({c.mu for c in table})
    styles, offsets = _styles(policies), _offsets(policies)
    figure, axes = plt.subplots(figsize=(8, 4.8))
    for policy in policies:
        rows = [c for c in sorted(table, key=lambda c: c.mu) if c.policy == policy]
        rows = [c for c in rows if c.mcot_plus.count]
        if not rows:
            continue
        x = np.array([c.mu for c in rows]) * offsets[policy]
        median = np.array([c.mcot_plus.median for c in rows])
        yerr = [median - [c.mcot_plus.q1 for c in rows], [c.mcot_plus.q3 for c in rows] - median]
        axes.errorbar(x, median, yerr=yerr, capsize=3, label=policy, **styles[policy])
    _mu_axis(axes, grid)
    axes.set_ylim(bottom=0)
    axes.set_ylabel("MCOT+ (steady window, walking episodes)")
    axes.set_title("MCOT+ vs friction: median and interquartile range; no point = no walking")
    axes.legend(fontsize=8, loc="best")
    return _save(figure, path)


def mcot_vs_speed(table: list[Cell], mus: list[float], path: Path) -> Path:
    """MCOT+ against the gait's nominal speed, one panel per friction (the paper's Fig. 7).

    ``table`` holds per-gait cells. A missing point is a speed at which the policy did not walk,
    as in the paper ("those not included for certain speeds are failed experiments").
    """
    policies = sorted({c.policy for c in table})
    styles = _styles(policies)
    figure, panels = plt.subplots(1, len(mus), figsize=(4.2 * len(mus), 4.2), sharey=True)
    panels = np.atleast_1d(panels)
    speeds = sorted({c.speed_mps for c in table if c.speed_mps is not None})
    for axes, mu in zip(panels, mus, strict=True):
        for policy in policies:
            rows = sorted(
                (c for c in table if c.policy == policy and c.mu == mu and c.mcot_plus.count),
                key=lambda c: c.speed_mps or 0.0,
            )
            if not rows:
                continue
            x = np.array([c.speed_mps for c in rows])
            median = np.array([c.mcot_plus.median for c in rows])
            yerr = [
                median - [c.mcot_plus.q1 for c in rows],
                [c.mcot_plus.q3 for c in rows] - median,
            ]
            axes.errorbar(x, median, yerr=yerr, capsize=3, label=policy, **styles[policy])
        axes.set_title(f"mu = {mu:g}")
        if not axes.lines:
            axes.text(0.5, 0.5, "nothing walked", ha="center", transform=axes.transAxes)
        axes.set_xlabel("gait's nominal speed (m/s)")
        axes.set_xticks(speeds)
        axes.set_xlim(min(speeds) - 0.03, max(speeds) + 0.03)
        axes.grid(True, alpha=0.3)
    panels[0].set_ylabel("MCOT+ (median, IQR bars)")
    panels[0].set_ylim(bottom=0)
    handles, labels = {}, {}
    for axes in panels:
        for handle, label in zip(*axes.get_legend_handles_labels(), strict=True):
            handles[label], labels[label] = handle, label
    figure.legend(
        list(handles.values()),
        list(labels.values()),
        loc="lower center",
        ncol=min(5, max(1, len(labels))),
        fontsize=8,
        bbox_to_anchor=(0.5, -0.02),
    )
    figure.suptitle("MCOT+ vs walking speed (cf. the paper's Fig. 7); missing = did not walk")
    figure.tight_layout(rect=(0, 0.1, 1, 1))
    return _save(figure, path)


def _step_segments(phase: np.ndarray) -> list[slice]:
    """Index ranges of the steps: the phase restarts near 0 at each touchdown."""
    breaks = [0, *(np.flatnonzero(np.diff(phase) < -0.5) + 1), len(phase)]
    return [slice(a, b) for a, b in itertools.pairwise(breaks) if b - a >= 3]


def phase_portraits(rollouts: list[Rollout], path: Path, last_seconds: float = 5.0) -> Path:
    """Joint angle vs rate, desired (Bezier at the measured phase) solid, actual dashed.

    One column per rollout (gait speed), one row per joint in stance order; the last
    ``last_seconds`` of each rollout, past its start transient. The desired rate is
    ``b'(tau) dtau/dt`` with ``dtau/dt`` differentiated within each step.
    """
    figure, grid = plt.subplots(
        len(JOINTS),
        len(rollouts),
        figsize=(3.3 * len(rollouts), 2.6 * len(JOINTS)),
        squeeze=False,
    )
    for column, rollout in enumerate(rollouts):
        time_s = np.array(rollout.time_s)
        keep = time_s >= time_s[-1] - last_seconds
        tau = rollout.phase[keep]
        angles, rates, t = rollout.joint_angles[keep], rollout.joint_rates[keep], time_s[keep]
        for segment in _step_segments(tau):
            tau_s = tau[segment]
            desired = np.array([bezier(rollout.alpha, s) for s in tau_s])
            tau_rate = np.gradient(tau_s, t[segment])
            desired_rate = np.array(
                [
                    bezier_derivative(rollout.alpha, s) * r
                    for s, r in zip(tau_s, tau_rate, strict=True)
                ]
            )
            for row in range(len(JOINTS)):
                axes = grid[row, column]
                axes.plot(desired[:, row], desired_rate[:, row], "-", color="black", lw=1.2)
                axes.plot(angles[segment, row], rates[segment, row], "--", color="tab:red", lw=1.0)
        speed = rollout.gait.rsplit("-", 1)[-1]
        ending = "" if rollout.termination_reason is None else f" ({rollout.termination_reason})"
        grid[0, column].set_title(
            f"{rollout.gait} ({speed} m/s)\n{rollout.controller}, mu = {rollout.mu:g}{ending}",
            fontsize=9,
        )
        for row, joint in enumerate(JOINTS):
            axes = grid[row, column]
            axes.grid(True, alpha=0.3)
            axes.tick_params(labelsize=7)
            if column == 0:
                axes.set_ylabel(f"{joint}\nrate (rad/s)", fontsize=8)
            if row == len(JOINTS) - 1:
                axes.set_xlabel("angle (rad)", fontsize=8)
    figure.legend(
        [plt.Line2D([], [], color="black"), plt.Line2D([], [], color="tab:red", ls="--")],
        [
            "desired: the Bezier virtual constraint at the measured phase "
            "(extrapolated where the phase leaves [0, 1])",
            "actual",
        ],
        loc="lower center",
        ncol=2,
        fontsize=9,
        bbox_to_anchor=(0.5, -0.01),
    )
    figure.suptitle(
        f"Phase portraits of the joints, last {last_seconds:g} s of each run "
        "(cf. the paper's Fig. 6)"
    )
    figure.tight_layout(rect=(0, 0.03, 1, 0.98))
    return _save(figure, path)


def _skeleton(model: mujoco.MjModel, data: mujoco.MjData, qpos: np.ndarray):
    """Line segments (x, z) of the robot at ``qpos``: body origin to child origin, and each
    site (feet, torso top) to its body's origin. Returns (segments, body of each segment)."""
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    segments, owners = [], []
    for body in range(2, model.nbody):  # body 0 is the world, 1 the floating base
        parent = model.body_parentid[body]
        a, b = data.xpos[parent][[0, 2]], data.xpos[body][[0, 2]]
        if np.linalg.norm(b - a) > 1e-6:
            segments.append((a, b))
            owners.append(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body))
    for site in range(model.nsite):
        body = model.site_bodyid[site]
        a, b = data.xpos[body][[0, 2]], data.site_xpos[site][[0, 2]]
        if np.linalg.norm(b - a) > 1e-6:
            segments.append((a, b))
            owners.append(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, site))
    return segments, owners


def _foot(model: mujoco.MjModel, data: mujoco.MjData, leg: str) -> np.ndarray:
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{leg}_foot")
    return data.site_xpos[site][[0, 2]].copy()


def slipping_step(
    rollout: Rollout, model: mujoco.MjModel, path: Path, snapshots: int = 7, after_s: float = 3.0
) -> Path:
    """Stick figures through one step that starts with a slipping impact (the paper's Figs. 4/5).

    The step is the first one after ``after_s`` that begins with an impact into slip. Every tile
    shares the world frame; under each figure a zoom on the stance foot shows its path since the
    step's touchdown (grey triangle), so the few centimetres of slip are visible.
    """
    impacts = [(t, e) for t, e in rollout.events if e.startswith("I:")]
    start = next(
        (i for i, (t, e) in enumerate(impacts) if t >= after_s and e.endswith("->s")), None
    )
    if start is None:
        start = next((i for i, (_, e) in enumerate(impacts) if e.endswith("->s")), None)
    times = np.array(rollout.time_s)
    if start is None or start + 1 >= len(impacts):
        figure, axes = plt.subplots(figsize=(6, 2))
        axes.text(0.5, 0.5, "no complete step starting with a slipping impact", ha="center")
        axes.axis("off")
        return _save(figure, path)
    t0, t1 = impacts[start][0], impacts[start + 1][0]
    inside = np.flatnonzero((times > t0) & (times < t1))  # control instants within the step
    picks = inside[np.unique(np.linspace(0, len(inside) - 1, snapshots).round().astype(int))]
    data = mujoco.MjData(model)
    stance = rollout.stance_leg[picks[0]]
    slip_m = np.array(rollout.slip_distance_m)
    feet = []
    for index in inside:
        _skeleton(model, data, rollout.qpos[index])
        feet.append(_foot(model, data, stance))
    # Where the foot landed: back from the first instant by the slip since the touchdown (the
    # foot was in the air before it, so all of that period's slip is this foot's).
    landing = feet[0] - np.array([slip_m[inside[0]] - slip_m[inside[0] - 1], 0.0])
    feet_cm = 100 * (np.array([landing, *feet]) - landing)
    figure, tiles = plt.subplots(
        2,
        len(picks),
        figsize=(1.9 * len(picks), 4.6),
        sharey="row",
        gridspec_kw={"height_ratios": [3.2, 1]},
        squeeze=False,
    )
    foot_start = landing
    for column, index in enumerate(picks):
        axes, zoom = tiles[0, column], tiles[1, column]
        segments, owners = _skeleton(model, data, rollout.qpos[index])
        for (a, b), owner in zip(segments, owners, strict=True):
            side = owner.split("_")[0]
            colour = "tab:red" if side == stance else ("tab:blue" if side in _SIDES else "black")
            axes.plot([a[0], b[0]], [a[1], b[1]], "-", color=colour, lw=3, solid_capstyle="round")
        slipping = rollout.domain[index] == "slip"
        foot = _foot(model, data, stance)
        axes.plot(*foot, "o", color="tab:orange" if slipping else "tab:red", ms=7, zorder=5)
        axes.axhline(0.0, color="saddlebrown", lw=2)
        axes.set_title(f"t = {times[index] - t0:.2f} s\n{rollout.domain[index]}", fontsize=9)
        axes.set_xlim(foot_start[0] - 0.45, foot_start[0] + 0.55)
        axes.set_ylim(-0.05, 1.45)
        axes.set_aspect("equal")
        axes.set_xticks([])
        axes.tick_params(labelsize=7)
        upto = int(np.searchsorted(inside, index)) + 2  # landing, then up to this instant
        zoom.plot(feet_cm[:upto, 0], feet_cm[:upto, 1], "-", color="tab:orange", lw=2)
        zoom.plot(*feet_cm[upto - 1], "o", color="tab:orange" if slipping else "tab:red", ms=6)
        zoom.plot(0, 0, "^", color="gray", ms=8)
        zoom.axhline(0.0, color="saddlebrown", lw=1)
        zoom.set_xlim(-1.5, max(5.0, float(feet_cm[:, 0].max()) + 1.0))
        zoom.set_ylim(-0.5, 1.0)
        slipped_cm = 100 * (slip_m[index] - slip_m[inside[0] - 1])
        zoom.set_xlabel(f"foot x (cm); slip {slipped_cm:.1f} cm", fontsize=8)
        zoom.tick_params(labelsize=7)
        zoom.grid(True, alpha=0.3)
    tiles[0, 0].set_ylabel("height (m)")
    tiles[1, 0].set_ylabel("foot z (cm)", fontsize=8)
    figure.legend(
        handles=[
            Patch(color="tab:red", label=f"stance leg ({stance})"),
            Patch(color="tab:blue", label="swing leg"),
            Patch(color="black", label="torso"),
            plt.Line2D([], [], marker="o", ls="", color="tab:orange", label="stance foot slipping"),
            plt.Line2D([], [], marker="o", ls="", color="tab:red", label="stance foot sticking"),
            plt.Line2D([], [], marker="^", ls="", color="gray", label="stance foot at touchdown"),
        ],
        loc="lower center",
        ncol=6,
        fontsize=8,
        bbox_to_anchor=(0.5, -0.05),
    )
    figure.suptitle(
        f"One slipping step of {rollout.gait} ({rollout.controller}, mu = {rollout.mu:g}), "
        f"touchdown at {t0:.2f} s to the next at {t1:.2f} s (cf. the paper's Figs. 4 and 5)",
        fontsize=10,
    )
    figure.tight_layout(rect=(0, 0.03, 1, 1))
    return _save(figure, path)


def _intervals(rollout: Rollout, t0: float, t1: float) -> list[tuple[float, float, str]]:
    """(start, end, domain) over [t0, t1]: cut at the exact event times, each piece named by the
    domain the env reported at a control instant inside it (or the next one)."""
    times = np.array(rollout.time_s)
    cuts = sorted({t0, t1, *(t for t, _ in rollout.events if t0 < t < t1)})
    pieces = []
    for a, b in itertools.pairwise(cuts):
        index = min(int(np.searchsorted(times, (a + b) / 2)), len(times) - 1)
        if times[index] > b and index > 0 and times[index - 1] >= a:
            index -= 1
        pieces.append((a, b, rollout.domain[index]))
    return pieces


def timeline(rollout: Rollout, path: Path, start_s: float = 3.0, seconds: float = 2.5) -> Path:
    """Contact domains and events over a few steps, with the friction-cone usage and the slip.

    Top: the stance foot's domain as coloured bands, each event (a graph edge such as
    ``I:0->s``) a vertical line labelled at its exact time, and the stance leg of each step.
    Middle: ``|lambda_x| / (mu lambda_z)``, 1 on the cone's edge. Bottom: cumulative slip.
    """
    times = np.array(rollout.time_s)
    start_s = min(start_s, max(0.0, times[-1] - seconds))
    t1 = min(times[-1], start_s + seconds)
    keep = (times >= start_s) & (times <= t1)
    figure, (band, cone, slip) = plt.subplots(
        3, 1, figsize=(10, 6.2), sharex=True, gridspec_kw={"height_ratios": [1.3, 1, 1]}
    )
    domains = set()
    for a, b, domain in _intervals(rollout, start_s, t1):
        band.axvspan(a, b, color=_DOMAIN_COLOURS.get(domain, _OTHER_COLOUR), alpha=0.8, lw=0)
        domains.add(domain)
    events = [(t, e) for t, e in rollout.events if start_s <= t <= t1]
    for number, (t, edge) in enumerate(events):
        for axes in (band, cone, slip):
            axes.axvline(t, color="black", lw=0.7, alpha=0.6)
        band.text(
            t,
            0.86 - 0.2 * (number % 2),
            f" {edge}",
            ha="left",
            va="center",
            fontsize=8,
            bbox={"facecolor": "white", "alpha": 0.85, "lw": 0, "pad": 1},
        )
    impacts = [start_s, *(t for t, e in events if e.startswith("I:")), t1]
    for a, b in itertools.pairwise(impacts):
        if b - a > 0.1 * seconds:
            index = min(int(np.searchsorted(times, (a + b) / 2)), len(times) - 1)
            band.text(
                (a + b) / 2,
                0.25,
                f"stance: {rollout.stance_leg[index]}",
                ha="center",
                fontsize=8,
                color="white",
            )
    band.set_yticks([])
    band.set_ylim(0, 1)
    band.set_xlim(start_s, t1)
    band.legend(
        handles=[
            Patch(color=_DOMAIN_COLOURS.get(d, _OTHER_COLOUR), label=d) for d in sorted(domains)
        ],
        loc="upper left",
        fontsize=8,
        bbox_to_anchor=(1.005, 1.0),
        title="domain",
        title_fontsize=8,
    )
    band.set_title(
        f"{rollout.gait}, {rollout.controller}, mu = {rollout.mu:g}: "
        "stance-foot contact domain and events"
    )
    force = np.array(rollout.contact_force)[keep]
    with np.errstate(divide="ignore", invalid="ignore"):
        usage = np.where(force[:, 1] > 0, np.abs(force[:, 0]) / (rollout.mu * force[:, 1]), np.nan)
    cone.plot(times[keep], usage, color="tab:purple")
    cone.axhline(1.0, color="gray", ls="--", lw=1)
    cone.set_ylabel("cone usage\n" + r"$|\lambda_x| / (\mu \lambda_z)$")
    top = float(np.nanmax(usage)) * 1.05 if np.isfinite(usage).any() else 1.15
    cone.set_ylim(0, max(1.15, top))
    cone.grid(True, alpha=0.3)
    slip_m = np.array(rollout.slip_distance_m)[keep]
    slip.plot(times[keep], 100 * (slip_m - slip_m[0]), color="tab:orange")
    slip.set_ylabel("stance-foot slip\nsince start (cm)")
    slip.set_xlabel("time since the episode's start (s)")
    slip.grid(True, alpha=0.3)
    figure.tight_layout()
    return _save(figure, path)


def mus_for_speed_plot(table: list[Cell]) -> list[float]:
    """Frictions for the panels of :func:`mcot_vs_speed`: the lowest at which anything walked,
    one in the middle of those, and the highest (fewer when fewer walked; the highest if none)."""
    walking = sorted({c.mu for c in table if c.walked})
    if not walking:
        return [max(c.mu for c in table)]
    picks = [walking[0], walking[len(walking) // 2], walking[-1]]
    return sorted(set(picks))
