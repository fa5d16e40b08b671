"""One case of a sweep: metrics, divergence and failures recorded, never raised."""

import pickle
import warnings
from pathlib import Path

import numpy as np
import pytest

from holoforce.exceptions import DivergenceError, ScenarioError
from holoforce.sweep.runner import (
    DIVERGED,
    FAILED,
    OK,
    FunctionRunner,
    SimulationRunner,
    error_text,
    flatten_metrics,
)
from holoforce.sweep.spec import Case, SweepSpec, parse_axis


def toy(overrides):
    """A picklable stand-in for a simulation: diverges for x > 2, fails for x < 0."""
    x = overrides["x"]
    if x > 2:
        raise DivergenceError(f"|q| beyond its bound at x = {x}", log=None, time=0.25 * x)
    if x < 0:
        raise ValueError("negative x")
    if x == 1:
        warnings.warn("x is one", stacklevel=1)
    noise = np.random.default_rng(overrides.get("simulation.seed", 0)).normal()
    return {"y": np.float64(x * x + 0.01 * noise), "v": np.array([x, 2 * x]), "n": np.int64(3)}


def _case(x, index=0):
    return Case(index=index, params={"x": x}, overrides={"x": x, "simulation.seed": 9}, seed=9)


def test_a_finished_case_gives_flat_plain_metrics():
    result = FunctionRunner(toy)(_case(1.5, index=4))
    assert result.index == 4 and result.status == OK and not result.diverged
    assert result.error == "" and result.diverged_at is None
    assert set(result.metrics) == {"y", "v.0", "v.1", "n"}
    assert type(result.metrics["y"]) is float and type(result.metrics["n"]) is int
    assert result.metrics["v.1"] == 3.0
    assert result.metrics["y"] == toy({"x": 1.5, "simulation.seed": 9})["y"]


def test_a_diverged_case_is_recorded_with_its_error_and_time():
    result = FunctionRunner(toy)(_case(3.0))
    assert result.status == DIVERGED and result.diverged
    assert result.error == "DivergenceError: |q| beyond its bound at x = 3.0"
    assert result.diverged_at == 0.75
    assert result.metrics == {}


def test_a_failed_case_is_recorded_not_raised():
    result = FunctionRunner(toy)(_case(-1.0))
    assert result.status == FAILED and result.diverged
    assert result.error == "ValueError: negative x"
    assert result.diverged_at is None


def test_a_case_whose_code_calls_sys_exit_is_failed_and_the_sweep_goes_on():
    """#29 (3): sys.exit() in user code stopped a sweep after its first case, exit 0."""

    def exits(overrides):
        raise SystemExit(5)

    result = FunctionRunner(exits)(_case(0.0))
    assert result.status == FAILED and result.error == "SystemExit: 5"


def test_warnings_are_kept_with_the_case():
    assert FunctionRunner(toy)(_case(1)).warnings == "x is one"
    assert FunctionRunner(toy)(_case(1.5)).warnings == ""


def test_keyboard_interrupt_is_not_swallowed():
    def interrupted(overrides):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        FunctionRunner(interrupted)(_case(0.0))


def test_flatten_metrics_nests_and_numbers():
    flat = flatten_metrics(
        {
            "a": {"b": np.float32(0.5), "c": [1, 2]},
            "s": "text",
            "m": np.eye(2),
            "z": None,
            "t": np.bool_(True),
        }
    )
    assert flat == {
        "a.b": 0.5,
        "a.c.0": 1,
        "a.c.1": 2,
        "s": "text",
        "m.0": 1.0,
        "m.1": 0.0,
        "m.2": 0.0,
        "m.3": 1.0,
        "z": None,
        "t": True,
    }
    assert type(flat["t"]) is bool and type(flat["a.c.0"]) is int
    with pytest.raises(TypeError, match="mapping"):
        flatten_metrics([1, 2])


def test_a_case_that_returns_no_mapping_is_a_failed_case():
    result = FunctionRunner(lambda overrides: 3.0)(_case(0.0))
    assert result.status == FAILED and "mapping" in result.error


def test_error_text_is_one_line():
    assert error_text(ValueError("a\n  b")) == "ValueError: a b"
    assert error_text(KeyError()) == "KeyError"


def test_bad_runner_arguments():
    with pytest.raises(TypeError):
        FunctionRunner(3)
    with pytest.raises(ScenarioError, match="cannot read scenario"):
        SimulationRunner("no/such/scenario.toml")
    scenario = _paper_scenario()
    with pytest.raises(ValueError, match="transient"):
        SimulationRunner(scenario, transient=-1.0)
    with pytest.raises(TypeError, match="metrics"):
        SimulationRunner(scenario, metrics=[3])


def _paper_scenario():
    return Path(__file__).resolve().parents[1] / "examples" / "paper_two_link.toml"


def _cases(*overrides):
    return [Case(index=i, params={}, overrides=o) for i, o in enumerate(overrides)]


def test_the_simulation_runner_rejects_an_unknown_key_before_running():
    runner = SimulationRunner(_paper_scenario())
    runner.validate(_cases({"plant.link_lengths.joint2": 1.0}))  # a valid key passes
    with pytest.raises(ScenarioError, match="no_such_key"):
        runner.validate(_cases({"simulation.no_such_key": 1.0}))
    with pytest.raises(ScenarioError, match="expected a number"):
        runner.validate(_cases({"simulation.duration": "long"}))


def test_an_unknown_key_of_a_free_table_is_caught_by_building_the_first_and_last_cases():
    runner = SimulationRunner(_paper_scenario())
    bad_gain = {"controller.gains.Kx": 1.0}
    with pytest.raises(ScenarioError, match=r"unknown key 'controller\.gains\.Kx'"):
        runner.validate(_cases(bad_gain, bad_gain))
    bad_wall = {"constraint.overrides.uncertainty.motion.amplitud": 0.01}
    with pytest.raises(ScenarioError, match="cannot start"):
        runner.validate(_cases(bad_wall))


