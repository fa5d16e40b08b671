"""``holoforce sweep``: arguments, errors (exit 2), and the whole path on a stand-in runner."""

from pathlib import Path

import pytest

from holoforce.cli import main
from holoforce.exceptions import DivergenceError
from holoforce.scenario import load_scenario
from holoforce.sweep import sweep as sweep_module
from holoforce.sweep.results import read_csv
from holoforce.sweep.runner import CaseRunner


class ToyRunner(CaseRunner):
    """Stands in for the simulation: the same constructor, a closed form per case."""

    def __init__(self, scenario, *, transient=None, metrics=()):
        self.scenario = scenario
        self.transient = transient
        self.metrics = tuple(metrics)

    def validate(self, cases):
        load_scenario(self.scenario, overrides=dict(cases[0].overrides))  # the real key check

    def run(self, overrides):
        l1 = overrides["plant.link_lengths.joint2"]
        if l1 > 1.04:
            raise DivergenceError("constraint residual beyond its bound", time=0.2)
        return {"max_e_m_after": abs(l1 - 1.0), "seed": overrides["simulation.seed"]}


@pytest.fixture
def scenario(tmp_path, monkeypatch):
    monkeypatch.setattr(sweep_module, "SimulationRunner", ToyRunner)
    path = tmp_path / "s.toml"
    paper = Path(__file__).resolve().parents[1] / "examples" / "paper_two_link.toml"
    path.write_text(paper.read_text())  # a valid scenario whose aliases name plant.l1
    return path


def test_a_sweep_from_the_command_line(scenario, tmp_path, capsys):
    out = tmp_path / "sw"
    args = [
        "sweep",
        str(scenario),
        "--vary",
        "plant.l1=0.95:1.05:5",
        "--set",
        "simulation.duration=0.5",
        "--engine",
        "serial",
        "--out",
        str(out),
        "--no-progress",
    ]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "5 runs (5 now, 0 resumed): 4 finished, 1 diverged, 0 failed" in printed
    rows = read_csv(out / "results.csv")
    assert [r["plant.l1"] for r in rows] == [0.95, 0.975, 1.0, 1.025, 1.05]
    assert rows[-1]["diverged"] is True and "residual" in rows[-1]["error"]
    assert rows[0]["metric.seed"] == rows[0]["seed"]  # the case seed reached the scenario
    report = (out / "report.md").read_text()
    assert "--set plant.link_lengths.joint2=1.05" in report
    assert "--set simulation.duration=0.5" in report
    assert main([*args, "--resume"]) == 0
    assert "5 runs (0 now, 5 resumed)" in capsys.readouterr().out
    assert main([*args, "--force", "--fail-on-diverged"]) == 1


def test_an_existing_output_needs_resume_or_force(scenario, tmp_path, capsys):
    args = [
        "sweep",
        str(scenario),
        "--vary",
        "plant.l1=1.0",
        "--engine",
        "serial",
        "--out",
        str(tmp_path / "sw"),
        "--no-progress",
    ]
    assert main(args) == 0
    assert main(args) == 2
    assert "--resume" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--vary", "plant.l1"], "bad --vary"),
        (["--vary", "plant.l1=1.0", "--set", "simulation.duration"], "bad --set"),
        (["--vary", "plant.l1=1.0", "--alias", "x"], "bad --alias"),
        (["--vary", "plant.l1=1.0", "--scheduler", "tcp://127.0.0.1:1"], "--engine dask"),
        (["--vary", "plant.l1=1.0", "--engine", "serial", "--workers", "2"], "one case at a time"),
        (["--vary", "plant.l1=0.9:1.1", "--engine", "serial"], "number of points"),
        (["--vary", "plant.l2=1.0", "--engine", "serial"], "unknown key 'plant.l2'"),
    ],
)
def test_bad_arguments_exit_with_status_2_and_a_message(scenario, tmp_path, capsys, extra, message):
    code = main(["sweep", str(scenario), *extra, "--out", str(tmp_path / "o"), "--no-progress"])
    assert code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_missing_scenario(tmp_path, capsys):
    code = main(["sweep", str(tmp_path / "none.toml"), "--vary", "a=1", "--no-progress"])
    assert code == 2
    assert "scenario file not found" in capsys.readouterr().err


