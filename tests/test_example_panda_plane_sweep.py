"""examples/panda_plane_sweep.py --table: the worst case per option, over both grids, from the
sweeps' results (docs/force-extensions.md prints this table)."""

from __future__ import annotations

import csv
import importlib.util
import json
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parent.parent / "examples" / "panda_plane_sweep.py"


@pytest.fixture(scope="module")
def script():
    spec = importlib.util.spec_from_file_location("panda_plane_sweep", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


COLUMNS = ("rms_e_m_after", "rms_lam_err_after", "max_lam_err_after", "peak_tau", "max_phi",
           "l2_margin")


def write_results(folder: Path, rows: list[dict]) -> None:
    folder.mkdir(parents=True)
    with open(folder / "results.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def fake_sweeps(out: Path, script, scale: dict[str, float]) -> None:
    """Both grids of every option; each metric grows with the case's mass scale and offset,
    times the option's factor (so the worst case and the ratios are known)."""
    payload = json.dumps(["panda_link7", 1.0, [0.0, 0.0, 0.15]])
    for option in script.OPTIONS:
        plant = [
            {"plant.mass_scale": s, "plant.payload": payload, "status": "ok",
             **{c: scale[option] * s for c in COLUMNS}}
            for s in (1.0, 1.2)
        ]
        corners = [
            {"constraint.overrides.uncertainty.offset": o,
             "constraint.overrides.uncertainty.tilt_deg": 4.0, "status": "ok",
             **{c: scale[option] * (1.2 + o) for c in COLUMNS}}
            for o in (0.0, 0.02)
        ]
        write_results(out / f"{option}_plant", plant)
        write_results(out / f"{option}_corners", corners)


def test_the_case_both_grids_share_counts_once(script, tmp_path):
    fake_sweeps(tmp_path, script, dict.fromkeys(script.OPTIONS, 1.0))
    rows = script.cases(tmp_path, "none")
    # plant: ×1.0 and ×1.2 at (2 cm, 4°); corners: 0 and 2 cm at ×1.2, 1 kg: ×1.2, 2 cm is both
    assert len(rows) == 3
    assert (1.2, 1.0, 0.02, 4.0) in rows and (1.2, 1.0, 0.0, 4.0) in rows


def test_table_names_each_options_worst_case_and_ratio(script, tmp_path):
    fake_sweeps(tmp_path, script, {"none": 1.0, "integral": 0.5, "composite": 2.0,
                                   "normal_adaptive": 1.0})
    lines = script.table(tmp_path).splitlines()
    assert len(lines) == 2 + len(script.OPTIONS)
    composite = next(line for line in lines if line.startswith("| composite |"))
    assert "| 3: 3 / 0 / 0 |" in composite
    assert "(×1.2, 1 kg, 2 cm, 4°)" in composite  # the largest mass scale and offset
    assert "| 2.000–2.000 |" in composite
    integral = next(line for line in lines if line.startswith("| integral |"))
    assert "| 0.500–0.500 |" in integral
