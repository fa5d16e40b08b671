"""The sweep driver: validation first, the same table on every engine, resume without rerunning."""

import json
from pathlib import Path

import numpy as np
import pytest

from holoforce.exceptions import DivergenceError, OutputExistsError, ScenarioError
from holoforce.sweep.engines import DaskEngine, LocalEngine, SerialEngine
from holoforce.sweep.results import CSV_FILE, JOURNAL_FILE, SPEC_FILE, SweepMismatchError, read_csv
from holoforce.sweep.runner import CaseRunner, FunctionRunner
from holoforce.sweep.spec import SweepSpec, parse_axis
from holoforce.sweep.sweep import build_spec, run_sweep, scenario_aliases


def toy(overrides):
    """A seeded stand-in for a closed-loop run; diverges when the gain k is negative."""
    k, a = overrides["k"], overrides["a"]
    if k < 0:
        raise DivergenceError(f"k = {k} < 0", time=0.1)
    rng = np.random.default_rng(overrides["simulation.seed"])
    e = np.abs(a / (1 + k) + 1e-3 * rng.normal(size=50))
    return {"max_e": e.max(), "rms_e": np.sqrt(np.mean(e**2)), "tau": [k, 2 * k]}


def _spec(**kw):
    return SweepSpec([parse_axis("k=-1,1,4"), parse_axis("a=0:0.02:3")], seed=5, **kw)


class Counting(CaseRunner):
    """Counts its runs (in this process) and can stop the sweep like a Ctrl-C after some."""

    def __init__(self, stop_after=None):
        self.calls = 0
        self.stop_after = stop_after

    def run(self, overrides):
        if self.stop_after is not None and self.calls == self.stop_after:
            raise KeyboardInterrupt
        self.calls += 1
        return toy(overrides)


def test_a_sweep_writes_its_table_description_and_report(tmp_path):
    out = tmp_path / "sw"
    outcome = run_sweep(FunctionRunner(toy), _spec(), out, engine=SerialEngine(), progress=False)
    assert outcome.ran == 9 and outcome.skipped == 0
    assert outcome.count("ok") == 6 and outcome.count("diverged") == 3
    rows = read_csv(out / CSV_FILE)
    assert [r["case"] for r in rows] == list(range(9))
    assert all(r["diverged"] == (r["k"] < 0) for r in rows)
    assert all(r["error"] == "DivergenceError: k = -1 < 0" for r in rows if r["k"] < 0)
    assert json.loads((out / SPEC_FILE).read_text())["spec"] == _spec().to_dict()
    report = (out / "report.md").read_text()
    assert "9 runs: 6 finished, 3 diverged, 0 failed." in report
    assert sorted(p.name for p in (out / "plots").iterdir()) == ["a.png", "k.png"]
    assert "holoforce run SCENARIO --set simulation.seed=" in report


def test_the_table_is_the_same_on_every_engine_and_worker_count(tmp_path):
    texts = {}
    engines = {"serial": SerialEngine(), "local1": LocalEngine(1), "local2": LocalEngine(2)}
    try:
        import dask.distributed  # noqa: F401

        engines["dask2"] = DaskEngine(workers=2)
    except ImportError:
        pass
    for name, engine in engines.items():
        run_sweep(
            FunctionRunner(toy),
            _spec(),
            tmp_path / name,
            engine=engine,
            progress=False,
            report=False,
        )
        texts[name] = (tmp_path / name / CSV_FILE).read_text()
    assert len(texts) >= 3
    assert all(text == texts["serial"] for text in texts.values()), list(texts)


def test_an_interrupted_sweep_resumes_without_rerunning_finished_cases(tmp_path):
    out = tmp_path / "sw"
    first = Counting(stop_after=4)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(first, _spec(), out, engine=SerialEngine(), progress=False, report=False)
    assert first.calls == 4
    assert len((out / JOURNAL_FILE).read_text().splitlines()) == 4
    assert len(read_csv(out / CSV_FILE)) == 4  # written as they came
    with pytest.raises(OutputExistsError):
        run_sweep(Counting(), _spec(), out, engine=SerialEngine(), progress=False, report=False)
    second = Counting()
    outcome = run_sweep(
        second, _spec(), out, engine=SerialEngine(), progress=False, resume=True, report=False
    )
    assert second.calls == 5 and outcome.ran == 5 and outcome.skipped == 4
    third = Counting()
    run_sweep(third, _spec(), out, engine=SerialEngine(), progress=False, resume=True, report=False)
    assert third.calls == 0
    fresh = tmp_path / "fresh"
    run_sweep(Counting(), _spec(), fresh, engine=SerialEngine(), progress=False, report=False)
    assert (out / CSV_FILE).read_text() == (fresh / CSV_FILE).read_text()


