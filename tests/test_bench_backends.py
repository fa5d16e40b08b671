"""benchmarks/bench_backends.py: the simulation rows' split and targets (no timing asserted)."""

import math
import sys
from pathlib import Path

import pytest

from holoforce.compiled import core_module

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import bench_backends

core, REASON = core_module()


@pytest.mark.skipif(core is None, reason=f"compiled core unavailable: {REASON}")
def test_a_simulation_row_is_the_median_of_its_runs_split_into_loop_and_python():
    row = bench_backends._simulation_row(
        bench_backends.PAPER, "paper_two_link", 0.05, "auto", bench_backends.TARGET_RTF_PAPER,
        repeat=3,
    )  # fmt: skip
    assert row["name"] == "simulation/paper_two_link/m=1 (compiled)"
    assert row["backend"] == "compiled" and row["repeat"] == 3
    assert 0.0 < row["loop_s"] < row["wall_s"] and row["python_s"] > 0.0
    assert math.isclose(row["realtime_factor"], 0.05 / row["wall_s"])
    assert row["target_rtf"] == 150.0 and row["met"] == (row["realtime_factor"] >= 150.0)

