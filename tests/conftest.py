"""Fixtures shared by the test modules, made once per session: the robots most tests are
written on, and the documentation site.

A test module that means something else by one of these names (``paper`` as the paper's
constraint or scenario) defines its own fixture, which takes precedence in that module.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from holoforce.robot import Robot

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def paper() -> Robot:
    """The paper's two-link arm (the project's ``urdf/paper_two_link.urdf``)."""
    return Robot.load("paper_two_link")


@pytest.fixture(scope="session")
def panda() -> Robot:
    """The 7-DOF Panda arm of example-robot-data, its fingers locked."""
    return Robot.load("panda")


@pytest.fixture(scope="session")
def ur5() -> Robot:
    """The 6-DOF UR5 of example-robot-data."""
    return Robot.load("ur5")


@pytest.fixture(scope="session")
def robots(paper, panda, ur5) -> dict[str, Robot]:
    """The three by name."""
    return {"paper_two_link": paper, "panda": panda, "ur5": ur5}


@pytest.fixture(scope="session")
def site(tmp_path_factory) -> Path:
    """The documentation built with ``mkdocs build --strict`` into a temporary folder.

    The docs extra (mkdocs, mkdocstrings) is part of the test extra: without it this fails,
    rather than skips.
    """
    missing = [m for m in ("mkdocs", "mkdocstrings", "mkdocstrings_handlers.python")
               if importlib.util.find_spec(m.split(".")[0]) is None]  # fmt: skip
    if missing:
        pytest.fail(
            f"the documentation tests need {', '.join(missing)}: pip install -e '.[docs]' "
            "(the test extra includes it)"
        )
    out = tmp_path_factory.mktemp("site")
    result = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(ROOT / "mkdocs.yml"),
         "-d", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert result.returncode == 0, f"mkdocs build --strict failed:\n{result.stderr}"
    return out
