"""The Log: arrays, npz round trip written atomically, and clear errors for bad files."""

import json
import zipfile

import numpy as np
import pytest

from holoforce.exceptions import LogError
from holoforce.scenario.simulation import SimulationSpec
from holoforce.simulation.log import REQUIRED, Log, LogRecorder
from holoforce.simulation.records import RECORDS_FORMAT, RunRecords


def make_log(N=50, n=2, m=1, r=6, extra=True):
    rng = np.random.default_rng(0)
    widths = {
        "q": n, "dq": n, "lam": m, "lam_d": m, "q1d": n - m, "dq1d": n - m, "tau": n,
        "theta_hat": r, "e_m": n - m, "s": n - m, "e_f": m, "phi": m,
    }  # fmt: skip
    arrays = {k: rng.normal(size=(N, w)) for k, w in widths.items()}
    extras = {"v_a": rng.normal(size=(N, n - m))} if extra else {}
    meta = {"scenario_name": "test", "partition": {"q1": [0], "q2": [1]}, "wall_time": 0.5}
    return Log(t=np.linspace(0, 1, N), **arrays, extra=extras, meta=meta)


def test_round_trip(tmp_path):
    log = make_log()
    path = log.save(tmp_path / "run" / "log.npz")
    back = Log.load(path)
    for name in log.names:
        np.testing.assert_array_equal(back[name], log[name])
    assert back.meta == log.meta
    assert back.names == [*REQUIRED, "v_a"]
    assert sorted(p.name for p in path.parent.iterdir()) == ["log.npz"]  # no temp file left


def test_a_log_without_records_still_loads_and_another_format_is_refused(tmp_path):
    log = make_log()  # as a log written before meta["records"]: readable, no records
    back = Log.load(log.save(tmp_path / "old.npz"))
    assert back.records == RunRecords()
    assert back.records.theta_bounds is None and back.records.name == ""
    log.meta["records"] = {"format": RECORDS_FORMAT + 1, "name": "future"}
    path = log.save(tmp_path / "future.npz")
    with pytest.raises(LogError, match=rf"future\.npz: the log's records have format "
                                       rf"{RECORDS_FORMAT + 1}"):  # fmt: skip
        Log.load(path)


def test_records_are_typed_and_round_trip(tmp_path):
    log = make_log()
    records = RunRecords(name="test", run=SimulationSpec(max_residual=0.05),
                         parameter_names=("a", "b"))  # fmt: skip
    log.meta["records"] = records.to_table()
    back = Log.load(log.save(tmp_path / "log.npz"))
    assert back.records == records and back.records.max_residual == 0.05
    log.meta["records"] = {**records.to_table(), "run": {"step": -1.0}}
    with pytest.raises(LogError, match=r"records cannot be read back.*simulation\.step"):
        log.records  # noqa: B018


def test_save_replaces_atomically(tmp_path, monkeypatch):
    path = tmp_path / "log.npz"
    make_log(N=10).save(path)

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", boom)
    with pytest.raises(OSError, match="disk full"):
        make_log(N=20).save(path)
    monkeypatch.undo()
    assert len(Log.load(path)) == 10  # the old file is intact
    assert [p.name for p in tmp_path.iterdir()] == ["log.npz"]


def test_empty_estimates_keep_their_width(tmp_path):
    log = make_log(r=0)
    assert log.theta_hat.shape == (50, 0)
    assert Log.load(log.save(tmp_path / "a.npz")).theta_hat.shape == (50, 0)


def test_missing_file(tmp_path):
    with pytest.raises(LogError, match="not found"):
        Log.load(tmp_path / "nope.npz")


def test_truncated_file(tmp_path):
    path = make_log().save(tmp_path / "log.npz")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(LogError, match="truncated or corrupt"):
        Log.load(path)


def _rewrite(path, drop=(), replace=None):
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files if k not in drop}
    arrays.update(replace or {})
    np.savez(path, **arrays)


