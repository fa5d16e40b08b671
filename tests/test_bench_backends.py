"""benchmarks/bench_backends.py's rows: what they report, not their times.

The compiled step row is the law's step timed in C++ beside its C++ floor (the Python-called
step a column), and the Panda's rows carry the issue's targets and whether this run met them;
a simulation row is the median of its runs, split into the loop and the Python around it.
"""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import pytest

from holoforce.compiled import core_module

core, reason = core_module()
pytestmark = pytest.mark.skipif(
    core is None or not hasattr(core, "floor_us"), reason=reason or "core without floor_us"
)
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))


@pytest.fixture(scope="module")
def rows():
    import bench_backends

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        found = bench_backends.step_rows(bench_backends.PANDA, "panda", 2, 1)
    return {r["name"]: r for r in found}


def test_the_compiled_step_is_timed_in_cpp_beside_its_floor(rows):
    row = rows["controller_step/panda/m=1 (compiled)"]
    assert row["timed_in"] == "C++"
    assert row["python_call_us"] > 0 and row["median_us"] > 0
    assert row["floor_us"] == rows["floor/panda/m=1 (C++)"]["median_us"]
    assert math.isclose(row["rneas"], row["median_us"] / row["rnea_us"])
    assert math.isclose(row["python_call_rneas"], row["python_call_us"] / row["rnea_us"])
    explicit = rows["controller_step/panda/m=1 (compiled, explicit Y)"]
    assert explicit["timed_in"] == "C++"
    assert math.isclose(explicit["recursive_over_explicit"],
                        row["median_us"] / explicit["median_us"])  # fmt: skip


@pytest.mark.parametrize("name", ["controller_step/panda/m=1 (compiled)",
                                  "controller_step/panda/m=1 (compiled controller)"])  # fmt: skip
def test_the_panda_step_rows_carry_their_targets(rows, name):
    row = rows[name]
    assert (row["target_ratio"], row["target_rneas"]) == (1.2, 6.0)
    assert row["met"] is (row["ratio"] <= 1.2 and row["rneas"] <= 6.0)


def test_a_simulation_row_is_the_median_of_its_runs_split_into_loop_and_python():
    import bench_backends

    row = bench_backends._simulation_row(
        bench_backends.PAPER, "paper_two_link", 0.05, "auto", bench_backends.TARGET_RTF_PAPER,
        repeat=3,
    )  # fmt: skip
    assert row["name"] == "simulation/paper_two_link/m=1 (compiled)"
    assert row["backend"] == "compiled" and row["repeat"] == 3
    assert 0.0 < row["loop_s"] < row["wall_s"] and row["python_s"] > 0.0
    assert math.isclose(row["realtime_factor"], 0.05 / row["wall_s"])
    assert row["target_rtf"] == 150.0 and row["met"] == (row["realtime_factor"] >= 150.0)