def test_a_bad_value_in_the_first_case_only_is_left_to_that_run():
    runner = SimulationRunner(_paper_scenario())
    # l1 = 0.5 puts the initial state far from the true wall; l1 = 1.0 does not.
    runner.validate(_cases({"plant.link_lengths.joint2": 0.5}, {"plant.link_lengths.joint2": 1.0}))
    with pytest.raises(ScenarioError, match="initial state"):
        runner.validate(_cases({"plant.link_lengths.joint2": 0.5}))
    result = runner(_cases({"plant.link_lengths.joint2": 0.5})[0])
    assert result.status == FAILED and "initial state" in result.error


def _log_rows(log):
    """An extra metric (module level, so it pickles)."""
    return {"log_rows": len(log.t), "final_t": float(log.t[-1])}


def test_a_short_paper_run_gives_the_summary_without_timings():
    runner = SimulationRunner(_paper_scenario(), metrics=[_log_rows])
    short = {"simulation.duration": 0.2, "simulation.step": 1e-3, "simulation.transient": 0.1}
    result = runner(_cases(short)[0])
    assert result.status == OK, result.error
    for name in ("rms_e_m_after", "max_e_m_after", "max_lam_err_after", "peak_tau", "max_phi"):
        assert np.isfinite(result.metrics[name])
    assert result.metrics["transient"] == 0.1 and result.metrics["duration"] == pytest.approx(0.2)
    assert not set(SimulationRunner.VOLATILE) & set(result.metrics)
    assert result.metrics["log_rows"] == result.metrics["samples"]
    assert result.metrics["final_t"] == pytest.approx(0.2)
    # the paper's initial state is moved onto the wall: an info message, not a warning per case
    assert "projected" not in result.warnings


def test_a_worker_without_the_file_runs_the_scenario_from_its_text(tmp_path):
    path = tmp_path / "paper.toml"
    path.write_text(_paper_scenario().read_text())
    runner = SimulationRunner(path)
    tiny = {"simulation.duration": 0.05, "simulation.step": 1e-3, "simulation.transient": 0.0}
    here = runner(_cases(tiny)[0])
    path.unlink()  # as on a remote Dask worker, which gets the runner pickled
    there = pickle.loads(pickle.dumps(runner))(_cases(tiny)[0])
    assert here.status == there.status == OK, there.error
    assert here.metrics == there.metrics


def test_a_runner_reads_its_scenario_once_per_worker(monkeypatch):
    import holoforce.scenario as scenario_layer
    from holoforce.outputs.summary import summarize
    from holoforce.simulation import simulate

    runner = SimulationRunner(_paper_scenario())
    tiny = {"simulation.duration": 0.05, "simulation.transient": 0.0}
    cases = SweepSpec([parse_axis("plant.link_lengths.joint2=0.95:1.05:3")], seed=0,
                      fixed=tiny).cases()  # fmt: skip
    runner.validate(cases)
    assert runner.releases_gil == _compiled()  # the compiled core runs the paper's example
    loads = []
    real = scenario_layer.load_scenario
    monkeypatch.setattr(
        scenario_layer, "load_scenario", lambda *a, **k: loads.append(a) or real(*a, **k)
    )
    results = [runner(case) for case in cases]
    assert len(loads) == 1  # the file once, then each case's overrides on it
    for case, result in zip(cases, results, strict=True):  # as a run of the file would give
        fresh = summarize(simulate(_paper_scenario(), overrides=dict(case.overrides)))
        assert result.metrics["max_phi"] == fresh["max_phi"]
        assert result.metrics["rms_e_m_after"] == fresh["rms_e_m_after"]
    assert pickle.loads(pickle.dumps(runner))._scenario is None  # a worker reads its own


def _compiled() -> bool:
    from holoforce.compiled import core_module

    return core_module()[0] is not None


def test_a_simulation_runner_names_its_metrics_before_any_run():
    from holoforce.outputs.summary import SUMMARY_KEYS
    from holoforce.sweep.metrics import l2_margin
    from holoforce.sweep.runner import SimulationRunner

    paper = Path(__file__).resolve().parents[1] / "examples" / "paper_two_link.toml"
    names = SimulationRunner(paper, metrics=[l2_margin]).metric_names()
    assert "max_e_m_after" in names and "peak_tau_per_joint" in names and "l2_margin" in names
    assert "wall_time" not in names  # volatile: not in the table
    assert set(SimulationRunner.VOLATILE) <= set(SUMMARY_KEYS)


def test_a_copy_of_a_runner_reads_the_file_once_or_the_sweeps_text(tmp_path, monkeypatch):
    import holoforce.scenario as scenario_layer

    path = tmp_path / "paper.toml"
    path.write_text(_paper_scenario().read_text() + "\n# this test's own text\n")
    runner = SimulationRunner(path)
    loads = []
    real = scenario_layer.load_scenario
    monkeypatch.setattr(
        scenario_layer, "load_scenario", lambda *a, **k: loads.append(a) or real(*a, **k)
    )
    first = pickle.loads(pickle.dumps(runner))  # as a pool worker receives it
    assert first._source() is first._source()
    assert len(loads) == 1
    path.write_text(path.read_text() + "# edited since the sweep started\n")
    second = pickle.loads(pickle.dumps(runner))
    assert second._source() is not first._source()  # from the sweep's text, not the edited file
    assert len(loads) == 1
    assert second._source().to_table() == first._source().to_table()
