"""holoforce.resources: the data folders resolve from a checkout and from a built wheel."""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from holoforce import resources
from holoforce.cli.bench import benchmarks_dir, scripts
from holoforce.constraints.loader import available_constraints, constraint_path
from holoforce.exceptions import HoloforceError
from holoforce.robot import Robot, project_robot_names
from holoforce.scenario import scenario_path

ROOT = Path(__file__).resolve().parents[1]
SUFFIX = {"urdf": ".urdf", "constraints": ".toml", "examples": ".toml", "benchmarks": ".py"}
#: The checkout's editable install (setuptools' finder on sys.meta_path) would find the
#: checkout's own compiled core as ``holoforce._core`` even for the wheel's package: drop it.
WITHOUT_EDITABLE = (
    "import sys; sys.meta_path[:] = [f for f in sys.meta_path "
    "if not getattr(f, '__module__', '').startswith('__editable__')]; "
)
SKIP = shutil.ignore_patterns("__pycache__", "*.py[cod]", ".*", "*.so")  # a clean checkout


def checkout_files(folder: str) -> set[str]:
    """The files of a checkout's data folder, relative to it (no caches)."""
    base = ROOT / folder
    return {
        p.relative_to(base).as_posix()
        for p in base.rglob("*")
        if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"
    }


def stems(folder: str) -> list[str]:
    return sorted(p.stem for p in (ROOT / folder).glob(f"*{SUFFIX[folder]}"))


def test_every_data_folder_is_found_through_the_module():
    for folder in resources.DATA_FOLDERS:
        directory = resources.data_dir(folder)
        assert directory.is_dir(), folder
        assert resources.data_names(folder, SUFFIX[folder]) == stems(folder)


def test_every_example_constraint_robot_and_benchmark_resolves_by_name():
    examples = stems("examples")
    assert "paper_two_link" in examples
    for name in examples:
        assert scenario_path(name).samefile(ROOT / "examples" / f"{name}.toml")
    assert available_constraints() == stems("constraints")
    for name in stems("constraints"):
        assert constraint_path(name).samefile(ROOT / "constraints" / f"{name}.toml")
    assert project_robot_names() == stems("urdf")
    for name in stems("urdf"):
        assert Robot.load(name).urdf_path.samefile(ROOT / "urdf" / f"{name}.urdf")
    assert benchmarks_dir().samefile(ROOT / "benchmarks")
    assert [p.name for p in scripts(benchmarks_dir())] == [
        f"{s}.py" for s in stems("benchmarks") if s.startswith("bench_") and s != "bench_all"
    ]


def test_an_unknown_folder_names_the_valid_ones():
    with pytest.raises(HoloforceError, match=r"unknown data folder 'docs'.*'examples'"):
        resources.data_dir("docs")


@pytest.fixture
def fake_install(tmp_path, monkeypatch):
    """A package folder ``tmp/holoforce`` that :func:`resources.data_dir` looks from."""
    package = tmp_path / "holoforce"
    package.mkdir()
    monkeypatch.setattr(resources, "_package_root", lambda: package)
    return package


def test_the_installed_copy_wins_over_a_checkout_folder(fake_install):
    (fake_install / "_data" / "examples").mkdir(parents=True)
    (fake_install.parent / "examples").mkdir()
    (fake_install.parent / "pyproject.toml").write_text("")
    assert resources.data_dir("examples") == fake_install / "_data" / "examples"


def test_without_an_installed_copy_the_checkout_folder_is_used(fake_install):
    (fake_install.parent / "examples").mkdir()
    (fake_install.parent / "pyproject.toml").write_text("")
    assert resources.data_dir("examples") == fake_install.parent / "examples"


def test_a_folder_beside_a_package_that_is_no_checkout_is_not_used(fake_install):
    (fake_install.parent / "examples").mkdir()  # e.g. site-packages/examples of another package
    found = resources.data_dir("examples")
    assert found == fake_install / "_data" / "examples" and not found.is_dir()
    assert resources.data_names("examples", ".toml") == []


def _can_build_without_isolation() -> str | None:
    if importlib.util.find_spec("wheel") is None:
        return "the package `wheel` is missing: pip install -e '.[test]'"
    return None


@pytest.fixture(scope="module")
def built_wheel(tmp_path_factory) -> Path:
    """The wheel of a copy of this checkout's sources (the checkout itself is left clean).

    The copy leaves out ``cpp/`` (and any built ``*.so``): the compiled core's build then fails,
    which must leave a working wheel with the Python path (the CI builds the real one).
    """
    reason = _can_build_without_isolation()
    if reason:
        pytest.skip(reason)
    src = tmp_path_factory.mktemp("src")
    for name in ("holoforce", *resources.DATA_FOLDERS):
        shutil.copytree(ROOT / name, src / name, ignore=SKIP)
    for name in ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(out), str(src)],
        check=True,
    )  # fmt: skip
    (wheel,) = out.glob("holoforce-*.whl")
    return wheel


def test_the_wheel_carries_every_data_file(built_wheel):
    names = set(zipfile.ZipFile(built_wheel).namelist())
    for folder in resources.DATA_FOLDERS:
        expected = {f"holoforce/_data/{folder}/{f}" for f in checkout_files(folder)}
        assert expected, folder
        assert expected <= names, sorted(expected - names)
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]
    assert "holoforce/resources.py" in names


PROBE = """
import json, sys
import holoforce
from holoforce.resources import data_dir
from holoforce.robot import Robot
from holoforce.cli.bench import benchmarks_dir
from holoforce.constraints.loader import constraint_path
from holoforce.scenario import scenario_path
print(json.dumps({
    "package": holoforce.__file__,
    "examples": str(data_dir("examples")),
    "scenario": str(scenario_path(None)),
    "constraint": str(constraint_path("paper_vertical_line")),
    "robot": str(Robot.load("paper_two_link").urdf_path),
    "benchmarks": str(benchmarks_dir()),
}))
"""


def test_the_installed_wheel_reads_its_own_data_from_another_folder(built_wheel, tmp_path):
    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site),
         str(built_wheel)],
        check=True,
    )  # fmt: skip
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(site), "MPLBACKEND": "Agg"}
    probe = subprocess.run(
        [sys.executable, "-c", PROBE], cwd=elsewhere, env=env, capture_output=True, text=True
    )
    assert probe.returncode == 0, probe.stderr
    found = json.loads(probe.stdout)
    data = site / "holoforce" / "_data"
    assert Path(found["package"]).parent == site / "holoforce"
    assert Path(found["examples"]) == data / "examples"
    assert Path(found["scenario"]) == data / "examples" / "paper_two_link.toml"
    assert Path(found["constraint"]) == data / "constraints" / "paper_vertical_line.toml"
    assert Path(found["robot"]) == data / "urdf" / "paper_two_link.urdf"
    assert Path(found["benchmarks"]) == data / "benchmarks"
    run = subprocess.run(
        [sys.executable, "-c", WITHOUT_EDITABLE + "from holoforce.cli import main; main()",
         "run", "--log-only",
         "--no-progress", "--set", "simulation.duration=0.05"],
        cwd=elsewhere, env=env, capture_output=True, text=True,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert (elsewhere / "runs" / "paper_two_link+simulation.duration=0.05" / "log.npz").is_file()
    # The copied sources have no cpp/: the core's build failed, the install did not, and the
    # run took the Python path and says why (rfc/0008-performance.md).
    assert "backend: python (the compiled core is not built" in run.stdout, run.stdout
