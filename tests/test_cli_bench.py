"""``holoforce bench``: script discovery, --only, --quick, the table and the JSON (no timing).

The real benchmark scripts are slow and their figures depend on the machine, so these tests
run the command on small fake scripts written into a temporary folder.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest

from holoforce.cli import bench as cli_bench
from holoforce.cli import build_parser, main
from holoforce.exceptions import HoloforceError

FAKE = '''
CALLS = []

def run(quick=False, only=None):
    CALLS.append(quick)
    names = ["alpha/panda/m=1", "alpha/paper_two_link/m=1"]
    return [{"name": n, "median_us": 2.0 if quick else 4.0, "floor_us": 1.0, "ratio": 4.0,
             "target_us": 3.0, "met": False} for n in names if only is None or only(n)]
'''

PLAIN = '''
def run():
    return [{"name": "beta/sim/m=1", "median_us": 5.0, "floor_us": None,
             "realtime_factor": 12.5, "met": None}]
'''


@pytest.fixture
def bench_dir(tmp_path: Path) -> Path:
    (tmp_path / "bench_alpha.py").write_text(FAKE)
    (tmp_path / "bench_beta.py").write_text(PLAIN)
    (tmp_path / "bench_all.py").write_text("raise RuntimeError('bench_all is not a benchmark')\n")
    common = Path(cli_bench.BENCHMARKS_DIR) / "common.py"
    (tmp_path / "common.py").write_text(common.read_text())
    yield tmp_path
    sys.path[:] = [p for p in sys.path if p != str(tmp_path)]


def test_the_checkout_has_benchmark_scripts_with_run():
    folder = cli_bench.benchmarks_dir()
    names = [p.name for p in cli_bench.scripts(folder)]
    assert "bench_regressor.py" in names and "bench_simulation.py" in names
    assert "bench_all.py" not in names  # it runs this command; it is not a benchmark itself


def test_a_missing_folder_is_a_clear_error(tmp_path: Path):
    with pytest.raises(HoloforceError, match="no benchmark scripts found"):
        cli_bench.benchmarks_dir(tmp_path / "nowhere")


@pytest.mark.parametrize(
    ("name", "pattern", "expected"),
    [
        ("controller_step/panda/m=1", None, True),
        ("controller_step/panda/m=1", "panda", True),
        ("controller_step/panda/m=1", "paper", False),
        ("controller_step/panda/m=1", "controller_step/*", True),
        ("controller_step/panda/m=1", "*/m=2", False),
    ],
)
def test_only_matches_globs_and_substrings(name, pattern, expected):
    assert cli_bench.matches(name, pattern) is expected


def test_bench_prints_one_table_and_writes_json(bench_dir, tmp_path, capsys):
    out = tmp_path / "out" / "bench.json"
    assert main(["bench", "--dir", str(bench_dir), "--json", str(out)]) == 0
    table = capsys.readouterr().out
    assert table.splitlines()[0].split()[:3] == ["name", "median", "µs"]
    assert "alpha/panda/m=1" in table and "beta/sim/m=1" in table
    assert "≤ 3 µs: NOT met" in table and "12.50" in table
    rows = json.loads(out.read_text())
    assert [r["name"] for r in rows] == [
        "alpha/panda/m=1",
        "alpha/paper_two_link/m=1",
        "beta/sim/m=1",
    ]
    assert rows[0]["median_us"] == 4.0 and rows[0]["floor_us"] == 1.0
    assert rows[2]["realtime_factor"] == 12.5
    assert not list(out.parent.glob("*.tmp"))  # written atomically, no leftovers


def test_quick_and_only_reach_the_scripts(bench_dir, tmp_path, capsys):
    out = tmp_path / "rows.json"
    args = ["bench", "--dir", str(bench_dir), "--quick", "--only", "panda", "--json", str(out)]
    assert main(args) == 0
    rows = json.loads(out.read_text())
    assert [r["name"] for r in rows] == ["alpha/panda/m=1"]
    assert rows[0]["median_us"] == 2.0  # run(quick=True)
    # bench_beta.py takes no `only`: skipped, since "panda" does not name it
    assert "beta" not in capsys.readouterr().out


def test_only_that_matches_nothing_is_an_error(bench_dir, capsys):
    assert main(["bench", "--dir", str(bench_dir), "--only", "nothing-like-this"]) == 2
    assert "no benchmark row matches" in capsys.readouterr().err


def test_json_replaces_non_finite_numbers_by_null(tmp_path):
    rows = [{"name": "x", "median_us": 1.0, "ratio": math.nan}]
    path = cli_bench.write_json(rows, tmp_path / "a.json")
    assert json.loads(path.read_text()) == [{"name": "x", "median_us": 1.0, "ratio": None}]


def test_the_parser_registers_bench():
    args = build_parser().parse_args(["bench", "--quick", "--only", "regressor"])
    assert args.quick and args.only == "regressor" and args.func is cli_bench.run


NOISY = '''
import logging

def run():
    for _ in range(5):
        logging.getLogger("holoforce.simulation.plant").info("initial state projected onto X")
    logging.getLogger("holoforce.simulation.plant").info("another note")
    return [{"name": "gamma/sim/m=1", "median_us": 5.0, "floor_us": 2.0, "ratio": 2.5,
             "target_us": 1.0, "met": False}]
'''


def test_each_note_is_printed_once_and_the_columns_are_explained(bench_dir, capsys):
    (bench_dir / "bench_alpha.py").unlink()
    (bench_dir / "bench_beta.py").unlink()
    (bench_dir / "bench_gamma.py").write_text(NOISY)
    assert main(["bench", "--dir", str(bench_dir)]) == 0
    out, err = capsys.readouterr()
    assert err.count("initial state projected onto X") == 1
    assert err.count("another note") == 1
    assert "4 repeats of the notes above not shown" in err
    assert "NOT met" in out
    for column in ("median µs", "floor µs", "ratio", "RTF", "target"):
        assert f"{column} —" in out, column
    assert "idle machine" in out