# --- oversized sweeps ---------------------------------------------------------------------

PAPER = str(Path(__file__).resolve().parents[1] / "examples" / "paper_two_link.toml")


def _refused_quickly(args, capsys) -> str:
    import time
    import tracemalloc

    tracemalloc.start()
    start = time.perf_counter()
    try:
        code = main(args)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert code == 2
    assert time.perf_counter() - start < 1.0
    assert peak < 50e6
    return capsys.readouterr().err


def test_a_billion_point_sweep_is_refused_at_once_with_its_size(tmp_path, capsys):
    out = tmp_path / "big"
    vary = ["--vary", "plant.l1=0.9:1.0:1000000000", "--engine", "serial", "--out", str(out)]
    err = _refused_quickly(["sweep", PAPER, *vary], capsys)
    assert "1,000,000,000 cases (sweep.max_cases = 100,000)" in err
    assert "estimated time" in err and "h" in err and "--allow-large" in err
    assert not out.exists()


def test_a_huge_number_of_samples_is_refused_at_once(tmp_path, capsys):
    out = tmp_path / "mc"
    args = ["sweep", PAPER, "--vary", "plant.l1=0.9:1.0", "--samples", "1000000000000"]
    err = _refused_quickly([*args, "--engine", "serial", "--out", str(out)], capsys)
    assert "1,000,000,000,000 cases" in err and not out.exists()


def test_a_sweep_of_few_but_long_cases_is_refused_by_its_time(tmp_path, capsys):
    args = ["sweep", PAPER, "--vary", "plant.l1=0.9:1.0:1000", "--set", "simulation.duration=100"]
    err = _refused_quickly([*args, "--engine", "serial", "--out", str(tmp_path / "l")], capsys)
    assert "1,000 cases" not in err  # within max_cases
    assert "on 1 worker(s) (sweep.max_hours = 24)" in err


def test_an_unknown_rank_by_metric_is_refused_before_any_run(tmp_path, capsys):
    paper = Path(__file__).resolve().parents[1] / "examples" / "paper_two_link.toml"
    out = tmp_path / "o"
    args = ["sweep", str(paper), "--vary", "plant.l1=0.95,1.0", "--set",
            "simulation.duration=0.02", "--out", str(out), "--no-progress"]  # fmt: skip
    assert main([*args, "--rank-by", "max_error"]) == 2
    err = capsys.readouterr().err
    assert "--rank-by" in err and "'max_error'" in err and "max_e_m_after" in err
    assert "l2_margin" in err and not out.exists()


# --- what a sweep trusts: its inputs, its workers, its exit status (#29) -------------------


class FailingRunner(ToyRunner):
    def run(self, overrides):
        raise RuntimeError("every case fails")


def test_a_sweep_in_which_every_case_fails_exits_1(scenario, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sweep_module, "SimulationRunner", FailingRunner)
    args = ["sweep", str(scenario), "--vary", "plant.l1=0.95,1.0", "--engine", "serial",
            "--out", str(tmp_path / "sw"), "--no-progress"]  # fmt: skip
    assert main(args) == 1
    captured = capsys.readouterr()
    assert "2 runs (2 now, 0 resumed): 0 finished, 0 diverged, 2 failed" in captured.out
    assert "every one of the 2 runs diverged or failed" in captured.err


