"""Sweeps of the paper example (examples/paper_two_link.toml): bounds, divergence, engines, resume.

Short runs keep these tests to seconds: 1 s of simulated time at h = 1 ms for the bounds
(transient 0.5 s), 0.2 s for the rest. The bounds are conservative, from runs measured with
this code (l1 ∈ {0.95, 1.0, 1.05}, 1 s, transient 0.5 s): max |e_m| after the transient
0.0050–0.0077 rad, max |λ̃| 0.43–0.65 N, peak |τ| 106–107 N·m (the initial spike), max |φ|
1e-12 m. The test allows 0.02 rad, 1.5 N, 150 N·m (the top of the paper's Fig. 6 axis) and
1e-9 m. The long sweep (the paper's 10 s, over l1 and the wall amplitude) is marked
``validation``.
"""

import json
import shlex
from pathlib import Path

import pytest

from holoforce.cli import main
from holoforce.sweep.engines import DaskEngine, LocalEngine, SerialEngine
from holoforce.sweep.report import rerun_command
from holoforce.sweep.results import CSV_FILE, read_csv
from holoforce.sweep.runner import SimulationRunner
from holoforce.sweep.spec import SweepSpec, parse_axis
from holoforce.sweep.sweep import build_spec, scenario_aliases, sweep_scenario

SCENARIO = Path(__file__).resolve().parents[1] / "examples" / "paper_two_link.toml"

SHORT = {"simulation.duration": 1.0, "simulation.step": 1e-3, "simulation.transient": 0.5}
TINY = {"simulation.duration": 0.2, "simulation.step": 1e-3, "simulation.transient": 0.1}

#: Bounds of the short l1 sweep (see the module docstring for the measured values).
BOUNDS = {"max_e_m_after": 0.02, "max_lam_err_after": 1.5, "peak_tau": 150.0, "max_phi": 1e-9}


def test_the_paper_scenario_has_the_aliases_the_issue_uses():
    aliases = scenario_aliases(SCENARIO)
    assert aliases["plant.l1"] == "plant.link_lengths.joint2"
    assert "wall.amplitude" in aliases


def test_a_small_sweep_over_l1_stays_within_bounds(tmp_path):
    spec = build_spec(SCENARIO, ["plant.l1=0.95:1.05:3"], fixed=SHORT)
    outcome = sweep_scenario(SCENARIO, spec, tmp_path / "sw", engine=LocalEngine(2), progress=False)
    rows = read_csv(tmp_path / "sw" / CSV_FILE)
    assert [r["plant.l1"] for r in rows] == [0.95, 1.0, 1.05]
    assert outcome.count("ok") == 3, [r["error"] for r in rows]
    for row in rows:
        for metric, bound in BOUNDS.items():
            assert 0 <= row[metric] <= bound, (row["plant.l1"], metric, row[metric])
    # The worst case's command in the report reruns it alone, to the same numbers, bit for bit.
    worst = max(rows, key=lambda r: r["max_e_m_after"])
    case = next(c for c in spec.cases() if c.index == worst["case"])
    command = rerun_command(SCENARIO, case, out=str(tmp_path / "again"))
    assert command in (tmp_path / "sw" / "report.md").read_text().replace(
        f"runs/sweep_case_{case.index}", str(tmp_path / "again")
    )
    assert main([*shlex.split(command)[1:], "--log-only", "--no-progress"]) == 0
    summary = json.loads((tmp_path / "again" / "summary.json").read_text())
    for metric in BOUNDS:
        assert summary[metric] == worst[metric], metric


def test_an_unstable_gain_set_is_flagged_diverged_not_crashed(tmp_path):
    # Γ = 10⁴ I6 (the paper's 0.5 I6 × 2·10⁴): the adaptation blows θ̂ and τ up within a step.
    # Γ = −1 is not positive definite: the controller refuses it; that run fails, the sweep goes on.
    spec = build_spec(SCENARIO, ["controller.gains.Gamma=0.5,1e4,-1.0"], fixed=TINY)
    outcome = sweep_scenario(SCENARIO, spec, tmp_path / "sw", engine=SerialEngine(), progress=False)
    rows = read_csv(tmp_path / "sw" / CSV_FILE)
    assert [r["status"] for r in rows] == ["ok", "diverged", "failed"]
    assert [r["diverged"] for r in rows] == [False, True, True]
    assert "max_torque" in rows[1]["error"] and rows[1]["diverged_at"] < 0.01
    assert "Gamma" in rows[2]["error"] and rows[2]["max_e_m_after"] is None
    assert outcome.count("diverged") == 1 and outcome.count("failed") == 1
    report = (tmp_path / "sw" / "report.md").read_text()
    assert "--set controller.gains.Gamma=10000.0" in report


