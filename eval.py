"""Evaluate the reference controllers and the shipped agents of SlipperyBiped-v0: falls and MCOT+
across friction and speed, the paper's claims reproduced, tables, figures (``--help`` for all).

    python eval.py              # the default sweep, into runs/eval-<timestamp>
    python eval.py --quick      # a small one
    python eval.py --resume runs/eval-20261214-120000   # finish an interrupted run

The harness is the ``slippery_biped_env.evaluation`` package; this script is its command line.
"""

import os
import sys

if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"  # headless: render offscreen; must precede importing MuJoCo

from slippery_biped_env.evaluation.cli import main

if __name__ == "__main__":
    sys.exit(main())
