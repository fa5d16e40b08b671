"""``holoforce run``: end to end on a short run, refusing to overwrite, overrides, the hook."""

import json
from pathlib import Path

import numpy as np
import pytest
from rogue_code import rogue_scenario

import holoforce.outputs.run
from holoforce.cli import main
from holoforce.simulation.log import Log

SHORT = ["--set", "simulation.duration=0.02", "--no-progress"]



def test_run_writes_a_valid_log_and_summary(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "--out", str(out), "--log-only", *SHORT]) == 0
    log = Log.load(out / "log.npz")
    assert log.t[-1] == pytest.approx(0.02)
    assert log.meta["scenario_name"] == "paper_two_link"
    assert log.meta["overrides"] == {"simulation.duration": 0.02}
    summary = json.loads((out / "summary.json").read_text())
    for key in ("rms_e_m", "max_e_m_after", "rms_lam_err_after", "peak_tau_per_joint",
                "theta_hat_final", "max_phi", "wall_time"):
        assert key in summary
    # and the manifest of the run's files (holoforce.outputs.manifest)
    assert sorted(p.name for p in out.iterdir()) == [".holoforce-files.json", "log.npz",
                                                     "summary.json"]  # fmt: skip
    printed = capsys.readouterr().out
    assert "paper_two_link" in printed and "force error" in printed
    assert len(printed.splitlines()) < 12


def test_an_existing_output_is_not_overwritten(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "--out", str(out), "--log-only", *SHORT]) == 0
    before = (out / "log.npz").read_bytes()
    assert main(["run", "--out", str(out), "--log-only", *SHORT]) == 2
    assert "not empty" in capsys.readouterr().err
    assert (out / "log.npz").read_bytes() == before
    args = ["run", "--out", str(out), "--log-only", "--force", "--set", "simulation.seed=3"]
    assert main([*args, *SHORT]) == 0
    assert Log.load(out / "log.npz").meta["overrides"]["simulation.seed"] == 3


