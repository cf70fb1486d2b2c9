"""Learning curves from a run's TensorBoard logs: every logged point reaches the CSV."""

from __future__ import annotations

import csv

from torch.utils.tensorboard import SummaryWriter

from slippery_biped_env.agents.curves import (
    CURVES_CSV,
    CURVES_PNG,
    export_learning_curves,
    read_scalars,
)


def _write_run(run_dir, points):
    """A run directory whose tb/ holds ``points`` as (tag, step, value), in two event files
    (as a resumed run leaves them)."""
    for part in (0, 1):
        writer = SummaryWriter(str(run_dir / "tb" / f"train_{part + 1}"))
        for tag, step, value in points[part::2]:
            writer.add_scalar(tag, value, step)
        writer.close()


def test_every_logged_walking_point_is_exported_in_step_order(tmp_path):
    points = [
        ("walking/walk_rate", 4000, 0.25),
        ("walking/walk_rate", 8000, 0.5),
        ("walking_by_mu/walk_rate_mu_0.00-0.10", 4000, 0.0),
        ("walking_by_mu/walk_rate_mu_0.00-0.10", 8000, 1.0),
        ("walking/mcot_plus", 8000, 0.07),
        ("train/loss", 8000, 3.0),  # SB3's own losses are not part of the curves
    ]
    _write_run(tmp_path / "run", points)
    curves = read_scalars(tmp_path / "run" / "tb")
    assert curves["walking/walk_rate"] == [(4000, 0.25), (8000, 0.5)]
    assert curves["walking_by_mu/walk_rate_mu_0.00-0.10"] == [(4000, 0.0), (8000, 1.0)]
    assert "train/loss" not in curves
    csv_path, png_path = export_learning_curves(tmp_path / "run", tmp_path / "out")
    assert csv_path.name == CURVES_CSV and png_path.name == CURVES_PNG
    assert png_path.stat().st_size > 1000
    with csv_path.open() as file:
        rows = list(csv.DictReader(file))
    assert len(rows) == 5
    assert {(r["tag"], int(r["step"]), float(r["value"])) for r in rows} == set(points[:5])
