"""Model cards: what an exported agent is, how exactly it was trained, and how well it walks.

The card is written from the policy's JSON config, so its training facts (command, steps, seed,
wall time, machine, hyperparameters) cannot drift from the weights. The evaluation and the known
weaknesses are measured later, by the evaluation harness, and written into their sections by hand
or by that harness; :func:`write_card` starts them as placeholders that say so.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from slippery_biped_env.agents.exported import CARD_FILE, CONFIG_FILE

__all__ = ["card_text", "write_card"]

_PENDING = "Not measured yet: see the evaluation harness (`eval.py`) for the protocol."


def card_text(
    config: Mapping[str, Any], evaluation: str | None = None, weaknesses: str | None = None
) -> str:
    """The markdown card of the policy configured by ``config``
    (:mod:`slippery_biped_env.agents.exported`)."""
    training = config.get("training", {})
    env_kwargs = json.dumps(config["env_kwargs"], sort_keys=True)
    wall_time_s = training.get("wall_time_s")
    wall = (
        "unknown" if wall_time_s is None else f"{wall_time_s:,.0f} s ({wall_time_s / 3600:.2f} h)"
    )
    machine = training.get("machine", {})
    steps = training.get("num_timesteps")
    version = training.get("versions", {}).get("stable_baselines3", "?")
    normalization = config.get("observation_normalization")
    rows = [
        ("Agent", f"`{config['name']}`"),
        ("Algorithm", f"{config['algorithm'].upper()} (stable-baselines3 {version})"),
        ("Action mode", str(config["env_kwargs"].get("action_mode", "residual"))),
        ("Environment", f"`{config['env_id']}` with `{env_kwargs}`"),
        ("Training steps", f"{steps:,} env steps" if isinstance(steps, int) else "unknown"),
        ("Seed", str(training.get("seed", "?"))),
        (
            "Wall time",
            f"{wall} on {machine.get('cpu_count', '?')} CPU cores ({machine.get('platform', '?')})",
        ),
        ("Friction in training", _friction(config["env_kwargs"], training.get("friction_bands"))),
        ("Regulariser", _regulariser(training.get("regulariser"))),
        (
            "Observation normalisation",
            "VecNormalize's, inside the policy" if normalization else "none",
        ),
    ]
    commands = training.get("commands") or []
    hyperparameters = json.dumps(training.get("hyperparameters", {}), indent=2, sort_keys=True)
    lines = [
        f"# {config['name']}",
        "",
        training.get("description", ""),
        "",
        "| | |",
        "|---|---|",
        *(f"| {key} | {value} |" for key, value in rows),
        "",
        "## Training command",
        "",
        "Run from the repository root; a resumed run lists each command in order.",
        "",
        "```bash",
        *commands,
        "```",
        "",
        "## Hyperparameters",
        "",
        "```json",
        hyperparameters,
        "```",
        "",
        "## Learning curves",
        "",
        "`learning_curves.png` (walk rate and speed per friction band, MCOT+, fall and fault rate"
        " of the training episodes) and `learning_curves.csv` (every logged point) beside this"
        " card; `python -m slippery_biped_env.agents.curves <run-dir> <folder>` redraws them"
        " from a run's TensorBoard logs.",
        "",
        "## Evaluation",
        "",
        evaluation or _PENDING,
        "",
        "## Known weaknesses",
        "",
        weaknesses or _PENDING,
        "",
    ]
    return "\n".join(lines)


def _friction(env_kwargs: Mapping[str, Any], bands: list[list[float]] | None) -> str:
    """How each training episode's mu was drawn."""
    if bands:
        shares = ", ".join(f"{low:g}-{high:g}: {share:.0%}" for low, high, share in bands)
        return f"bands at fixed shares of the episodes, log-uniform inside each ({shares})"
    friction = env_kwargs.get("friction")
    if isinstance(friction, list | tuple):
        low, high = friction
        how = env_kwargs.get("friction_distribution", "uniform")
        return f"{how} in [{low:g}, {high:g}]"
    return f"{friction}" if friction is not None else "the env's default"


def _regulariser(regulariser: Mapping[str, Any] | None) -> str:
    if not regulariser:
        return "none"
    low, high = regulariser["friction"]
    return (
        f"behaviour cloning of the {regulariser['expert']} reference, weight "
        f"{regulariser['weight']:g}, on {regulariser['steps']:,} demonstration steps at mu "
        f"{low:g}-{high:g}"
    )


def write_card(folder: Path, evaluation: str | None = None, weaknesses: str | None = None) -> Path:
    """Writes (replacing) ``folder/card.md`` from ``folder/config.json``; returns its path."""
    folder = Path(folder)
    config = json.loads((folder / CONFIG_FILE).read_text())
    path = folder / CARD_FILE
    path.write_text(card_text(config, evaluation, weaknesses))
    return path
