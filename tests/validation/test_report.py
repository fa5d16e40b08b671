"""holoforce.outputs.report and the report of ``holoforce run`` for the paper's example
(short runs: the content and the choices named, not the paper's claims)."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from framework_runs import paper_scenario

from holoforce.cli import main
from holoforce.outputs.claims import (
    BASELINE_KINDS,
    paper_claims,
    reconstruction_choices,
    run_baselines,
)
from holoforce.outputs.report import (
    PAPER_FIGURE_TEXT,
    REPORT_FILE,
    build_report,
    write_paper_report,
)
from holoforce.simulation import build_simulation


def short_run(overrides=None, duration=1.5):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scn = paper_scenario(
            {"simulation.duration": duration, "simulation.step": 2e-3, **(overrides or {})}
        )
        sim = build_simulation(scn)
    return sim, sim.run()


@pytest.fixture(scope="module")
def run():
    return short_run()


def choices(log) -> dict[str, str]:
    return {name: value for name, value, _ in reconstruction_choices(log)}


def test_report_shows_figures_beside_the_paper_and_the_claims(run, tmp_path):
    sim, log = run
    written = write_paper_report(log, tmp_path, simulation=sim)
    assert written == [tmp_path / REPORT_FILE]
    text = (tmp_path / REPORT_FILE).read_text()
    for fig, description in PAPER_FIGURE_TEXT.items():
        assert f"![{fig}]({fig}.png)" in text
        assert description in text
    assert "−50 … 150 N·m" in text and "−2 … 3 N" in text and "3 rad/s" in text
    for heading in ("Reconstruction choices", "Metrics", "The paper's claims", "Baselines"):
        assert f"## {heading}" in text or heading in text
    assert "L2 criterion (24) for γ = 2" in text
    assert "Not run (use `holoforce run --baselines`)" in text
    assert not list(tmp_path.glob(".*.tmp"))  # atomic write leaves no temporary file
    # table rows keep their column count: every "|" inside a cell is escaped
    for line in text.splitlines():
        if line.startswith("| ") and "---" not in line:
            assert line.replace("\\|", "").count("|") in (3, 4, 9), line


def test_default_choices_are_named(run):
    c = choices(run[1])
    assert c['printed "= 5" (item 1)'] == "ρ4 = 5 (δ not printed)"
    assert c["δ, bound on ‖ΔJ2‖ in (13)"] == "0.1"
    assert c["wall friction ϑ3, ϑ4 (item 6)"].startswith("along the wall")
    assert "0.868385" in c["initial state (item 7)"]
    assert c["initial state (item 7)"].startswith("projected")
    assert c["M*, C*, F*, A* evaluated at (item 8)"] == "measured"
    assert c["projection (item 9)"] == "pomet_praly, ε = 0.5"
    assert c["θ̂(0) (not printed)"] == "[4, 1, 1, 3, 0, 0]"
    assert c["M_i (not printed)"] == "[4.3075, 1.05, 1.05, 3.15, 0.4, 1]"
    assert c["nominal model factor κ (item 4)"] == "0.8"


def test_switched_choices_are_named():
    _, log = short_run(
        {
            "controller.options.five_reading": "delta",
            "controller.options.evaluate_at": "nominal_manifold",
            "controller.options.projection": "simplified",
            "plant.tangential_friction.direction": "normal",
            "plant.initial.project": False,
            "simulation.project_every_step": False,
        },
        duration=0.02,
    )
    c = choices(log)
    assert c['printed "= 5" (item 1)'] == "δ = 5"
    assert c["δ, bound on ‖ΔJ2‖ in (13)"] == "5"
    assert c["wall friction ϑ3, ϑ4 (item 6)"].startswith("along the normal")
    assert c["initial state (item 7)"].startswith("not projected: q(0) = [0.524, 0.913]")
    assert c["M*, C*, F*, A* evaluated at (item 8)"] == "nominal_manifold"
    assert c["projection (item 9)"].startswith("simplified")
    assert abs(log.phi[0, 0]) > 0.04  # really started 4.4 cm off the true wall


def test_claims_numbers_come_from_the_log(run):
    _, log = run
    claims = paper_claims(log)
    assert claims["motion"]["e_m0"] == pytest.approx(np.pi / 4 - 0.524, abs=1e-9)
    t = log.t
    after = t >= 1.0
    assert claims["motion"]["max_after"] == pytest.approx(np.max(np.abs(log.e_m[after])))
    lam_err = log.lam_d - log.lam
    assert claims["figures"]["lam_err_range"] == [lam_err.min(), lam_err.max()]
    k = int(np.argmax(np.abs(log.dq[:, 0])))
    assert claims["figures"]["peak_dq1"] == log.dq[k, 0]
    assert claims["constraint"]["max_phi"] == np.max(np.abs(log.phi))
    assert claims["criterion"] is None  # not given


def test_baselines_run_on_the_same_scenario_and_fill_the_table(tmp_path):
    _, log = short_run(duration=0.05)
    seen = []
    rows = run_baselines(log, progress=seen.append)
    assert seen == list(BASELINE_KINDS) and sorted(rows) == sorted(BASELINE_KINDS)
    for row in rows.values():
        assert row["duration"] == pytest.approx(0.05)
    write_paper_report(log, tmp_path, baselines=rows)
    text = (tmp_path / REPORT_FILE).read_text()
    for kind in ("paper", *BASELINE_KINDS):
        assert f"| {kind} |" in text
    saved = json.loads((tmp_path / "baselines.json").read_text())
    assert saved["no_adaptation"]["rms_e_m"] == pytest.approx(rows["no_adaptation"]["rms_e_m"])


def test_report_of_a_law_without_force_filter_has_no_criterion(tmp_path):
    _, log = short_run({"controller.kind": "computed_torque"}, duration=0.05)
    write_paper_report(log, tmp_path)
    text = (tmp_path / REPORT_FILE).read_text()
    assert "L2 criterion" not in text and "Lemma 3 does not apply" in text


def test_holoforce_run_writes_the_report_for_the_paper_example(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(
        ["run", "--out", str(out), "--no-progress", "--no-html", "--set",
         "simulation.duration=0.3", "--set", "simulation.step=0.002"]
    )  # fmt: skip
    assert code == 0
    assert (out / REPORT_FILE).is_file()
    for fig in PAPER_FIGURE_TEXT:
        assert (out / f"{fig}.png").is_file()
    assert "report.md" in capsys.readouterr().out
    code = main(
        ["run", "--out", str(out), "--force", "--no-progress", "--no-html", "--no-report",
         "--set", "simulation.duration=0.02"]
    )  # fmt: skip
    assert code == 0
    wrote = [line for line in capsys.readouterr().out.splitlines() if line.startswith("wrote")]
    assert wrote and "report.md" not in wrote[0] and "log.npz" in wrote[0]


def test_build_report_without_claims_computes_them(run):
    text = build_report(run[1])
    assert "## The paper's claims on this run" in text


def test_example_script_writes_the_run_and_its_report(tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "paper_two_link.py"
    spec = importlib.util.spec_from_file_location("paper_two_link_example", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = module.main(["--out", str(tmp_path / "api"), "--duration", "0.2",
                       "--set", "simulation.step=0.002"])  # fmt: skip
    for name in ("log.npz", "summary.json", REPORT_FILE, *(f"{f}.png" for f in PAPER_FIGURE_TEXT)):
        assert (out / name).is_file(), name
    printed = capsys.readouterr().out
    assert "L2 criterion (24), γ = 2" in printed and "report.md" in printed


def test_the_generic_report_of_a_run_with_an_extension(tmp_path):
    """write_run_report (any run): metrics with units, figures, guarantees, the force split;
    the baselines add the paper's law without the extension."""
    from holoforce.outputs.report import RUN_FIGURE_TEXT, write_run_report

    overrides = {"controller.force_extension": "integral", "simulation.transient": 0.2}
    sim, log = short_run(overrides, duration=0.6)
    rows = run_baselines(log, kinds=("no_robust",))
    assert list(rows) == ["paper (force_extension = none)", "no_robust"]
    assert rows["paper (force_extension = none)"]["rms_lam_err"] != rows["no_robust"]["rms_lam_err"]
    written = write_run_report(log, tmp_path, baselines=rows, simulation=sim)
    text = (tmp_path / REPORT_FILE).read_text()
    assert written[0] == tmp_path / REPORT_FILE
    for fig in RUN_FIGURE_TEXT:
        assert f"![{fig}]({fig}.png)" in text
    assert "force extension `integral`" in text and "| peak \\|τ_i\\| (`peak_tau`) |" in text
    assert "force integral bounded by its anti-windup" in text
    assert "## Where the force error comes from" in text and "static gain 0" in text
    assert "paper (force_extension = none)" in text


def test_a_run_no_longer_than_its_transient_has_no_after_numbers():
    _, log = short_run({"simulation.transient": 0.1}, duration=0.1)  # one sample at t ≥ 0.1
    claims = paper_claims(log)
    assert claims["motion"]["max_after"] is None and claims["motion"]["rms_after"] is None
    assert claims["force"]["max_after"] is None and claims["force"]["rms_after"] is None
    assert claims["constraint"]["max_phi_after"] is None
    assert claims["figures"]["tau_range_after"] is None
    assert claims["figures"]["lam_err_range_after"] is None
    assert "n/a" in build_report(log, claims=claims)
