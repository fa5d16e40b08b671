"""The results store: atomic tables, exact floats, the journal that makes a sweep resumable."""

import json
import math

import numpy as np
import pytest

from holoforce.exceptions import OutputExistsError
from holoforce.sweep.results import (
    CSV_FILE,
    JOURNAL_FILE,
    PARQUET_FILE,
    ResultStore,
    SweepMismatchError,
    atomic_write,
    columns_of,
    make_row,
    read_csv,
)
from holoforce.sweep.runner import CaseResult
from holoforce.sweep.spec import SweepSpec, parse_axis

DESCRIPTION = {"scenario": "s.toml", "spec": {"vary": ["x=0:1:5"]}}

#: The columns every results table starts with, for a sweep over one parameter x.
LEADING = ["case", "x", "seed", "status", "diverged", "diverged_at", "error"]


def _cases(n=5):
    return SweepSpec([parse_axis(f"x=0:1:{n}")], seed=1).cases()


def _result(case, rng):
    if case.index == 2:
        return CaseResult(case.index, "diverged", error="DivergenceError: boom", diverged_at=0.3)
    return CaseResult(
        case.index, "ok", metrics={"e": float(rng.normal()) / 3, "tau.0": 1e-17 * case.index}
    )


def _open(path, **kw):
    return ResultStore.open(path, DESCRIPTION, ["x"], interval=0.0, **kw)


def test_rows_are_sorted_by_case_and_floats_read_back_exactly(tmp_path):
    rng = np.random.default_rng(0)
    cases = _cases()
    results = {c.index: _result(c, rng) for c in cases}
    with _open(tmp_path / "sw") as store:
        for i in (3, 0, 4, 2, 1):
            store.add(cases[i], results[i])
            table = read_csv(tmp_path / "sw" / CSV_FILE)  # complete after every case
            assert [r["case"] for r in table] == sorted(store.done)
    table = read_csv(tmp_path / "sw" / CSV_FILE)
    assert [r["case"] for r in table] == [0, 1, 2, 3, 4]
    for row, case in zip(table, cases, strict=True):
        assert row["x"] == case.params["x"] and row["seed"] == case.seed
        if case.index == 2:
            assert row["status"] == "diverged" and row["diverged"] is True
            assert row["diverged_at"] == 0.3 and row["error"] == "DivergenceError: boom"
            assert row["e"] is None
        else:
            assert row["status"] == "ok" and row["diverged"] is False
            assert row["e"] == results[case.index].metrics["e"]  # bit for bit
            assert row["tau.0"] == results[case.index].metrics["tau.0"]
    header = (tmp_path / "sw" / CSV_FILE).read_text().splitlines()[0].split(",")
    assert header == [*LEADING, "e", "tau.0", "warnings"]


def test_the_table_does_not_depend_on_the_order_cases_finish(tmp_path):
    rng = np.random.default_rng(1)
    cases = _cases()
    results = [_result(c, rng) for c in cases]
    texts = []
    for k, order in enumerate([(0, 1, 2, 3, 4), (2, 4, 0, 3, 1)]):
        with _open(tmp_path / f"o{k}") as store:
            for i in order:
                store.add(cases[i], results[i])
        texts.append((tmp_path / f"o{k}" / CSV_FILE).read_text())
    assert texts[0] == texts[1]


def test_an_existing_sweep_is_not_overwritten_silently(tmp_path):
    cases = _cases()
    with _open(tmp_path / "sw") as store:
        store.add(cases[0], CaseResult(0, "ok", metrics={"e": 1.0}))
    with pytest.raises(OutputExistsError, match="--resume"):
        _open(tmp_path / "sw")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(OutputExistsError, match="files"):
        _open(tmp_path / "other")
    with _open(tmp_path / "sw", force=True) as store:
        assert store.done == set()
    assert read_csv(tmp_path / "sw" / CSV_FILE) == []
    with _open(tmp_path / "other", force=True):
        pass
    assert (tmp_path / "other" / "notes.txt").read_text() == "mine"  # force removes only ours


def test_resume_reloads_finished_cases_and_drops_a_cut_line(tmp_path):
    cases = _cases()
    with _open(tmp_path / "sw") as store:
        for i in (0, 1, 3):
            store.add(cases[i], CaseResult(i, "ok", metrics={"e": 0.1 * i}))
    journal = tmp_path / "sw" / JOURNAL_FILE
    with open(journal, "a") as f:
        f.write('{"case": 4, "x": 1.0, "st')  # a crash in the middle of a write
    with pytest.warns(UserWarning, match="dropped 1"):
        store = _open(tmp_path / "sw", resume=True)
    with store:
        assert store.done == {0, 1, 3}
        store.add(cases[4], CaseResult(4, "ok", metrics={"e": 0.4}))
    lines = journal.read_text().splitlines()
    assert [json.loads(line)["case"] for line in lines] == [0, 1, 3, 4]
    assert [r["e"] for r in read_csv(tmp_path / "sw" / CSV_FILE)] == [
        0.0,
        0.1,
        0.30000000000000004,
        0.4,
    ]


def test_resume_refuses_another_sweep(tmp_path):
    with _open(tmp_path / "sw"):
        pass
    other = {**DESCRIPTION, "spec": {"vary": ["x=0:1:6"]}}
    with pytest.raises(SweepMismatchError, match="spec"):
        ResultStore.open(tmp_path / "sw", other, ["x"], resume=True)


def test_resume_on_a_new_folder_starts_it(tmp_path):
    with _open(tmp_path / "new", resume=True) as store:
        assert store.done == set()
    assert (tmp_path / "new" / "sweep.json").exists()


