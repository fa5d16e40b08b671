"""examples/mujoco_contact_sweep.py: the contact stiffness × friction sweep, a 2-case cut of it.

The full sweep (4 time constants × 3 friction coefficients, 4 s each) is rfc/0013's table; here
two time constants at μ = 0 for 0.3 s: both cases finish, the table has one row each, and the
softer contact penetrates more (max |φ| grows about as the time constant squared).
"""

import importlib.util
from pathlib import Path

import pytest

pytest.importorskip("mujoco")

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "mujoco_contact_sweep.py"


def _example():
    spec = importlib.util.spec_from_file_location("_mujoco_contact_sweep", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_two_case_sweep_runs_and_the_softer_contact_penetrates_more(tmp_path, capsys):
    out = tmp_path / "sweep"
    rows = _example().main(["--out", str(out), "--duration", "0.3", "--workers", "1",
                            "--timeconst", "0.002,0.02", "--friction", "0",
                            "--no-progress"])  # fmt: skip
    assert [r["status"] for r in rows] == ["ok", "ok"]
    by_tc = {float(r["contact.timeconst"]): r for r in rows}
    assert set(by_tc) == {0.002, 0.02}
    assert float(by_tc[0.02]["max_phi"]) > 20 * float(by_tc[0.002]["max_phi"]) > 0
    for row in rows:
        assert int(float(row["contact.lift_offs"])) == 0
        assert float(row["peak_tau"]) > 0
    assert (out / "results.csv").is_file() and (out / "report.md").is_file()
    printed = capsys.readouterr().out
    assert "2 runs" in printed and "| 0.002 | 0 |" in printed and "| 0.02 | 0 |" in printed
