"""Every Python code block of the README runs as written (a reader copies them)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.DOTALL)


def test_the_readme_has_python_to_run():
    assert BLOCKS


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_a_readme_code_block_runs(index, capsys):
    exec(compile(BLOCKS[index], f"README.md block {index + 1}", "exec"), {"__name__": "readme"})
    assert capsys.readouterr().out  # (every block shows its result)


def test_the_readme_results_table_is_the_one_the_results_files_give():
    """The headline table is generated from eval.py's results files, not typed by hand."""
    script = README.parent / "benchmarks" / "readme_results.py"
    done = subprocess.run(
        [sys.executable, str(script), "--check"], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stdout + done.stderr