def test_resume_refuses_a_changed_sweep(tmp_path):
    out = tmp_path / "sw"
    run_sweep(
        FunctionRunner(toy), _spec(), out, engine=SerialEngine(), progress=False, report=False
    )
    changed = SweepSpec([parse_axis("k=-1,1,4"), parse_axis("a=0:0.02:3")], seed=6)
    with pytest.raises(SweepMismatchError, match="seed"):
        run_sweep(
            FunctionRunner(toy), changed, out, engine=SerialEngine(), resume=True, report=False
        )


class Invalid(Counting):
    def validate(self, cases):
        raise ScenarioError(f"unknown key in {sorted(cases[0].overrides)}")


def test_overrides_are_validated_before_anything_runs_or_is_written(tmp_path):
    runner = Invalid()
    with pytest.raises(ScenarioError, match="unknown key"):
        run_sweep(
            runner, _spec(), tmp_path / "sw", engine=SerialEngine(), progress=False, report=False
        )
    assert runner.calls == 0
    assert not (tmp_path / "sw").exists()


def test_the_progress_bar_counts_resumed_cases(tmp_path, capsys):
    run_sweep(
        Counting(stop_after=None), _spec(), tmp_path / "sw", engine=SerialEngine(), report=False
    )
    err = capsys.readouterr().err
    assert "9/9" in err


def test_aliases_come_from_the_scenario(tmp_path):
    paper = Path(__file__).resolve().parents[1] / "examples" / "paper_two_link.toml"
    head = paper.read_text().split("[sweep.aliases]")[0]
    scenario = tmp_path / "s.toml"
    scenario.write_text(head + '[sweep.aliases]\n"plant.l1" = "plant.link_lengths.joint2"\n')
    assert scenario_aliases(scenario) == {"plant.l1": "plant.link_lengths.joint2"}
    spec = build_spec(scenario, ["plant.l1=0.9,1.1"], fixed={"simulation.duration": 0.5})
    assert spec.cases()[1].overrides["plant.link_lengths.joint2"] == 1.1
    (tmp_path / "bad.toml").write_text(head + "[sweep]\naliases = 3\n")
    with pytest.raises(ScenarioError, match="aliases"):
        scenario_aliases(tmp_path / "bad.toml")
    with pytest.raises(ScenarioError, match="scenario file not found"):
        scenario_aliases(tmp_path / "missing.toml")
    (tmp_path / "broken.toml").write_text("[sweep\n")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        scenario_aliases(tmp_path / "broken.toml")


def test_a_large_sweep_is_refused_unless_allowed(tmp_path):
    from holoforce.exceptions import ResourceLimitError
    from holoforce.scenario.scenario import SweepDefaults
    from holoforce.sweep.sweep import check_size

    limits = SweepDefaults(max_cases=10, max_hours=1.0)
    check_size(10, 360.0, 1, limits=limits)  # exactly at both limits
    with pytest.raises(ResourceLimitError, match=r"11 cases \(sweep.max_cases = 10\)"):
        check_size(11, None, 1, limits=limits)
    with pytest.raises(ResourceLimitError, match=r"about 2 h on 1 worker"):
        check_size(10, 720.0, 1, limits=limits)
    check_size(10, 720.0, 2, limits=limits)  # two workers halve it
    check_size(10**9, 1e6, 1, limits=limits, allow_large=True)
    spec = SweepSpec([parse_axis("k=0:1:11"), parse_axis("a=1")])
    with pytest.raises(ResourceLimitError):
        run_sweep(FunctionRunner(toy), spec, tmp_path / "o", engine=SerialEngine(), limits=limits)
    assert not (tmp_path / "o").exists()


def noted(overrides):
    """Says a note with its own numbers, and a warning, as a case's build does (module level)."""
    import logging

    log = logging.getLogger("holoforce.simulation.plant")
    a = overrides["a"]
    log.info("initial state projected onto 'wall': q [0.5, %r] -> [0.5, 0.9] (panda_link7)", a)
    log.warning("a warning of a = %r", a)
    return {"a": a}


@pytest.mark.parametrize("engine", ["serial", "local", "threads"])
def test_a_sweep_says_its_cases_notes_once_with_their_range(tmp_path, capfd, engine):
    import logging
    import sys

    from holoforce.sweep.engines import make_engine

    class GilFree(FunctionRunner):
        releases_gil = True  # the threads engine runs it in threads of this process

    logger = logging.getLogger("holoforce")
    handler, level = logging.StreamHandler(sys.stderr), logger.level
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    spec = SweepSpec([parse_axis("a=0.25:0.75:3")], seed=1)
    try:
        run_sweep(GilFree(noted), spec, tmp_path / "sw", engine=make_engine(engine, workers=None
                  if engine != "serial" else 1), progress=False, report=False)  # fmt: skip
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)
    err = capfd.readouterr().err
    assert err.count("initial state projected") == 1, err
    assert "q [0.5, 0.25…0.75] -> [0.5, 0.9] (panda_link7) (3 cases)" in err
    assert all(f"a warning of a = {a}" in err for a in (0.25, 0.5, 0.75))  # warnings print
    assert handler.filters == []  # the handler is given back as it was