def test_the_default_folder_is_runs_name_and_the_overrides(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--log-only", *SHORT]) == 0
    assert (tmp_path / "runs" / "paper_two_link+simulation.duration=0.02" / "log.npz").is_file()


def test_runs_with_overrides_get_their_own_default_folder(tmp_path, monkeypatch, capsys):
    """The README's order: ``holoforce run`` then ``... --set controller.kind=no_robust``."""
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--log-only", *SHORT]) == 0
    assert main(["run", "paper_two_link", "--set", "controller.kind=no_robust", "--log-only",
                 *SHORT]) == 0  # fmt: skip
    folder = tmp_path / "runs" / "paper_two_link+controller.kind=no_robust+simulation.duration=0.02"
    assert Log.load(folder / "log.npz").meta["scenario"]["controller"]["kind"] == "no_robust"
    assert str(folder.relative_to(tmp_path)) in capsys.readouterr().out


def test_the_default_folder_of_long_overrides_is_a_hash():
    from holoforce.outputs.run import MAX_NAME, default_out
    from holoforce.scenario import load_scenario

    overrides = {"desired.lambda": {"kind": "polynomial", "coefficients": [5.0, 0.0, 2000.0]},
                 "plant.friction.viscous": 0.3, "simulation.duration": 0.5}  # fmt: skip
    out = default_out(load_scenario("paper_two_link", overrides=overrides))
    assert out.parent.name == "runs" and out.name.startswith("paper_two_link+")
    assert len(out.name) <= MAX_NAME
    same = default_out(load_scenario("paper_two_link", overrides=dict(reversed(overrides.items()))))
    assert same == out
    short = default_out(load_scenario("paper_two_link", overrides={"simulation.seed": 3}))
    assert short.name == "paper_two_link+simulation.seed=3"
    assert default_out(load_scenario("paper_two_link")) == Path("runs/paper_two_link")


def test_version_and_verbosity(capsys, tmp_path):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0  # the core's and Pinocchio's lines: tests/test_startup.py
    assert capsys.readouterr().out.splitlines()[0] == f"holoforce {holoforce.__version__}"
    # the projected q(0) is a note (info) by default, hidden by -q
    assert main(["run", "--out", str(tmp_path / "a"), "--log-only", *SHORT]) == 0
    assert "note: initial state projected onto the true constraint" in capsys.readouterr().err
    assert main(["-q", "run", "--out", str(tmp_path / "b"), "--log-only", *SHORT]) == 0
    assert "initial state" not in capsys.readouterr().err


def test_every_scenario_writes_its_report(tmp_path, capsys):
    out = tmp_path / "ur5"
    assert main(["run", "ur5_sphere", "--out", str(out), "--no-html", "--no-plots", *SHORT]) == 0
    text = (out / "report.md").read_text()
    assert text.startswith("# ur5_sphere: run report")
    assert "## Metrics (summary.json)" in text and "guarantees" in text


def test_an_unwritable_format_is_refused_by_the_parser(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["run", "--out", str(tmp_path / "a"), "--format", "jpg", *SHORT])
    assert "invalid choice: 'jpg'" in capsys.readouterr().err


def test_bad_input_exits_with_a_message(tmp_path, capsys):
    assert main(["run", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "a")]) == 2
    assert "scenario file not found" in capsys.readouterr().err
    assert main(["run", "--out", str(tmp_path / "b"), "--set", "simulation.stepp=1", *SHORT]) == 2
    assert "unknown key 'simulation.stepp'" in capsys.readouterr().err
    assert main(["run", "--out", str(tmp_path / "c"), "--set", "oops"]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err


def test_a_diverged_run_keeps_its_partial_log(tmp_path, capsys):
    out = tmp_path / "run"
    ramp = '{kind = "polynomial", coefficients = [5.0, 0.0, 2000.0]}'
    args = ["run", "--out", str(out), "--log-only", "--no-progress",
            "--set", "simulation.duration=0.5", "--set", "simulation.max_torque=150",
            "--set", f"desired.lambda={ramp}"]  # fmt: skip
    assert main(args) == 2
    assert "diverged" in capsys.readouterr().err
    log = Log.load(out / "log.npz")
    assert 0.05 < log.t[-1] < 0.5
    assert json.loads((out / "summary.json").read_text())["diverged"]["time"] == log.t[-1]


def test_the_output_hook_is_called(tmp_path, monkeypatch):
    calls = []

    def hook(log, out_dir, **options):
        calls.append((len(log), out_dir, options))
        path = out_dir / "extra.txt"
        path.write_text("x")
        return [path]

    monkeypatch.setattr(holoforce.outputs.run, "write_run_outputs", hook)
    out = tmp_path / "run"
    assert main(["run", "--out", str(out), *SHORT]) == 0
    assert len(calls) == 1 and calls[0][1] == out
    assert calls[0][2]["plots"] is True and calls[0][2]["html"] is True
    assert (out / "extra.txt").is_file()


def test_a_users_own_constraint_runs_views_and_sweeps_from_the_command_line(
    tmp_path, monkeypatch, capsys
):
    """The python-kind example end to end: run, every output, view from the log, a sweep."""
    import shutil
    from pathlib import Path

    examples = Path(__file__).resolve().parents[1] / "examples"
    for name in ("paper_ellipse_python.toml", "paper_ellipse.py"):
        shutil.copy(examples / name, tmp_path / name)  # the factory is found beside the TOML
    monkeypatch.chdir(tmp_path / "..")  # another folder than the scenario's
    out = tmp_path / "run"
    args = ["run", str(tmp_path / "paper_ellipse_python.toml"), "--out", str(out), "--no-progress"]
    assert main([*args, "--set", "simulation.duration=0.3"]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"log.npz", "summary.json", "view.html", "tracking.png", "force.png"} <= names
    log = Log.load(out / "log.npz", trust_code=True)  # its factory is ours: trusted
    assert log.meta["scenario"]["constraint"]["kind"] == "python"
    assert Path(log.meta["scenario"]["constraint"]["factory"].split(":")[0]).is_absolute()
    # the view rebuilds the run from its log and the trusted factory, with the sampled curve
    from holoforce.outputs.rebuild import scene_from_log

    scene = scene_from_log(log)
    assert len(scene.trail) > 10  # the contact path
    state = scene.state(0.2)
    assert state.true_surface is not None and state.true_surface.kind == "curve"
    assert np.linalg.norm(state.force) == pytest.approx(abs(log.lam[-1, 0]), rel=0.5)
    again = ["view", str(out / "log.npz"), "--html", str(tmp_path / "again.html")]
    assert main(again) == 2  # a log is data: its code is not run unasked (rfc/0014)
    assert "paper_ellipse.py:ellipse" in capsys.readouterr().err
    assert main([*again, "--trust-code"]) == 0
    # a sweep varies the factory's params like any key
    sweep_out = tmp_path / "sweep"
    code = main([
        "sweep", str(tmp_path / "paper_ellipse_python.toml"), "--vary",
        "constraint.params.true_center=[0.33, 0.18],[0.30, 0.20]",
        "--set", "simulation.duration=0.1", "--engine", "serial", "--out", str(sweep_out),
        "--no-progress",
    ])  # fmt: skip
    capsys.readouterr()
    assert code == 0
    from holoforce.sweep.results import CSV_FILE, read_csv

    rows = read_csv(sweep_out / CSV_FILE)
    assert [r["status"] for r in rows] == ["ok", "ok"], [r["error"] for r in rows]


@pytest.mark.parametrize("where", ["proc", "below_a_file", "html"])
def test_an_unwritable_output_is_refused_before_the_run(tmp_path, capsys, monkeypatch, where):
    from holoforce.simulation.simulate import Simulation

    ran = []
    monkeypatch.setattr(Simulation, "run", lambda self, progress=None: ran.append(1))
    (tmp_path / "file").write_text("x")
    out = {"proc": "/proc/holoforce_run", "below_a_file": str(tmp_path / "file" / "run")}
    args = ["run", "--out", out.get(where, str(tmp_path / "ok")), *SHORT]
    if where == "html":
        args += ["--html", "/proc/holoforce_view.html"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "error: cannot write the" in err and "Traceback" not in err
    assert ran == []  # refused before the work
    assert not (tmp_path / "ok").exists()


def test_plot_and_view_refuse_an_unwritable_output(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "--out", str(out), "--log-only", *SHORT]) == 0
    log = str(out / "log.npz")
    assert main(["plot", log, "--out", "/proc/holoforce_plots"]) == 2
    assert "cannot write the plot folder /proc/holoforce_plots" in capsys.readouterr().err
    assert main(["view", log, "--html", str(out / "log.npz" / "v.html")]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err


def test_a_sweep_below_a_regular_file_is_refused(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    args = ["sweep", "paper_two_link", "--vary", "plant.l1=1.0", "--engine", "serial"]
    assert main([*args, "--out", str(tmp_path / "file" / "sw"), "--no-progress"]) == 2
    assert "cannot write the sweep folder" in capsys.readouterr().err


def test_a_file_that_is_not_a_log_is_named_without_pickle(tmp_path, capsys):
    bad = tmp_path / "log.npz"
    bad.write_bytes(b"\x80\x04not an npz at all")
    assert main(["plot", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "not a log" in err and "pickle" not in err


@pytest.mark.parametrize("name", ["/tmp/holoforce_escape", "../outside", "a/../../b", ".."])
def test_a_scenario_name_that_is_a_path_does_not_decide_the_output(tmp_path, monkeypatch,
                                                                    capsys, name):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--log-only", *SHORT, "--set", f"scenario.name={name!r}"]) == 2
    assert "scenario.name" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
    out = tmp_path / "chosen"
    args = ["run", "--log-only", *SHORT, "--set", f"scenario.name={name!r}", "--out", str(out)]
    assert main(args) == 0 and (out / "log.npz").is_file()  # with --out the name is a title


def test_an_odd_scenario_name_becomes_one_safe_folder_under_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--log-only", *SHORT, "--set", "scenario.name='.my run: 2'"]) == 0
    (folder,) = (tmp_path / "runs").iterdir()  # one folder, right below runs/
    assert folder.name.startswith("my_run__2+") and "/" not in folder.name


FLAKY = '''
import importlib.util

_spec = importlib.util.spec_from_file_location("_paper_ellipse", {example!r})
_pe = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_pe)


def flaky(robot, **params):
    """The paper's ellipse whose true phi raises after 20 ms (a user's bug)."""
    pair = _pe.ellipse(robot, **params)
    value = pair.true.value

    def failing(q, t):
        if t > 0.02:
            raise RuntimeError("sensor cable unplugged")
        return value(q, t)

    pair.true.value = failing
    return pair
'''


def test_a_python_phi_that_raises_mid_run_keeps_the_partial_log(tmp_path, capsys):
    from pathlib import Path

    examples = Path(__file__).resolve().parents[1] / "examples"
    (tmp_path / "flaky.py").write_text(FLAKY.format(example=str(examples / "paper_ellipse.py")))
    text = (examples / "paper_ellipse_python.toml").read_text()
    scenario = tmp_path / "flaky.toml"
    scenario.write_text(text.replace('"paper_ellipse.py:ellipse"', '"flaky.py:flaky"'))
    out = tmp_path / "run"
    args = ["run", str(scenario), "--out", str(out), "--log-only", "--no-progress",
            "--set", "simulation.duration=0.2"]  # fmt: skip
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "RuntimeError: sensor cable unplugged" in err and "failing() at" in err
    assert "flaky.py" in err and "partial log written" in err and "Traceback" not in err
    log = Log.load(out / "log.npz")
    assert 0.01 < log.t[-1] <= 0.021


@pytest.mark.parametrize(
    ("action", "said", "function"),
    [
        ("sys.exit(3)", "SystemExit: it called sys.exit(3)", "failing"),
        ("raise KeyboardInterrupt", "KeyboardInterrupt: it raised KeyboardInterrupt", "failing"),
        ("os.chdir('/')", "os.chdir('/') is refused while holoforce runs user code", "failing"),
        ("deep(0)", "RecursionError: maximum recursion depth", "deep"),
    ],
)
def test_user_code_that_exits_interrupts_moves_or_recurses_mid_run_is_its_failure(
    tmp_path, monkeypatch, capsys, action, said, function
):
    """#29 (3, 13): sys.exit() in a φ made run exit 0 with nothing written; os.chdir moved the
    outputs away from the checked folder. Each is that φ's failure, named, with the log kept."""
    import os

    scenario = rogue_scenario(tmp_path, action)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    args = ["run", str(scenario), "--out", "run", "--log-only", "--no-progress",
            "--set", "simulation.duration=0.2"]  # fmt: skip
    assert main(args) == 2
    err = capsys.readouterr().err
    assert said in err and f"{function}() at" in err and "rogue.py" in err, err
    assert "partial log written" in err and "Traceback" not in err
    assert os.getcwd() == str(work)
    log = Log.load(work / "run" / "log.npz")  # where it was checked, not below "/"
    assert 0.01 < log.t[-1] <= 0.021


@pytest.mark.parametrize(
    ("code", "said"),
    [
        ("sys.exit(0)", "SystemExit: it called sys.exit(0)"),
        ("os.chdir('/')", "ChdirRefusedError: os.chdir('/') is refused"),
    ],
)
def test_a_factory_file_that_exits_or_moves_at_import_is_refused_naming_it(
    tmp_path, monkeypatch, capsys, code, said
):
    import os

    scenario = rogue_scenario(tmp_path, module_code=code)
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(scenario), "--out", "run", "--log-only", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert f"importing {tmp_path / 'rogue.py'} failed: {said}" in err
    assert os.getcwd() == str(tmp_path) and not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    ("name", "duration"), [("paper_two_link", 0.3), ("panda_slot_line", 0.05)]
)
def test_the_mujoco_engine_writes_the_usual_outputs_and_the_contact_statistics(
    tmp_path, capsys, name, duration
):
    """``holoforce run NAME --set plant.engine=mujoco`` (issue #16's done-when)."""
    pytest.importorskip("mujoco")
    out = tmp_path / name
    args = ["run", name, "--set", "plant.engine=mujoco", "--set",
            f"simulation.duration={duration}", "--out", str(out), "--no-progress"]  # fmt: skip
    assert main(args) == 0
    files = {p.name for p in out.iterdir()}
    assert {"log.npz", "summary.json", "report.md", "view.html"} <= files
    assert any(f.endswith(".png") for f in files) or any(
        f.endswith(".png") for f in (p.name for p in out.rglob("*.png"))
    )
    log = Log.load(out / "log.npz")
    assert log.extra["contact"].shape == log.lam.shape
    contact = json.loads((out / "summary.json").read_text())["contact"]
    assert contact["first_contact"] is not None and contact["first_contact"] < 0.01
    for key in ("lift_offs", "impacts", "lift_off_times", "impact_times",
                "time_without_contact"):  # fmt: skip
        assert key in contact
    report = (out / "report.md").read_text()
    assert "## Contact (MuJoCo engine)" in report and "lift-offs" in report
    assert "lift-offs" in capsys.readouterr().out  # the terminal summary's contact line


def test_outputs_and_jobs_flags(tmp_path, capsys):
    out = tmp_path / "some"
    assert main(["run", "--out", str(out), "--outputs", "log,plots", "--jobs", "2", *SHORT]) == 0
    names = {p.name for p in out.iterdir()}
    assert "log.npz" in names and "tracking.png" in names
    assert not names & {"summary.json", "view.html", "report.md"}
    assert main(["run", "--out", str(tmp_path / "x"), "--outputs", "log,movie", *SHORT]) == 2
    assert "unknown output 'movie'" in capsys.readouterr().err
    for bad, message in ((["--outputs", "log", "--log-only"], "not allowed with argument"),
                         (["--jobs", "0"], "expected a number ≥ 1")):  # fmt: skip
        with pytest.raises(SystemExit):
            main(["run", "--out", str(tmp_path / "y"), *bad, *SHORT])
        assert message in capsys.readouterr().err