def test_missing_array(tmp_path):
    path = make_log().save(tmp_path / "log.npz")
    _rewrite(path, drop=("phi",))
    with pytest.raises(LogError, match=r"missing arrays \['phi'\]"):
        Log.load(path)


def test_inconsistent_lengths(tmp_path):
    path = make_log().save(tmp_path / "log.npz")
    _rewrite(path, replace={"tau": np.zeros((49, 2))})
    with pytest.raises(LogError, match="'tau' has shape \\(49, 2\\), expected 50 rows"):
        Log.load(path)


def test_bad_meta(tmp_path):
    path = make_log().save(tmp_path / "log.npz")
    _rewrite(path, replace={"meta_json": np.array("{not json")})
    with pytest.raises(LogError, match="meta is not valid JSON"):
        Log.load(path)
    good = make_log()
    with pytest.raises(LogError, match="not JSON-serialisable"):
        Log(**{k: getattr(good, k) for k in REQUIRED}, meta={"x": object()})


def test_unknown_array_name():
    with pytest.raises(LogError, match="no array 'v_b'"):
        make_log()["v_b"]


def test_not_a_zip_file(tmp_path):
    path = tmp_path / "log.npz"
    path.write_text("hello")
    with pytest.raises(LogError):
        Log.load(path)
    assert not zipfile.is_zipfile(path)


def test_truncated_view_and_lam_error():
    log = make_log()
    part = log.truncated(10)
    assert len(part) == 10
    assert part["v_a"].shape == (10, 1)
    np.testing.assert_array_equal(part.q, log.q[:10])
    np.testing.assert_array_equal(log.lam_error, log.lam_d - log.lam)


def test_recorder_grows_and_checks_rows():
    rec = LogRecorder(capacity=2)
    for k in range(5):
        rec.append({"t": k * 0.1, "x": np.array([k, -k]), "e": np.zeros(0)})
    data = rec.arrays()
    np.testing.assert_array_equal(data["x"][:, 0], np.arange(5))
    assert data["e"].shape == (5, 0)
    with pytest.raises(LogError, match="changed shape"):
        rec.append({"t": 1.0, "x": np.zeros(3), "e": np.zeros(0)})
    rec2 = LogRecorder()
    rec2.append({"t": 0.0, "x": np.zeros(2)})
    with pytest.raises(LogError, match="new signal 'y'"):
        rec2.append({"t": 0.1, "x": np.zeros(2), "y": np.zeros(1)})


def test_meta_is_json(tmp_path):
    path = make_log().save(tmp_path / "log.npz")
    with np.load(path) as data:
        assert json.loads(str(data["meta_json"]))["scenario_name"] == "test"


def test_columns_are_named_by_the_joints_and_parameters_of_the_meta():
    log = make_log()
    log.meta.update({"joint_names": ["shoulder", "elbow"],
                     "robot": {"parameter_names": [f"theta{i}" for i in range(1, 7)]}})  # fmt: skip
    cols = log.columns()
    assert list(cols)[:5] == ["t", "q[shoulder]", "q[elbow]", "dq[shoulder]", "dq[elbow]"]
    np.testing.assert_array_equal(cols["tau[elbow]"], log.tau[:, 1])
    np.testing.assert_array_equal(cols["theta_hat[theta6]"], log.theta_hat[:, 5])
    np.testing.assert_array_equal(cols["lam[0]"], log.lam[:, 0])
    np.testing.assert_array_equal(cols["v_a[0]"], log.extra["v_a"][:, 0])
    assert len(cols) == 1 + sum(log[name].shape[1] for name in log.names[1:])


def test_to_csv_round_trips_every_column(tmp_path):
    import csv

    log = make_log()
    path = log.to_csv(tmp_path / "run.csv")
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == list(log.columns())
    data = np.array(rows[1:], dtype=float)
    np.testing.assert_array_equal(data, np.column_stack(list(log.columns().values())))
    assert [p.name for p in tmp_path.iterdir()] == ["run.csv"]


