"""A built wheel holds everything the package reads: installed from it alone, the env walks."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: The one top-level name the wheel installs (the agents and the harness are its subpackages).
PACKAGE = "slippery_biped_env"

#: Run from the installed copy, outside the repository: makes and steps the default env.
_CHILD = """
import sys
import gymnasium as gym
import numpy as np
import slippery_biped_env
from slippery_biped_env.gait import load_gait, shipped_gaits

print(slippery_biped_env.__file__)
print(" ".join(shipped_gaits()))
for name in shipped_gaits():
    load_gait(name)
gym.make(slippery_biped_env.envs.LATEST_ENV_ID, gait="adaptive-0.30")  # (reads the index)
env = gym.make(slippery_biped_env.envs.ENV_ID)
observation, info = env.reset(seed=0)
for _ in range(20):
    observation, reward, terminated, truncated, info = env.step(np.zeros(4))
    assert not terminated, info["termination_reason"]
from slippery_biped_env.agents import shipped_agents
from slippery_biped_env.evaluation.policies import available_agents
assert {agent.name for agent in shipped_agents()} <= {c.name for c in available_agents()}
print(" ".join(agent.name for agent in shipped_agents()))
print("walked", info["x_position"])
"""


def _source_files() -> list[Path]:
    """The files a checkout holds (tracked, or new and not ignored), relative to its root."""
    listed = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"],
        cwd=ROOT,
        capture_output=True,
        check=True,
    ).stdout.decode()
    return [Path(name) for name in listed.split("\0") if name and (ROOT / name).is_file()]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("needs a git checkout to know the source files")
    work = tmp_path_factory.mktemp("wheel")
    source = work / "source"  # a clean copy: building never writes into the checkout
    for name in _source_files():
        (source / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, source / name)
    subprocess.run(
        [
            *(sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q"),
            *("-w", str(work / "dist"), str(source)),
        ],
        check=True,
        capture_output=True,
        timeout=300,
    )
    (built,) = (work / "dist").glob("*.whl")
    return built


def test_every_data_file_of_the_packages_is_in_the_wheel(wheel):
    data = {
        name.as_posix()
        for name in _source_files()
        if name.parts[0] == PACKAGE and name.suffix != ".py" and name.name != ".gitkeep"
    }
    assert any(name.endswith(".json") for name in data)  # the gait library is among them
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
    missing = data - names
    assert not missing, f"not package data: {sorted(missing)}"
    # The layout's agents/ (a README, no package) ships as documentation beside the package.
    assert any(
        name.endswith(".data/data/share/doc/slippery_biped_env/agents/README.md") for name in names
    )


def test_the_default_env_makes_and_steps_from_an_installed_wheel(wheel, tmp_path):
    target = tmp_path / "site"
    subprocess.run(
        [
            *(sys.executable, "-m", "pip", "install", "--no-deps", "-q"),
            *("--target", str(target), str(wheel)),
        ],
        check=True,
        capture_output=True,
        timeout=300,
    )
    environment = {**os.environ, "PYTHONPATH": str(target)}
    environment.pop("SLIPPERY_BIPED_GAITS", None)
    result = subprocess.run(
        [sys.executable, "-c", _CHILD],
        cwd=tmp_path,  # outside the checkout, so nothing is imported from it
        env=environment,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    location, gaits, agents, walked = result.stdout.splitlines()[-4:]
    assert Path(location).is_relative_to(target)
    assert "slippery-0.30" in gaits.split() and len(gaits.split()) == len(
        [p for p in (ROOT / "slippery_biped_env/gait/library").glob("*.json") if p.stem != "index"]
    )
    assert float(walked.split()[1]) > -0.2
    shipped = ROOT / PACKAGE / "agents" / "shipped"
    assert sorted(agents.split()) == sorted(p.name for p in shipped.iterdir() if p.is_dir())


def test_the_wheel_installs_one_top_level_name(wheel):
    """``agents`` and ``evaluation`` are taken on the package index: neither is installed."""
    with zipfile.ZipFile(wheel) as archive:
        tops = {name.split("/")[0] for name in archive.namelist()}
    # (``.dist-info`` and ``.data`` hold the metadata and the documentation: nothing imports)
    assert {top for top in tops if not top.endswith((".dist-info", ".data"))} == {PACKAGE}


def test_the_checkouts_agents_folder_holds_no_package_and_points_at_every_shipped_agent():
    """The layout's top-level ``agents/`` is a README, not a package that a wheel would have to
    install under the taken name; it links every shipped agent's card."""
    folder = ROOT / "agents"
    assert folder.is_dir() and not folder.is_symlink()
    assert not list(folder.rglob("*.py"))
    readme = (folder / "README.md").read_text(encoding="utf-8")
    shipped = ROOT / PACKAGE / "agents" / "shipped"
    for agent in (p for p in shipped.iterdir() if p.is_dir()):
        assert f"(../{PACKAGE}/agents/shipped/{agent.name}/card.md)" in readme, agent.name