def test_workers_are_capped_at_the_cores_and_the_cases_with_the_key_named():
    from holoforce.scenario.scenario import SweepDefaults
    from holoforce.sweep.sweep import check_workers

    limits = SweepDefaults()
    workers, note = check_workers(10_000, 100, limits=limits, cores=2)
    assert workers == 2
    assert "--workers 10000 capped at 2, the 2 cores of this machine" in note
    assert "--set sweep.max_workers=N" in note
    assert check_workers(64, 2, limits=limits, cores=64)[0] == 2  # no more workers than cases
    assert check_workers(None, 100, limits=limits, cores=2) == (2, "")
    assert check_workers(8, 100, limits=SweepDefaults(max_workers=8), cores=2) == (8, "")


def test_the_cli_starts_no_more_workers_than_cores(scenario, tmp_path, monkeypatch, capsys):
    from holoforce.cli import sweep as cli_sweep
    from holoforce.sweep.engines import SerialEngine

    seen = {}

    def engine(name, *, workers=None, scheduler=None):
        seen["workers"] = workers  # what the local engine would start
        return SerialEngine()

    monkeypatch.setattr(cli_sweep, "make_engine", engine)
    monkeypatch.setattr(sweep_module, "default_workers", lambda: 2)
    args = ["sweep", str(scenario), "--vary", "plant.l1=0.95:1.0:5", "--workers", "10000",
            "--out", str(tmp_path / "sw"), "--no-progress"]  # fmt: skip
    assert main(args) == 0
    assert seen["workers"] == 2
    assert "capped at 2" in capsys.readouterr().err


def test_resume_after_an_edit_of_the_factory_file_is_refused_naming_it(
    tmp_path, monkeypatch, capsys
):
    """#29 (5): the fingerprint covers the files the scenario names (URDF, constraint TOML,
    factory file), not only the scenario TOML."""
    monkeypatch.setattr(sweep_module, "SimulationRunner", ToyRunner)
    examples = Path(__file__).resolve().parents[1] / "examples"
    (tmp_path / "paper_ellipse.py").write_text((examples / "paper_ellipse.py").read_text())
    scenario = tmp_path / "ellipse.toml"
    scenario.write_text((examples / "paper_ellipse_python.toml").read_text())
    args = ["sweep", str(scenario), "--vary", "plant.link_lengths.joint2=0.95,1.0",
            "--engine", "serial", "--out", str(tmp_path / "sw"), "--no-progress"]  # fmt: skip
    assert main(args) == 0
    description = (tmp_path / "sw" / "sweep.json").read_text()
    assert str((tmp_path / "paper_ellipse.py").resolve()) in description
    assert "paper_two_link.urdf" in description
    capsys.readouterr()
    with (tmp_path / "paper_ellipse.py").open("a") as fh:
        fh.write("\n# an edit\n")
    assert main([*args, "--resume"]) == 2
    err = capsys.readouterr().err
    assert f"{(tmp_path / 'paper_ellipse.py').resolve()} was edited" in err
    assert "--force" in err
def test_a_sweep_of_the_scenarios_uncertainty_set(scenario, tmp_path, capsys):
    out = tmp_path / "set"
    args = ["sweep", str(scenario), "--set-from", "uncertainty_set", "--samples", "6"]
    args += ["--seed", "4", "--engine", "serial", "--out", str(out), "--no-progress"]
    assert main(args) == 0
    assert "6 runs (6 now, 0 resumed): 6 finished" in capsys.readouterr().out
    rows = read_csv(out / "results.csv")
    sc = load_scenario(scenario)
    points = sc.uncertainty_set.resolve(sc).points(6, 4)
    assert [r["plant.link_lengths.joint2"] for r in rows] == pytest.approx(list(points[:, 0]))
    assert main([*args, "--resume"]) == 0
    assert "6 runs (0 now, 6 resumed)" in capsys.readouterr().out


def test_set_from_and_vary_are_exclusive(scenario, tmp_path, capsys):
    args = ["sweep", str(scenario), "--set-from", "uncertainty_set", "--vary", "plant.l1=1,2"]
    assert main([*args, "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert "not both" in capsys.readouterr().err
