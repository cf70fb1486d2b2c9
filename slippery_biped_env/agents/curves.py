"""Learning curves of a training run, from its TensorBoard logs to a CSV and a figure.

A shipped agent's card states what it reached; its curves show how, and whether more steps would
have helped: walk rate per friction band (:data:`slippery_biped_env.agents.callbacks.MU_BANDS`),
speed, MCOT+, fall rate and return over the env steps. ``train.py`` writes them beside every
exported policy (``learning_curves.csv``, ``learning_curves.png``); for an earlier run,

    python -m slippery_biped_env.agents.curves runs/<run> slippery_biped_env/agents/shipped/<agent>

The CSV is long format (``step, tag, value``), one row per logged point of every tag below.
"""

from __future__ import annotations

import argparse
import csv
from collections import defaultdict
from pathlib import Path

__all__ = ["CURVES_CSV", "CURVES_PNG", "export_learning_curves", "read_scalars"]

CURVES_CSV = "learning_curves.csv"
CURVES_PNG = "learning_curves.png"
#: The logged scalars that make the curves (walking_by_mu/* are added as they appear).
TAGS = (
    "rollout/ep_rew_mean",
    "walking/walk_rate",
    "walking/fall_rate",
    "walking/fault_rate",
    "walking/speed_mps",
    "walking/mcot_plus",
    "walking/slip_per_step_m",
    "regulariser/bc_mse",  # (with train.py --bc-weight)
    "regulariser/bc_weight",
)
_BY_MU = "walking_by_mu/"


def read_scalars(tensorboard_dir: Path) -> dict[str, list[tuple[int, float]]]:
    """Every curve of :data:`TAGS` and ``walking_by_mu/*`` in the run's event files, as
    (step, value) pairs in step order (a resumed run's files are merged)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    files = sorted(Path(tensorboard_dir).rglob("events.out.tfevents.*"))
    if not files:
        raise FileNotFoundError(f"no TensorBoard event files under {tensorboard_dir}")
    curves: dict[str, dict[int, float]] = defaultdict(dict)
    for path in files:
        accumulator = EventAccumulator(str(path), size_guidance={"scalars": 0})
        accumulator.Reload()
        for tag in accumulator.Tags()["scalars"]:
            if tag in TAGS or tag.startswith(_BY_MU):
                for event in accumulator.Scalars(tag):
                    curves[tag][int(event.step)] = float(event.value)
    return {tag: sorted(points.items()) for tag, points in sorted(curves.items())}


def export_learning_curves(run_dir: Path, folder: Path) -> tuple[Path, Path]:
    """Writes ``folder/learning_curves.csv`` and ``.png`` from ``run_dir/tb``; returns both."""
    curves = read_scalars(Path(run_dir) / "tb")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    csv_path, png_path = folder / CURVES_CSV, folder / CURVES_PNG
    with csv_path.open("w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(["step", "tag", "value"])
        for tag, points in curves.items():
            writer.writerows((step, tag, f"{value:.6g}") for step, value in points)
    _plot(curves, png_path)
    return csv_path, png_path


def _smoothed(points: list[tuple[int, float]], window: int = 10) -> tuple[list[int], list[float]]:
    """A trailing mean over ``window`` logged points: each point averages only a few episodes."""
    steps = [step for step, _ in points]
    values = [value for _, value in points]
    means = [
        sum(values[max(0, i - window + 1) : i + 1]) / (i - max(0, i - window + 1) + 1)
        for i in range(len(values))
    ]
    return steps, means


def _plot(curves: dict[str, list[tuple[int, float]]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    walk = [t for t in curves if t.startswith(_BY_MU + "walk_rate")]
    speed = [t for t in curves if t.startswith(_BY_MU + "speed")]
    panels = [  # (runs logged before the friction split show the overall curve)
        ("walk rate by friction" if walk else "walk rate", walk or ["walking/walk_rate"]),
        ("speed by friction (m/s)" if speed else "speed (m/s)", speed or ["walking/speed_mps"]),
        ("MCOT+", ["walking/mcot_plus"]),
        ("fall and fault rate", ["walking/fall_rate", "walking/fault_rate"]),
    ]
    figure, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True)
    for axis, (title, tags) in zip(axes.flat, panels, strict=True):
        for tag in tags:
            if tag in curves:
                steps, values = _smoothed(curves[tag])
                label = tag.split("/")[-1].replace("walk_rate_", "").replace("speed_mps_", "")
                axis.plot(steps, values, label=label)
        axis.set_title(title)
        axis.grid(alpha=0.3)
        if len(tags) > 1 and axis.get_legend_handles_labels()[1]:  # (a panel may have no data)
            axis.legend(fontsize=7)
    for axis in axes[-1]:
        axis.set_xlabel("env steps")
    figure.suptitle("Training episodes (trailing mean of 10 logged points)")
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, help="a train.py run directory (with tb/)")
    parser.add_argument("folder", type=Path, help="where to write the CSV and the figure")
    args = parser.parse_args(argv)
    for path in export_learning_curves(args.run_dir, args.folder):
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
