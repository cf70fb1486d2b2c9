"""The evaluation, start to finish: check everything, run what is missing, write the run folder.

A run folder holds ``sweep.json`` (what was asked), ``results.csv`` (one row per finished
episode, rewritten atomically as chunks finish), and once the sweep is complete ``summary.json``,
``report.md``, ``reproduction.md``/``.json`` and ``figures/*.png`` (plus ``video.mp4`` and
``datasets/`` when asked). Running the same sweep into the same folder again runs only the
episodes that ``results.csv`` lacks, so an interrupted run is finished by rerunning it; a folder
that holds a different sweep is refused unless ``overwrite``.

All input is checked before any episode starts: agents, checkpoints, gaits, the grid, the output
folder, and the optional extras the options need.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
from tqdm import tqdm

from slippery_biped_env.evaluation import plots
from slippery_biped_env.evaluation.dataset import minari_available, save_reference_dataset
from slippery_biped_env.evaluation.executors import chunks, executor_for
from slippery_biped_env.evaluation.policies import Candidate, resolve_agents
from slippery_biped_env.evaluation.report import markdown_report, summary_data
from slippery_biped_env.evaluation.results import (
    EpisodeResult,
    ResultsFileError,
    read_results,
    write_json,
    write_results,
    write_text,
)
from slippery_biped_env.evaluation.rollouts import Rollout, record
from slippery_biped_env.evaluation.runner import make_env
from slippery_biped_env.evaluation.summary import cells, lowest_walkable
from slippery_biped_env.evaluation.sweep import EpisodeSpec, Sweep
from slippery_biped_env.evaluation.video import video_available, write_video
from slippery_biped_env.gait.library import load_gait
from slippery_biped_env.gait.reproduction import Reproduction, reproduce
from slippery_biped_env.model import load_model

__all__ = ["FIGURES", "FigureSettings", "RunOptions", "RunOutcome", "evaluate", "prepare"]


#: The recorded runs behind the paper-style figures (shipped gaits, whatever the sweep):
#: phase portraits of the slippery gaits under PD (the robot's controller) at a friction where
#: all four speeds walk; one slipping step and the domain timeline of slippery-0.30 under IO (the
#: paper's simulation controller) at its design friction; the video contrasts the sticky and
#: slippery gaits under PD on ground where the first one marches in place.
@dataclass(frozen=True)
class FigureSettings:
    portrait_controller: str = "pd"
    portrait_mu: float = 0.15
    step_gait: str = "slippery-0.30"
    step_controller: str = "io"
    rollout_seconds: float = 12.0
    video_gaits: tuple[str, str] = ("sticky-0.30", "slippery-0.30")
    video_controller: str = "pd"
    video_mu: float = 0.2
    video_seconds: float = 6.0
    video_fps: int = 25


FIGURES = FigureSettings()


@dataclass(frozen=True)
class RunOptions:
    """How to run a sweep (none of this changes its results)."""

    out: Path
    executor: str = "local"  # "local" processes or "ray"
    address: str | None = None  # a Ray cluster's address; None starts Ray locally
    workers: int = field(default_factory=lambda: os.cpu_count() or 1)
    progress: bool = True
    report: bool = True  # reproduction, figures, summary.json, report.md
    video: bool = False
    video_seconds: float = FIGURES.video_seconds  # simulated seconds of each clip
    dataset: bool = False
    dataset_episodes: int = 18
    overwrite: bool = False


@dataclass
class RunOutcome:
    out: Path
    results: list[EpisodeResult]
    ran: int  # episodes run by this invocation
    reused: int  # episodes found finished in the folder
    files: dict[str, str]


def _check_folder(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        write_text(out / ".write-test", "")
        (out / ".write-test").unlink()
    except OSError as error:
        raise ValueError(f"--out {out}: cannot write there ({error.strerror or error})") from None


def _clean_temporaries(out: Path) -> None:
    """Remove temporary files a killed run left behind (never a finished file)."""
    for path in out.glob(".*.tmp*"):
        if path.is_file():
            path.unlink()


def prepare(
    sweep: Sweep, options: RunOptions
) -> tuple[list[Candidate], list[EpisodeSpec], list[EpisodeResult]]:
    """Check everything and read what the folder has finished; raise ValueError on bad input.

    Returns the agents, every episode of the sweep, and the finished results among them.
    """
    _executor(options)  # (names a bad --executor, --workers or --address)
    if options.dataset and not minari_available():
        raise ValueError("--save-dataset needs Minari with HDF5: pip install -e '.[minari]'")
    if options.dataset and options.dataset_episodes < 1:
        raise ValueError(f"--dataset-episodes must be at least 1, not {options.dataset_episodes}")
    if options.video and not options.video_seconds > 0:
        raise ValueError(f"--video-seconds must be positive, not {options.video_seconds}")
    if options.video:
        problem = video_available()
        if problem:
            raise ValueError(problem)
    candidates = resolve_agents(list(sweep.agents))
    specs = sweep.episodes(candidates)
    out = options.out
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    saved_path = out / "sweep.json"
    if saved_path.exists() and not options.overwrite:
        try:
            saved = Sweep.from_dict(json.loads(saved_path.read_text()))
        except (ValueError, TypeError) as error:
            raise ValueError(f"{saved_path} is not a sweep file ({error})") from None
        if saved != sweep:
            differ = [k for k, v in sweep.to_dict().items() if saved.to_dict().get(k) != v]
            raise ValueError(
                f"--out {out} holds a different sweep (it differs in {', '.join(differ)}): "
                "choose another --out, resume it with --resume, or pass --overwrite"
            )
    _check_folder(out)
    done: list[EpisodeResult] = []
    results_path = out / "results.csv"
    if results_path.exists() and not options.overwrite:
        try:
            finished = {r.key: r for r in read_results(results_path)}
        except ResultsFileError as error:
            raise ValueError(f"cannot resume: {error}") from None
        done = [finished[s.key] for s in specs if s.key in finished]
    finished_keys = {r.key for r in done}
    _check_envs([s for s in specs if s.key not in finished_keys])
    return candidates, specs, done


def _check_envs(specs: list[EpisodeSpec]) -> None:
    """Build each distinct env of these episodes once, here: a bad keyword argument is reported
    before any work, and the physics is compiled to C once (cached on disk) instead of by every
    worker at the same time."""
    for env_id, kwargs, agent in dict.fromkeys((s.env_id, s.env_kwargs, s.agent) for s in specs):
        try:
            make_env(dict(kwargs), 1.0, env_id).close()
        except (ValueError, TypeError, gym.error.Error) as error:
            raise ValueError(f"agent {agent!r}: its env {env_id} cannot be made: {error}") from None


def _executor(options: RunOptions):
    return executor_for(options.executor, options.workers, options.address)


def evaluate(sweep: Sweep, options: RunOptions, log: Callable[[str], None] = print) -> RunOutcome:
    """Run the sweep's missing episodes and write every file of the run folder."""
    started = time.perf_counter()
    _, specs, done = prepare(sweep, options)
    out = options.out
    _clean_temporaries(out)
    if options.overwrite:
        for name in ("results.csv", "summary.json", "report.md"):
            (out / name).unlink(missing_ok=True)
    write_json(out / "sweep.json", sweep.to_dict())
    finished = {r.key for r in done}
    pending = [s for s in specs if s.key not in finished]
    results = list(done)
    log(
        f"{len(specs)} episodes in the sweep: {len(done)} already in {out}, {len(pending)} to run "
        f"({options.executor}, {options.workers} worker{'s' * (options.workers != 1)})"
    )
    bar = tqdm(total=len(pending), unit="episode", desc="episodes", disable=not options.progress)

    def finished_chunk(chunk: list[EpisodeResult]) -> None:
        results.extend(chunk)
        write_results(out / "results.csv", results)
        bar.update(len(chunk))

    sweep_started = time.perf_counter()
    try:
        if not (out / "results.csv").exists():
            write_results(out / "results.csv", results)
        _executor(options).run(
            chunks(pending), sweep.episode_seconds, sweep.transient_seconds, finished_chunk
        )
    finally:
        bar.close()
    sweep_s = time.perf_counter() - sweep_started
    files = {"sweep": "sweep.json", "results": "results.csv"}
    if options.report:
        files |= _write_report(sweep, options, results, sweep_s, started, len(pending), log)
    return RunOutcome(out, sorted(results, key=lambda r: r.key), len(pending), len(done), files)


