"""``holoforce.run``: one call does what ``holoforce run`` does (the CLI is this function)."""

import numpy as np
import pytest

import holoforce as hf
from holoforce.cli import main
from holoforce.exceptions import OutputExistsError, OutputOptionError
from holoforce.outputs.run import resolve_outputs
from holoforce.outputs.settings import OUTPUTS
from holoforce.simulation.log import Log

SHORT = {"simulation.duration": 0.02}


def test_run_writes_what_the_command_writes(tmp_path):
    result = hf.run("paper_two_link", out=tmp_path / "api", overrides=SHORT, report=False,
                    html=False)  # fmt: skip
    assert isinstance(result, hf.RunResult) and result.out == tmp_path / "api"
    cli = tmp_path / "cli"
    args = ["run", "--out", str(cli), "--set", "simulation.duration=0.02", "--no-report",
            "--no-html", "--no-progress"]  # fmt: skip
    assert main(args) == 0
    assert sorted(p.name for p in result.files) == sorted(p.name for p in cli.iterdir())
    assert {p.name for p in result.files} >= {"log.npz", "summary.json", "tracking.png",
                                              "fig2_position.png"}  # fmt: skip
    np.testing.assert_array_equal(Log.load(cli / "log.npz").q, result.log.q)
    assert result.summary["samples"] == len(result.log)


def test_the_folder_is_checked_before_any_work(tmp_path, monkeypatch):
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "notes.txt").write_text("mine")
    monkeypatch.setattr("holoforce.outputs.run.build_simulation", lambda *a, **k: pytest.fail())
    with pytest.raises(OutputExistsError, match="not empty; use --force"):
        hf.run("paper_two_link", out=tmp_path / "taken", overrides=SHORT)


def test_svg_figures_and_a_scenario_object(tmp_path):
    scenario = hf.load_scenario("paper_two_link", overrides=SHORT)
    result = hf.run(scenario, out=tmp_path, force=True, format="svg", html=False, report=False,
                    paper_figures=False)  # fmt: skip
    assert {p.suffix for p in result.files} == {".npz", ".json", ".svg"}


def test_simulate_shows_a_progress_bar(capsys):
    log = hf.simulate("paper_two_link", progress=True, overrides=SHORT)
    assert len(log) > 1
    assert "0.02/0.02 s" in capsys.readouterr().err


def test_a_forced_run_removes_the_files_of_the_run_before_it_and_nothing_else(tmp_path):
    out = tmp_path / "run"
    first = hf.run("paper_two_link", out=out, overrides=SHORT, format="svg", html=False,
                   report=False)  # fmt: skip
    assert (out / "tracking.svg").is_file()
    (out / "notes.txt").write_text("mine")
    (out / "my_force.svg").write_text("<svg/>")
    (out / "sub").mkdir()
    second = hf.run("paper_two_link", out=out, overrides=SHORT, force=True, html=False,
                    report=False)  # fmt: skip
    names = {p.name for p in out.iterdir()}
    assert names == {p.name for p in second.files} | {"notes.txt", "my_force.svg", "sub"}
    assert not any(p.suffix == ".svg" for p in second.files)
    assert {p.name for p in first.files if p.suffix == ".svg"}.isdisjoint(names)


def test_a_forced_run_in_a_folder_of_an_older_version_removes_its_known_files(tmp_path):
    out = tmp_path / "old"
    first = hf.run("paper_two_link", out=out, overrides=SHORT, format="pdf", html=False,
                   report=False)  # fmt: skip
    manifest = [p for p in first.files if p.name.startswith(".")]
    assert len(manifest) == 1
    manifest[0].unlink()  # a folder written before the manifest existed
    (out / "notes.pdf").write_text("mine")
    hf.run("paper_two_link", out=out, overrides=SHORT, force=True, html=False, report=False)
    names = {p.name for p in out.iterdir()}
    assert "tracking.pdf" not in names and "fig2_position.pdf" not in names
    assert {"notes.pdf", "tracking.png", "log.npz"} <= names


