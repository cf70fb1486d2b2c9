"""Machine instructions per ``SlipperyBiped-v2`` step, counted by Valgrind: a speed A/B that noise
does not move.

Wall-clock ratios on a shared machine swing by 20-30 % from one run to the next
(``bench_env.py`` says so beside its figures), which hides any change smaller than that. The
number of instructions a step executes does not depend on the machine's load: two runs of the
same code agree to a few hundredths of a percent (Python's hash seed varies). So a change to the
simulator's or the env's Python can be compared with the code before it by counting instead of
timing: ``--trees OLD NEW`` runs each setting in both checkouts and prints the ratio. An
instruction is not a fixed time (a division takes longer than an addition, and a cache miss longer
still), so a count is the A/B of small changes, not a speed to report: report ``bench_env.py``'s
ratios.

Each setting runs in its own process under ``valgrind --tool=callgrind`` with counting off; the
process makes its env, steps it ``WARM_UP_STEPS`` times (the compile cache loaded, the episode
under way), switches counting on (``callgrind_control``), takes ``--steps`` steps with the
setting's actions and switches counting off. The settings are ``step_breakdown.py``'s: dry
ground and ice with a zero residual, ice with residuals drawn from the whole action box (the
event path at its most frequent), and the training setting of ``bench_train.py``, over its whole
friction range and at its slippery end. Their actions are drawn here, once, and every checkout
steps the same ones (the counted process needs only the env). Valgrind runs the code about fifty
times slower than the processor, so a run of the five settings at 300 steps takes about four
minutes a checkout.

Needs Valgrind (``apt install valgrind``): a development tool, not a dependency of the package.

Run: ``PYTHONPATH=. python benchmarks/instructions.py [--steps 300] [--trees PATH [PATH ...]]``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from step_breakdown import Setting

#: Steps before counting starts.
WARM_UP_STEPS = 50
_COLLECTED = re.compile(r"Collected\s*:\s*(\d+)")


def child(friction: float | list[float], actions_path: str) -> None:
    """The counted process: warm up, count the env steps of the actions saved at
    ``actions_path`` after the first ``WARM_UP_STEPS``, stop counting."""
    import gymnasium as gym

    import slippery_biped_env  # noqa: F401  (registers the envs)
    from slippery_biped_env.envs import LATEST_ENV_ID

    env = gym.make(
        LATEST_ENV_ID, friction=tuple(friction) if isinstance(friction, list) else friction
    )
    env.reset(seed=0)
    actions = np.load(actions_path)

    def run(indices: range) -> None:
        for i in indices:
            _, _, terminated, truncated, _ = env.step(actions[i])
            if terminated or truncated:
                env.reset()

    run(range(WARM_UP_STEPS))
    _instrument("on")
    run(range(WARM_UP_STEPS, len(actions)))
    _instrument("off")


def _instrument(state: str) -> None:
    subprocess.run(
        ["callgrind_control", "-i", state, str(os.getpid())], capture_output=True, check=True
    )


def count(tree: Path, setting: Setting, steps: int) -> float:
    """Instructions per step of one setting, with ``tree`` on the import path (after this
    folder)."""
    with tempfile.TemporaryDirectory() as scratch:
        actions_path = Path(scratch) / "actions.npy"
        np.save(actions_path, setting.draw(np.random.default_rng(0), WARM_UP_STEPS + steps))
        command = [
            "valgrind",
            "--tool=callgrind",
            "--instr-atstart=no",
            f"--callgrind-out-file={Path(scratch) / 'callgrind.out'}",
            sys.executable,
            __file__,
            "--child",
            json.dumps(setting.friction),
            str(actions_path),
        ]
        environment = {**os.environ, "PYTHONPATH": str(tree)}
        result = subprocess.run(command, capture_output=True, text=True, env=environment)
    if result.returncode != 0 or not (found := _COLLECTED.search(result.stderr)):
        raise RuntimeError(f"the counted run in {tree} failed:\n{result.stderr[-2000:]}")
    return int(found.group(1)) / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300, help="counted steps per setting")
    parser.add_argument(
        "--trees",
        nargs="+",
        type=Path,
        default=[Path(__file__).resolve().parents[1]],
        help="checkouts to count in (the first is the base of the ratios)",
    )
    parser.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(json.loads(args.child[0]), args.child[1])
        return
    if args.steps < 1:
        parser.error("--steps must be at least 1")
    if shutil.which("valgrind") is None or shutil.which("callgrind_control") is None:
        sys.exit("instructions.py needs Valgrind (valgrind and callgrind_control on the PATH)")
    # (here, not at the top: the counted process imports the env alone, from its checkout)
    from step_breakdown import SETTINGS  # (this folder's: the settings timed there)

    trees = [tree.resolve() for tree in args.trees]
    print(f"thousand instructions per step ({args.steps} steps after {WARM_UP_STEPS})")
    print("| setting | " + " | ".join(str(tree) for tree in trees) + " |")
    print("|---|" + "---|" * len(trees))
    for setting in SETTINGS:
        counts = [count(tree, setting, args.steps) for tree in trees]
        cells = [f"{counts[0] / 1e3:.1f}"]
        cells += [f"{value / 1e3:.1f} ({value / counts[0]:.3f})" for value in counts[1:]]
        print(f"| {setting.label} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
