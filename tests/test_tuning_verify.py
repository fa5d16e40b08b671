"""verify: the set's cases run with the gains under test, worst cases and failures named."""

import math
from pathlib import Path

import numpy as np
import pytest

from holoforce.sweep import sweep as sweep_module
from holoforce.sweep.engines import SerialEngine
from holoforce.sweep.runner import CaseRunner
from holoforce.tuning.verify import compare, gain_overrides, metric_of, verify

PAPER = Path(__file__).resolve().parents[1] / "examples" / "paper_two_link.toml"


class ToyRunner(CaseRunner):
    """A closed form per case: the criterion fails where the viscous friction is above 0.2."""

    def __init__(self, scenario, *, transient=None, metrics=()):
        self.scenario = scenario

    def run(self, overrides):
        v = overrides["plant.friction.viscous"]
        k = overrides["controller.gains.K"]
        return {
            "rms_e_m": [v / k, 2 * v / k],
            "rms_lam_err": v,
            "peak_tau": 10 * k,
            "max_phi": 0.0,
            "l2_margin": 0.2 - v,
        }


def test_gain_overrides_write_numbers_and_matrices():
    over = gain_overrides({"K": np.eye(2) * 3.0, "Pm": np.diag([1.0, 2.0]), "gamma": 2})
    assert over == {
        "controller.gains.K": 3.0,
        "controller.gains.Pm": [[1.0, 0.0], [0.0, 2.0]],
        "controller.gains.gamma": 2.0,
    }


def test_metric_of_takes_the_worst_entry_of_a_vector():
    assert metric_of({"a": 1.5}, "a") == 1.5
    assert metric_of({"a.0": 1.0, "a.1": 3.0, "ab.0": 9.0}, "a") == 3.0
    assert math.isnan(metric_of({"b": 1.0}, "a"))


def test_failures_are_named_with_their_amount_and_rerun_command(tmp_path, monkeypatch):
    monkeypatch.setattr(sweep_module, "SimulationRunner", ToyRunner)
    gains = {"K": 20.0, "Pm": 5.0, "Lambda_f": 10.0, "gamma": 2.0}
    v = verify(PAPER, gains, tmp_path / "v", label="t", size=12, seed=1, engine=SerialEngine())
    visc = np.array(v.values["rms_lam_err"])
    assert v.cases == 12 and v.seed == 1
    assert len(v.failures) == int(np.sum(visc > 0.2)) > 0
    f = v.failures[0]
    assert f.params["plant.friction.viscous"] > 0.2
    assert "violated" in f.reason and f"{f.params['plant.friction.viscous'] - 0.2:.4g}" in f.reason
    assert "--set controller.gains.K=20.0" in f.command and "holoforce run" in f.command
    assert v.worst["rms_e_m"]["value"] == pytest.approx(2 * visc.max() / 20.0)
    assert v.worst["l2_margin"]["value"] == pytest.approx(0.2 - visc.max())
    assert v.worst["peak_tau"]["value"] == 200.0
    assert not v.passed


def test_compare_says_which_gains_do_no_worse(tmp_path, monkeypatch):
    monkeypatch.setattr(sweep_module, "SimulationRunner", ToyRunner)
    run = lambda k, d: verify(  # noqa: E731
        PAPER, {"K": k}, tmp_path / d, label=d, size=4, seed=0, engine=SerialEngine()
    )
    a, b = run(40.0, "a"), run(20.0, "b")
    table = {row["metric"]: row for row in compare(a, b)}
    assert table["rms_e_m"]["tuned_no_worse"] is True  # smaller errors with K = 40
    assert table["peak_tau"]["tuned_no_worse"] is False  # and a larger torque


def test_a_real_verification_of_the_paper_gains(tmp_path):
    gains = {"K": 20.0, "Pm": 5.0, "Lambda_f": 10.0, "gamma": 2.0}
    v = verify(
        PAPER,
        gains,
        tmp_path / "v",
        label="paper",
        size=2,
        seed=0,
        overrides={"simulation.duration": 0.3},
        engine=SerialEngine(),
    )
    assert v.cases == 2 and v.passed
    assert all(np.isfinite(v.values["l2_margin"])) and min(v.values["l2_margin"]) >= 0
    assert v.worst["peak_tau"]["value"] > 0
    assert "--set simulation.duration=0.3" in v.worst["peak_tau"]["command"]


def test_a_folder_of_another_tunings_sweep_is_started_over(tmp_path, monkeypatch):
    monkeypatch.setattr(sweep_module, "SimulationRunner", ToyRunner)
    run = lambda k: verify(  # noqa: E731
        PAPER, {"K": k}, tmp_path / "v", label="t", size=3, seed=0, engine=SerialEngine()
    )
    assert run(20.0).worst["peak_tau"]["value"] == 200.0
    assert run(40.0).worst["peak_tau"]["value"] == 400.0  # not the 20.0 sweep resumed
    assert run(40.0).cases == 3  # the same sweep again: resumed


def test_early_divergences_are_the_steps_not_the_bounds():
    from holoforce.tuning.verify import Failure, Verification, stiff

    def v(*ats):
        fails = [Failure(i, "diverged", "d", {}, "c", at) for i, at in enumerate(ats)]
        return Verification("t", {}, 4, 0, "", {}, fails)

    assert stiff(v(0.001, 0.002), duration=10.0)
    assert not stiff(v(0.001, 3.0), duration=10.0)  # one late: the bounds may be low
    assert not stiff(v(), duration=10.0)
    late = Verification("t", {}, 4, 0, "", {}, [Failure(0, "ok", "L2", {}, "c")])
    assert not stiff(late, duration=10.0)