# --- outputs fail before the simulation, or keep it (#29 defect 7) ------------------------


def _no_simulation(monkeypatch):
    """Make any run fail loudly: a refusal must come before the simulation."""
    from holoforce.simulation.simulate import Simulation

    def forbidden(self, progress=None):
        raise AssertionError("the run was simulated before the refusal")

    monkeypatch.setattr(Simulation, "run", forbidden)


def test_a_dangling_symlink_as_out_is_refused_before_the_run(tmp_path, monkeypatch):
    from holoforce.exceptions import OutputPathError

    _no_simulation(monkeypatch)
    (tmp_path / "out").symlink_to(tmp_path / "gone")
    with pytest.raises(OutputPathError, match=r"symbolic link to .*gone, which does not exist"):
        hf.run(overrides=SHORT, out=tmp_path / "out", outputs=False)


def test_a_300_character_name_gets_a_folder_that_fits(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = hf.run(overrides={**SHORT, "scenario.name": "n" * 300}, outputs=False)
    assert len(result.out.name) <= 80 and (result.out / "log.npz").is_file()


def test_an_out_name_too_long_for_the_file_system_is_refused_before_the_run(
    tmp_path, monkeypatch
):
    from holoforce.exceptions import OutputPathError

    _no_simulation(monkeypatch)
    with pytest.raises(OutputPathError, match="300 bytes long, more than the 255"):
        hf.run(overrides=SHORT, out=tmp_path / ("x" * 300), outputs=False)


def test_a_disk_without_room_for_the_log_is_refused_before_the_run(tmp_path, monkeypatch):
    import shutil
    from collections import namedtuple

    from holoforce.exceptions import OutputPathError

    _no_simulation(monkeypatch)
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(10**9, 10**9 - 10**6, 10**6))
    with pytest.raises(OutputPathError, match=r"not enough free disk space.*MB free"):
        hf.run(overrides=SHORT, out=tmp_path / "o", outputs=False)


@pytest.mark.parametrize("kind", ["fifo", "folder", "symlink"])
def test_a_manifest_that_is_not_a_file_is_refused_before_the_run_without_hanging(
    tmp_path, monkeypatch, kind
):
    import os

    from holoforce.exceptions import OutputPathError
    from holoforce.outputs.manifest import MANIFEST

    _no_simulation(monkeypatch)
    out = tmp_path / "o"
    out.mkdir()
    manifest = out / MANIFEST
    {"fifo": lambda: os.mkfifo(manifest), "folder": manifest.mkdir,
     "symlink": lambda: manifest.symlink_to(tmp_path / "elsewhere")}[kind]()  # fmt: skip
    with pytest.raises(OutputPathError, match="manifest"):
        hf.run(overrides=SHORT, out=out, force=True, outputs=False)


def test_a_log_that_cannot_be_written_after_the_run_is_kept_elsewhere(tmp_path, monkeypatch):
    """A full disk after the run (here: the log's write fails) loses nothing: the log goes to
    a private folder of the cache and the error says where."""
    from holoforce import cache
    from holoforce.exceptions import OutputPathError
    from holoforce.outputs import run as run_module

    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "cache"))

    def full(log, out, outputs=("log", "summary")):
        raise OutputPathError(f"cannot write {out / 'log.npz'}: No space left on device")

    monkeypatch.setattr(run_module, "write_log_and_summary", full)
    with pytest.raises(OutputPathError, match="the run's log is kept at") as info:
        hf.run(overrides=SHORT, out=tmp_path / "o", outputs=False)
    kept = str(info.value).split("the run's log is kept at ")[1].split(" ")[0]
    assert kept.startswith(str(tmp_path / "cache" / "rescued"))
    assert len(Log.load(kept).t) == 21