def test_atomic_write_keeps_the_old_file_when_writing_fails(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("old")

    def broken(f):
        f.write("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        atomic_write(path, broken)
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv"]


def test_columns_and_rows():
    case = _cases()[1]
    row = make_row(case, CaseResult(1, "ok", metrics={"case": 5.0, "rms": 0.5}, warnings="w"))
    assert row["case"] == 1 and row["metric.case"] == 5.0 and row["warnings"] == "w"
    cols = columns_of([{"case": 0, "b": 1}, {"case": 1, "a": 2, "b": 3}], ["x"])
    assert cols == [*LEADING, "b", "a", "warnings"]


def test_non_finite_metrics_survive(tmp_path):
    cases = _cases()
    with _open(tmp_path / "sw") as store:
        store.add(cases[0], CaseResult(0, "ok", metrics={"e": math.inf, "f": math.nan}))
    row = read_csv(tmp_path / "sw" / CSV_FILE)[0]
    assert row["e"] == math.inf and math.isnan(row["f"])
    with ResultStore.open(tmp_path / "sw", DESCRIPTION, ["x"], resume=True) as store:
        assert math.isnan(store.rows()[0]["f"]) and store.rows()[0]["e"] == math.inf


def test_parquet_holds_the_same_table(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    rng = np.random.default_rng(2)
    cases = _cases()
    with _open(tmp_path / "sw") as store:
        for c in cases:
            store.add(c, _result(c, rng))
    table = pq.read_table(tmp_path / "sw" / PARQUET_FILE).to_pylist()
    csv_rows = read_csv(tmp_path / "sw" / CSV_FILE)
    assert [r["case"] for r in table] == [0, 1, 2, 3, 4]
    for a, b in zip(table, csv_rows, strict=True):
        assert a["e"] == b["e"] and a["status"] == b["status"]


def test_a_second_sweep_on_an_open_folder_is_refused_until_the_first_ends(tmp_path):
    from holoforce.sweep.results import SweepBusyError

    cases = _cases()
    first = _open(tmp_path / "sw")
    first.add(cases[0], CaseResult(0, "ok", metrics={"e": 1.0}))
    for kw in ({"resume": True}, {"force": True}, {}):
        with pytest.raises(SweepBusyError, match=r"in use by another holoforce sweep \(pid \d+"):
            _open(tmp_path / "sw", **kw)
    assert len((tmp_path / "sw" / JOURNAL_FILE).read_text().splitlines()) == 1
    first.close()
    with _open(tmp_path / "sw", resume=True) as second:
        assert second.done == {0}


def test_a_sweep_that_finished_no_case_does_not_block_the_next(tmp_path):
    with _open(tmp_path / "sw"):
        pass  # an engine that failed to start: no case finished
    with _open(tmp_path / "sw") as store:  # neither --resume nor --force needed
        assert store.done == set()


@pytest.mark.parametrize("name", [".lock", "journal.jsonl"])
def test_a_lock_or_journal_that_is_a_symlink_is_refused_and_its_target_untouched(tmp_path, name):
    """#29 (11): the sweep's .lock as a symlink led outside the folder; its target was
    truncated and overwritten."""
    from holoforce.exceptions import OutputPathError

    target = tmp_path / "precious.txt"
    target.write_text("keep me\n")
    folder = tmp_path / "sw"
    with _open(folder) as store:
        store.add(_cases()[0], CaseResult(0, "ok", metrics={"e": 1.0}))
    (folder / name).unlink()
    (folder / name).symlink_to(target)
    with pytest.raises(OutputPathError, match=f"{name}: it is a symbolic link"):
        _open(folder, resume=True)
    assert target.read_text() == "keep me\n"


def test_a_lock_that_is_a_fifo_is_refused_without_hanging(tmp_path):
    import os

    from holoforce.exceptions import OutputPathError

    folder = tmp_path / "sw"
    folder.mkdir()
    os.mkfifo(folder / ".lock")
    with pytest.raises(OutputPathError, match="not a regular file"):
        _open(folder, force=True)


def test_resume_after_an_input_file_changed_names_the_file(tmp_path):
    """#29 (5): sweep.json hashed only the scenario TOML; an edited factory file merged old
    and new results silently."""
    old = {**DESCRIPTION, "inputs_sha256": {"/x/phi.py": "aa", "/x/robot.urdf": "bb"}}
    with ResultStore.open(tmp_path / "sw", old, ["x"], interval=0.0) as store:
        store.add(_cases()[0], CaseResult(0, "ok", metrics={"e": 1.0}))
    new = {**DESCRIPTION, "inputs_sha256": {"/x/phi.py": "cc", "/x/robot.urdf": "bb"}}
    with pytest.raises(SweepMismatchError, match=r"/x/phi\.py was edited") as info:
        ResultStore.open(tmp_path / "sw", new, ["x"], interval=0.0, resume=True)
    assert "robot.urdf" not in str(info.value) and "--force" in str(info.value)


@pytest.mark.parametrize("content", ["fifo", "[" * 100_000, "not json", "[1, 2]"])
def test_a_sweep_json_that_is_no_description_is_refused_on_resume(tmp_path, content):
    import os

    folder = tmp_path / "sw"
    with _open(folder) as store:
        store.add(_cases()[0], CaseResult(0, "ok", metrics={"e": 1.0}))
    spec = folder / "sweep.json"
    spec.unlink()
    if content == "fifo":
        os.mkfifo(spec)
    else:
        spec.write_text(content)
    with pytest.raises(SweepMismatchError, match="is not a sweep description"):
        _open(folder, resume=True)