def test_to_dataframe_names_pandas_when_it_is_missing(monkeypatch):
    monkeypatch.setitem(__import__("sys").modules, "pandas", None)
    with pytest.raises(LogError, match=r"needs pandas.*pip install pandas.*to_csv"):
        make_log().to_dataframe()


def test_to_dataframe():
    pandas = pytest.importorskip("pandas")
    log = make_log()
    frame = log.to_dataframe()
    assert isinstance(frame, pandas.DataFrame) and frame.index.name == "t"
    np.testing.assert_array_equal(frame["q[1]"].to_numpy(), log.q[:, 1])


def test_plot_returns_the_named_figures():
    from matplotlib.figure import Figure

    log = make_log()
    figures = log.plot()
    assert list(figures) == ["tracking", "force", "estimates", "torques", "residual"]
    assert all(isinstance(f, Figure) for f in figures.values())
    fig = log.plot("fig2_position")
    np.testing.assert_array_equal(fig.axes[0].lines[0].get_ydata(), log.q[:, 0])
    with pytest.raises(LogError, match="unknown figure 'nope'; expected one of tracking"):
        log.plot("nope")


# --- a log is data: read within bounds (#29 defect 10) ----------------------------------


def _forged_header(path, name, shape):
    """Replace the member ``name`` of an npz by an .npy header declaring ``shape`` floats
    (and no data): what a hand-made file can claim."""
    import io

    buffer = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buffer, {"descr": "<f8", "fortran_order": False, "shape": shape}
    )
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files if k != name}
    np.savez(path, **arrays)
    with zipfile.ZipFile(path, "a") as archive:
        archive.writestr(f"{name}.npy", buffer.getvalue())


def test_a_header_declaring_ten_trillion_floats_is_refused_before_reading(tmp_path):
    path = make_log().save(tmp_path / "log.npz")
    _forged_header(path, "tau", (10**13,))
    with pytest.raises(LogError, match=r"array 'tau' declares 8e\+07 MB.*max_mb"):
        Log.load(path)


def test_a_zip_bomb_is_refused_by_its_declared_size(tmp_path):
    path = make_log().save(tmp_path / "log.npz")
    with zipfile.ZipFile(path, "a", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("extra.bomb.npy", b"\0" * 30_000_000)  # 30 MB of zeros, ~30 kB
    assert path.stat().st_size < 1_000_000
    with pytest.raises(LogError, match=r"extra\.bomb.*declares 30 MB.*more than the 10 MB"):
        Log.load(path, max_mb=10)


def test_deeply_nested_meta_is_refused_not_a_recursion_error(tmp_path):
    path = make_log().save(tmp_path / "log.npz")
    _rewrite(path, replace={"meta_json": np.array('{"a": ' + "[" * 100_000 + "]" * 100_000 + "}")})
    with pytest.raises(LogError, match="meta is nested 100001 levels deep"):
        Log.load(path)


def test_a_huge_meta_is_refused(tmp_path):
    log = make_log()
    log.meta["description"] = "x" * 11_000_000
    path = log.save(tmp_path / "log.npz")
    with pytest.raises(LogError, match=r"meta declares .* MB, more than the 10 MB.*max_meta_mb"):
        Log.load(path)


def test_a_pickled_array_is_refused(tmp_path):
    path = make_log().save(tmp_path / "log.npz")
    _rewrite(path, replace={"extra.obj": np.array([{"a": 1}] * 50, dtype=object)})
    with pytest.raises(LogError, match="dtype object, not a number"):
        Log.load(path)


def test_a_loaded_log_does_not_trust_code_and_a_made_one_does(tmp_path):
    log = make_log()
    assert log.trust_code and log.truncated(5).trust_code
    back = Log.load(log.save(tmp_path / "log.npz"))
    assert not back.trust_code and not back.truncated(5).trust_code
    assert Log.load(tmp_path / "log.npz", trust_code=True).trust_code