def test_the_engine_and_the_worker_count_do_not_change_the_table(tmp_path):
    # Measurement noise on, so that each case's own seed matters.
    fixed = {**TINY, "plant.noise.q": 1e-4, "plant.noise.lam": 0.05}
    spec = build_spec(SCENARIO, ["plant.l1=0.95,1.05", "wall.amplitude=0.0,0.02"], fixed=fixed)
    engines = {"workers=1": LocalEngine(1), "workers=2": LocalEngine(2)}
    try:
        import dask.distributed  # noqa: F401

        engines["dask"] = DaskEngine(workers=2)
    except ImportError:
        pass
    texts = {}
    for name, engine in engines.items():
        out = tmp_path / name.replace("=", "")
        sweep_scenario(SCENARIO, spec, out, engine=engine, progress=False, report=False)
        texts[name] = (out / CSV_FILE).read_text()
    rows = read_csv(tmp_path / "workers1" / CSV_FILE)
    assert len(rows) == 4 and all(r["status"] == "ok" for r in rows), [r["error"] for r in rows]
    assert len({r["seed"] for r in rows}) == 4
    assert all(text == texts["workers=1"] for text in texts.values()), list(texts)


def test_resume_does_not_rerun_finished_simulations(tmp_path, monkeypatch):
    real = SimulationRunner.run
    calls = []

    def counting(self, overrides):
        if len(calls) == counting.stop_at:
            raise KeyboardInterrupt
        calls.append(dict(overrides))
        return real(self, overrides)

    counting.stop_at = 2
    monkeypatch.setattr(SimulationRunner, "run", counting)
    spec = build_spec(SCENARIO, ["plant.l1=0.95:1.05:3"], fixed=TINY)
    out = tmp_path / "sw"
    with pytest.raises(KeyboardInterrupt):
        sweep_scenario(SCENARIO, spec, out, engine=SerialEngine(), progress=False)
    assert len(calls) == 2 and len(read_csv(out / CSV_FILE)) == 2
    counting.stop_at = None
    outcome = sweep_scenario(
        SCENARIO, spec, out, engine=SerialEngine(), progress=False, resume=True
    )
    assert len(calls) == 3 and outcome.ran == 1 and outcome.skipped == 2
    assert calls[2]["plant.link_lengths.joint2"] == 1.05
    assert [r["status"] for r in read_csv(out / CSV_FILE)] == ["ok"] * 3


@pytest.mark.validation
def test_the_paper_uncertainty_set_stays_within_bounds(tmp_path):
    """The paper's 10 s run over l1 = 1 ± 0.05 and wall amplitudes 0–2 cm (9 runs)."""
    spec = SweepSpec(
        [parse_axis("plant.l1=0.95:1.05:3"), parse_axis("wall.amplitude=0:0.02:3")],
        aliases=scenario_aliases(SCENARIO),
    )
    outcome = sweep_scenario(SCENARIO, spec, tmp_path / "sw", engine=LocalEngine(), progress=False)
    rows = outcome.rows
    assert outcome.count("ok") == 9, [r["error"] for r in rows]
    for row in rows:
        for metric, bound in LONG_BOUNDS.items():
            assert 0 <= row[metric] <= bound, (row["plant.l1"], metric, row[metric])


#: Bounds of the 10 s sweep (transient 1 s). Measured with this code over the same 9 runs:
#: max |e_m| 0.0068–0.0188 rad (largest at l1 = 1.05, nearly independent of the amplitude),
#: max |λ̃| 0.69–1.46 N, peak |τ| 105.9–106.7 N·m, max |φ| 1.0e-12 m. The bounds allow about
#: twice that (3 N is the top of the paper's Fig. 4 axis, 150 N·m of its Fig. 6).
LONG_BOUNDS = {"max_e_m_after": 0.04, "max_lam_err_after": 3.0, "peak_tau": 150.0, "max_phi": 1e-9}