def test_an_output_that_fails_after_the_log_says_the_log_is_kept(tmp_path, monkeypatch):
    from holoforce.exceptions import OutputWriteError
    from holoforce.outputs import run as run_module

    def broken(*args, **kwargs):
        raise ValueError("mesh.stl is not a mesh")

    monkeypatch.setattr(run_module, "write_run_outputs", broken)
    with pytest.raises(OutputWriteError, match=r"its log is written .*log\.npz.*not a mesh"):
        hf.run(overrides=SHORT, out=tmp_path / "o", report=False)
    assert Log.load(tmp_path / "o" / "log.npz").t[-1] == pytest.approx(0.02)
def test_the_outputs_asked_for():
    assert resolve_outputs() == frozenset(OUTPUTS)
    assert resolve_outputs(False) == {"log", "summary"}
    assert resolve_outputs("log, plots") == {"log", "plots"}
    assert resolve_outputs(["summary", "view"], html=False) == {"summary"}
    assert resolve_outputs(True, plots=False, report=False) == {"log", "summary", "view"}
    with pytest.raises(OutputOptionError, match="unknown output 'plot'; expected some of"):
        resolve_outputs("log,plot")
    with pytest.raises(OutputOptionError, match="no output asked for"):
        resolve_outputs(" , ")


def test_only_the_asked_outputs_are_written(tmp_path):
    result = hf.run("paper_two_link", out=tmp_path / "a", overrides=SHORT, outputs="summary,plots")
    names = {p.name for p in result.files}
    assert "summary.json" in names and "tracking.png" in names and "fig2_position.png" in names
    assert not names & {"log.npz", "view.html", "report.md"}
    assert names | {".holoforce-files.json"} == {p.name for p in (tmp_path / "a").iterdir()}
    assert result.summary["samples"] == len(result.log)  # computed though not asked for


def test_an_unknown_output_is_refused_before_any_work(tmp_path, monkeypatch):
    monkeypatch.setattr("holoforce.outputs.run.build_simulation", lambda *a, **k: pytest.fail())
    with pytest.raises(OutputOptionError, match="'html'"):
        hf.run("paper_two_link", out=tmp_path / "b", overrides=SHORT, outputs=["log", "html"])
    assert not (tmp_path / "b").exists()


def test_the_report_alone_and_serial_drawing(tmp_path):
    report = hf.run("paper_two_link", out=tmp_path / "r", overrides=SHORT, outputs="report")
    assert [p.name for p in report.files] == ["report.md", ".holoforce-files.json"]
    serial = hf.run("paper_two_link", out=tmp_path / "s", overrides=SHORT, workers=1,
                    outputs="plots,report")  # fmt: skip
    pooled = hf.run("paper_two_link", out=tmp_path / "p", overrides=SHORT, workers=2,
                    outputs="plots,report")  # fmt: skip
    assert [p.name for p in serial.files] == [p.name for p in pooled.files]
    assert serial.files[-2].name == "report.md"  # the report is listed after the figures
    for a, b in zip(serial.files, pooled.files, strict=True):
        if a.suffix == ".png":
            assert a.read_bytes() == b.read_bytes(), a.name


@pytest.mark.parametrize("scenario", ["paper_two_link", "panda_plane"])
def test_the_report_uses_the_runs_plant_and_says_what_a_rebuilt_one_says(
    scenario, tmp_path, monkeypatch
):
    """#27: the report rebuilt the run's simulation (a second model build) for its criterion
    and force analysis; it now takes the run's, and its text is the same as from a rebuild."""
    from holoforce.outputs import rebuild
    from holoforce.outputs.hooks import write_report

    with monkeypatch.context() as patch:
        patch.setattr(rebuild, "simulation_of", lambda *a, **k: pytest.fail("rebuilt"))
        result = hf.run(scenario, out=tmp_path / "run", overrides=SHORT, outputs="log,report")
    write_report(result.log, tmp_path)  # the simulation rebuilt from the log's scenario
    assert (tmp_path / "run" / "report.md").read_text() == (tmp_path / "report.md").read_text()