def _figure_rollouts(log: Callable[[str], None]) -> tuple[list[Rollout], Rollout]:
    seconds = FIGURES.rollout_seconds
    step_gait = load_gait(FIGURES.step_gait)
    portraits = [
        record(f"slippery-{speed:.2f}", FIGURES.portrait_controller, FIGURES.portrait_mu, seconds)
        for speed in (0.26, 0.30, 0.38, 0.42)
    ]
    step = record(step_gait.name, FIGURES.step_controller, step_gait.design_mu, seconds)
    log("figure rollouts recorded")
    return portraits, step


def _write_report(
    sweep: Sweep,
    options: RunOptions,
    results: list[EpisodeResult],
    sweep_s: float,
    started: float,
    ran: int,
    log: Callable[[str], None],
) -> dict[str, str]:
    out = options.out
    table, by_gait = cells(results), cells(results, by_gait=True)
    walkable = sorted(
        lowest_walkable(table) + lowest_walkable(by_gait),
        key=lambda w: (w.policy, w.gait != "all", w.gait),
    )
    reproduction: Reproduction = reproduce(progress=False)
    reproduction.save(out)
    log("paper reproduction done")
    figures_dir = out / "figures"
    figures_dir.mkdir(exist_ok=True)
    portraits, step = _figure_rollouts(log)
    grid = sorted(sweep.mu_grid)
    model = load_model(load_gait(FIGURES.step_gait).robot)
    made = {
        "Walk rate vs friction": plots.walk_rate_vs_mu(table, figures_dir / "walk_rate_vs_mu.png"),
        "MCOT+ vs friction": plots.mcot_vs_mu(table, figures_dir / "mcot_vs_mu.png"),
        "MCOT+ vs speed (paper Fig. 7)": plots.mcot_vs_speed(
            by_gait, plots.mus_for_speed_plot(by_gait), figures_dir / "mcot_vs_speed.png"
        ),
        "Phase portraits of the slippery gaits, desired vs actual (paper Fig. 6)": (
            plots.phase_portraits(portraits, figures_dir / "phase_portraits.png")
        ),
        "One slipping step (paper Figs. 4 and 5)": plots.slipping_step(
            step, model, figures_dir / "slipping_step.png"
        ),
        "Contact domains and events over a few steps": plots.timeline(
            step, figures_dir / "timeline.png"
        ),
    }
    figures = {caption: str(path.relative_to(out)) for caption, path in made.items()}
    files = {"report": "report.md", "summary": "summary.json", "reproduction": "reproduction.md"}
    files |= {Path(p).stem: p for p in figures.values()}
    extras = []
    if options.video:
        clips = [
            record(
                gait,
                FIGURES.video_controller,
                FIGURES.video_mu,
                options.video_seconds,
                render_every=round(100 / FIGURES.video_fps),
            )
            for gait in FIGURES.video_gaits
        ]
        write_video(out / "video.mp4", clips, FIGURES.video_fps)
        files["video"] = "video.mp4"
        left, right = FIGURES.video_gaits
        extras.append(
            f"[`video.mp4`](video.mp4): {left} (left) and {right} (right) under "
            f"{FIGURES.video_controller} at mu = {FIGURES.video_mu:g}, MuJoCo-rendered"
        )
        log("video written")
    if options.dataset:
        ids = _datasets(sweep, options, results)
        files["datasets"] = "datasets"
        extras.append(
            "Minari datasets under [`datasets/`](datasets) (set `MINARI_DATASETS_PATH` to it, "
            "then `minari.load_dataset(id)`; friction per episode in its metadata's options): "
            + ", ".join(f"`{i}`" for i in ids)
        )
        log(f"datasets written: {', '.join(ids)}")
    cpu_s = sum(r.wall_time_s for r in results)
    settings = {
        "frictions": ", ".join(f"{m:g}" for m in grid),
        "seeds": len(sweep.seeds),
        "episode": f"{sweep.episode_seconds:g} s",
        "steady window": f"after the first {sweep.transient_seconds:g} s",
        "executor": f"{options.executor}, {options.workers} workers",
        "sweep wall time": f"{sweep_s:.0f} s for {ran} episodes run now",
    }
    timing = {
        "sweep_wall_time_s": sweep_s,
        "episodes_run": ran,
        "episodes_reused": len(results) - ran,
        "episode_time_sum_s": cpu_s,
    }
    design_mu = load_gait(FIGURES.step_gait).design_mu
    report = markdown_report(
        results=results,
        table=table,
        walkable=walkable,
        settings=settings,
        reproduction=reproduction,
        design_mu=design_mu,
        figures=figures,
        extras=extras,
    )
    write_text(out / "report.md", report)
    timing["total_wall_time_s"] = time.perf_counter() - started
    write_json(
        out / "summary.json",
        summary_data(
            sweep=sweep.to_dict(),
            results=results,
            table=table,
            table_by_gait=by_gait,
            walkable=walkable,
            reproduction=reproduction,
            timing=timing,
            files=files,
        ),
    )
    return files


def _datasets(sweep: Sweep, options: RunOptions, results: list[EpisodeResult]) -> list[str]:
    """One dataset per reference policy of the sweep, on its gait nearest 0.30 m/s."""
    chosen: dict[tuple[str, str], EpisodeResult] = {}
    for r in results:
        if not r.agent.startswith("reference-"):
            continue
        key = (r.agent, r.controller)
        if key not in chosen or abs(r.speed_mps - 0.30) < abs(chosen[key].speed_mps - 0.30):
            chosen[key] = r
    return [
        save_reference_dataset(
            options.out / "datasets",
            agent,
            row.gait,
            controller,
            sorted(sweep.mu_grid),
            options.dataset_episodes,
            sweep.episode_seconds,
        )
        for (agent, controller), row in sorted(chosen.items())
    ]
