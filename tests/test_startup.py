"""Start-up: what ``holoforce --version``, ``holoforce <cmd> --help`` and ``import holoforce`` load.

Each runs in a fresh interpreter, which then lists the heavy modules in ``sys.modules``; the
times are the benchmark's (benchmarks/bench_startup.py), not a test's.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

#: Never imported by start-up: the optimiser, the plots, the viewers, the other engines.
HEAVY = ("cvxpy", "matplotlib", "meshcat", "mujoco", "dask")
#: Not imported either where the command does not need them.
AVOIDABLE = ("scipy", "pinocchio", "holoforce.simulation", "holoforce.scenario")

_PROBE = """
import contextlib, io, json, sys
code = sys.argv[1]
out = io.StringIO()
with contextlib.redirect_stdout(out):
    try:
        exec(code)
    except SystemExit as exc:
        status = exc.code
    else:
        status = 0
print(json.dumps({"status": status, "stdout": out.getvalue(),
                  "modules": sorted(m.split(".")[0] if not m.startswith("holoforce.") else m
                                    for m in sys.modules)}))
"""


def probe(code: str) -> dict:
    """Run ``code`` in a fresh interpreter; its exit status, stdout and loaded modules."""
    done = subprocess.run(
        [sys.executable, "-c", _PROBE, code], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1])


def cli(*argv: str) -> dict:
    return probe(f"from holoforce.cli import main; sys.exit(main({list(argv)!r}))")


def loaded(result: dict, names) -> list[str]:
    return [name for name in names if name in result["modules"]]


@pytest.mark.parametrize(
    "argv",
    [("--version",), ("run", "--help"), ("design", "--help"), ("view", "--help"),
     ("plot", "--help"), ("bench", "--help"), ("sweep", "--help"), ("--help",)],
)  # fmt: skip
def test_version_and_help_import_nothing_heavy(argv):
    result = cli(*argv)
    assert result["status"] in (0, None)
    assert loaded(result, HEAVY) == []
    assert loaded(result, AVOIDABLE) == []


def test_version_and_run_help_import_no_numpy():
    for argv in (("--version",), ("run", "--help")):
        assert loaded(cli(*argv), ("numpy",)) == [], argv


def test_import_holoforce_is_light():
    result = probe("import holoforce")
    assert loaded(result, (*HEAVY, *AVOIDABLE, "numpy")) == []


def test_version_names_the_core_and_pinocchio():
    from importlib.metadata import version

    text = cli("--version")["stdout"]
    lines = text.splitlines()
    assert lines[0].startswith("holoforce ")
    assert lines[2] == f"Pinocchio {version('pin')}"
    assert lines[1].startswith("compiled core: ")


def test_version_says_whether_the_core_is_built():
    from holoforce.compiled import core_module

    core, _ = core_module()
    line = cli("--version")["stdout"].splitlines()[1]
    if core is None:
        assert "not built" in line or "not loadable" in line
    else:
        assert line == f"compiled core: built against Pinocchio {core.PINOCCHIO_VERSION}"


def test_a_command_imports_its_module_only():
    result = cli("run", "--help")
    assert "holoforce.cli.run" in result["modules"]
    assert "holoforce.cli.design" not in result["modules"]
    assert "usage: holoforce run" in result["stdout"]


def test_help_lists_every_command():
    from holoforce.cli import SUBCOMMANDS

    text = cli("--help")["stdout"]
    for name in SUBCOMMANDS:
        assert name in text


def test_lazy_public_names_still_import():
    result = probe(
        "import holoforce as hf\n"
        "names = [hf.Robot, hf.Configuration, hf.run, hf.simulate, hf.load_scenario,"
        " hf.Scenario, hf.Log, hf.RunResult, hf.load_constraint, hf.UncertainConstraint]\n"
        "from holoforce import Robot, run, simulate\n"
        "from holoforce.sweep import LocalEngine, sweep_scenario, SweepSpec\n"
        "print(hf.Robot.__module__)"
    )
    assert result["stdout"].strip() == "holoforce.robot.robot"
    assert "pinocchio" in result["modules"]


def test_tune_is_the_function_and_tuning_its_package():
    import inspect

    import holoforce as hf

    assert inspect.isfunction(hf.tune) and hf.tune is hf.tuning.tune
    assert inspect.ismodule(hf.tuning) and not callable(hf.tuning)


def test_unknown_lazy_names_are_attribute_errors():
    import holoforce
    import holoforce.sweep

    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        holoforce.nope  # noqa: B018
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        holoforce.sweep.nope  # noqa: B018


def test_version_says_when_the_core_was_built_against_another_pinocchio(monkeypatch):
    import holoforce.cli as cli_module

    if cli_module.core_text().startswith("compiled core: built"):
        monkeypatch.setattr(cli_module, "_pinocchio_version", lambda: "0.0.0")
        assert cli_module.core_text().endswith("(not the installed one: reinstall holoforce "
                                               "to rebuild it)")  # fmt: skip


#: What no run of the paper's example needs, whatever it writes (#27: they were 2/3 of its
#: imports): the optimiser, SymPy (the expression kind's), SciPy's statistics, splines and
#: signals (a bound's sampling, a spline reference, the report's force loop of other laws),
#: yourdfpy (a perturbed URDF already in the cache), the other engines.
RUN_UNNEEDED = ("cvxpy", "sympy", "scipy.stats", "scipy.interpolate", "scipy.signal",
                "yourdfpy", "mujoco", "dask")  # fmt: skip

_RUN = """
import json, sys
from holoforce.cli import main
status = main(["-q", "run", "--no-progress", "--jobs", sys.argv[2], "--out", sys.argv[1],
               "--set", "simulation.duration=1"])
print(json.dumps({"status": status, "modules": sorted(sys.modules)}))
"""


@pytest.mark.parametrize("jobs", [1, 2])
def test_the_papers_run_imports_only_what_it_uses(jobs, tmp_path, monkeypatch):
    """Drawn here (``--jobs 1``) or by the pool, a run imports nothing of RUN_UNNEEDED; with
    the pool the view's libraries are the workers' only (matplotlib is imported before the
    fork, once for both)."""
    from holoforce import cache
    from holoforce.scenario import load_scenario
    from holoforce.simulation.simulate import build_simulation

    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "cache"))
    build_simulation(load_scenario("paper_two_link"))  # its perturbed URDF into the cache
    done = subprocess.run([sys.executable, "-c", _RUN, str(tmp_path / "run"), str(jobs)],
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.splitlines()[-1])
    assert result["status"] == 0
    assert (tmp_path / "run" / "report.md").is_file() and (tmp_path / "run" / "view.html").is_file()
    unneeded = (*RUN_UNNEEDED, "meshcat") if jobs > 1 else RUN_UNNEEDED
    assert [name for name in unneeded if name in result["modules"]] == []
