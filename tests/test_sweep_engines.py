"""Engines: the same results from this process, a pool of 1 or 2 workers, and Dask."""

import os
import sys
from pathlib import Path

import numpy as np
import pytest
from processes import gone

from holoforce.exceptions import SimulationError
from holoforce.sweep.engines import (
    DaskEngine,
    EngineError,
    LocalEngine,
    SerialEngine,
    ThreadEngine,
    default_workers,
    import_distributed,
    make_engine,
)
from holoforce.sweep.runner import FunctionRunner
from holoforce.sweep.spec import SweepSpec, parse_axis


def toy(overrides):
    """Seeded noise on a smooth function of x; diverges above 0.8 (picklable, module level)."""
    from holoforce.exceptions import DivergenceError

    x = overrides["x"]
    if x > 0.8:
        raise DivergenceError("too large", time=x)
    rng = np.random.default_rng(overrides["simulation.seed"])
    return {"y": np.sin(x) + 1e-3 * rng.normal(), "pid": os.getpid()}


def _cases(n=6):
    return SweepSpec([parse_axis(f"x=0:1:{n}")], seed=3).cases()


def _table(engine, cases):
    with engine:
        pairs = list(engine.imap_unordered(FunctionRunner(toy), cases))
    assert sorted(c.index for c, _ in pairs) == [c.index for c in cases]
    assert all(c.index == r.index for c, r in pairs)
    rows = sorted((r.index, r.status, r.error, r.diverged_at, r.metrics.get("y")) for _, r in pairs)
    pids = {r.metrics.get("pid") for _, r in pairs} - {None}
    return rows, pids


def test_pools_of_one_and_two_workers_give_the_serial_results():
    cases = _cases()
    serial, serial_pids = _table(SerialEngine(), cases)
    one, one_pids = _table(LocalEngine(1), cases)
    two, two_pids = _table(LocalEngine(2), cases)
    assert one == serial and two == serial
    assert serial_pids == {os.getpid()}
    assert len(one_pids) == 1 and os.getpid() not in one_pids
    assert os.getpid() not in two_pids
    assert [row[1] for row in serial].count("diverged") == 1  # x = 1.0 only


class GilFree(FunctionRunner):
    """A toy runner that says its cases release the GIL (as a compiled SimulationRunner)."""

    releases_gil = True


def noisy(overrides):
    """Warns with its own x, twice, around a pause in which other threads' cases run."""
    import time
    import warnings

    x = overrides["x"]
    warnings.warn(f"case x={x}", UserWarning, stacklevel=1)
    time.sleep(0.01)
    warnings.warn(f"case x={x}", UserWarning, stacklevel=1)
    return {"y": x, "thread": __import__("threading").get_ident()}


def test_threads_give_the_serial_results_in_this_process():
    cases = _cases()
    serial, _ = _table(SerialEngine(), cases)
    with ThreadEngine(2) as engine:
        pairs = list(engine.imap_unordered(GilFree(toy), cases))
    rows = sorted((r.index, r.status, r.error, r.diverged_at, r.metrics.get("y")) for _, r in pairs)
    assert rows == serial
    assert {r.metrics.get("pid") for _, r in pairs} - {None} == {os.getpid()}


def test_threads_keep_each_cases_warnings_apart():
    import warnings

    cases = SweepSpec([parse_axis("x=0:1:8")], seed=3).cases()
    filters = warnings.filters[:]
    with ThreadEngine(4) as engine:
        pairs = list(engine.imap_unordered(GilFree(noisy), cases))
    for case, result in pairs:
        assert result.warnings == f"case x={case.overrides['x']}"  # its own, none of another's
    assert len({r.metrics["thread"] for _, r in pairs}) > 1
    assert warnings.filters == filters and warnings.showwarning is warnings._showwarning_orig


def test_threads_fall_back_to_processes_for_the_python_path():
    cases = _cases()
    serial, _ = _table(SerialEngine(), cases)
    rows, pids = _table(ThreadEngine(2), cases)  # FunctionRunner: releases_gil is False
    assert rows == serial
    assert pids and os.getpid() not in pids


def test_dask_local_cluster_gives_the_serial_results():
    pytest.importorskip("dask.distributed")
    cases = _cases(4)
    serial, _ = _table(SerialEngine(), cases)
    dask, pids = _table(DaskEngine(workers=2), cases)
    assert dask == serial
    assert os.getpid() not in pids


class Counting(FunctionRunner):
    """Counts the calls of its own copy: a worker that keeps one copy counts on."""

    def __init__(self) -> None:
        super().__init__(dict)
        self.calls = 0

    def run(self, overrides):
        self.calls += 1
        return {"calls": self.calls, "pid": os.getpid()}


def test_a_pool_worker_receives_the_function_once_and_keeps_it_for_its_cases():
    cases = _cases(5)
    with LocalEngine(1) as engine:
        first = sorted(r.metrics["calls"] for _, r in engine.imap_unordered(Counting(), cases))
        counting = Counting()
        again = [r.metrics["calls"] for _, r in engine.imap_unordered(counting, cases)]
        more = [r.metrics["calls"] for _, r in engine.imap_unordered(counting, cases[:2])]
    assert first == [1, 2, 3, 4, 5]  # one copy in the worker, not one per case
    assert sorted(again) == [1, 2, 3, 4, 5]  # another function: a pool of its own
    assert sorted(more) == [6, 7]  # the same function: the same pool and copy
    assert counting.calls == 0  # the copies are the workers'


def test_the_pool_keeps_only_a_few_cases_queued():
    consumed = []

    def lazy_cases():
        for case in _cases(10):
            consumed.append(case.index)
            yield case

    with LocalEngine(1) as engine:
        stream = engine.imap_unordered(FunctionRunner(toy), lazy_cases())
        next(stream)
        assert len(consumed) <= 3  # one worker, two queued, then one refill
        stream.close()


def test_make_engine_threads():
    assert isinstance(make_engine("threads", workers=3), ThreadEngine)
    assert make_engine("threads", workers=3).describe() == "threads (3 workers)"
    with pytest.raises(EngineError, match="positive integer"):
        ThreadEngine(0)


def test_make_engine_by_name_and_bad_arguments():
    assert isinstance(make_engine("local", workers=2), LocalEngine)
    assert make_engine("local").workers == default_workers()
    assert isinstance(make_engine("serial"), SerialEngine)
    assert isinstance(make_engine("dask", scheduler="tcp://127.0.0.1:1"), DaskEngine)
    with pytest.raises(EngineError, match="unknown engine 'spark'"):
        make_engine("spark")
    with pytest.raises(EngineError, match="--engine dask"):
        make_engine("local", scheduler="tcp://127.0.0.1:8786")
    with pytest.raises(EngineError, match="positive integer"):
        LocalEngine(0)
    with pytest.raises(EngineError, match="positive integer"):
        DaskEngine(workers=1.5)
    with pytest.raises(EngineError, match="one case at a time"):
        make_engine("serial", workers=2)
    assert issubclass(EngineError, SimulationError)


def test_a_missing_dask_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    with pytest.raises(EngineError, match=r"holoforce\[dask\]"):
        import_distributed()
    with pytest.raises(EngineError, match=r"holoforce\[dask\]"):
        DaskEngine(workers=1).start()


def test_an_unreachable_scheduler_is_a_clear_error():
    pytest.importorskip("dask.distributed")
    engine = DaskEngine("tcp://127.0.0.1:9", timeout=1.0)
    with pytest.raises(EngineError, match=r"tcp://127\.0\.0\.1:9"):
        engine.start()


# --- crashing and orphaned workers --------------------------------------------------------


def crash_on_three(overrides):
    """Kills its own process (like the OOM killer) at x = 3/7, else a metric."""
    import os
    import signal

    if abs(overrides["x"] - 3 / 7) < 1e-12:
        os.kill(os.getpid(), signal.SIGKILL)
    return {"y": 2 * overrides["x"]}


def test_a_case_that_kills_its_worker_is_failed_with_its_cause_and_the_sweep_goes_on(tmp_path):
    from holoforce.sweep.sweep import run_sweep

    spec = SweepSpec([parse_axis("x=0:1:8")], seed=3)
    outcome = run_sweep(FunctionRunner(crash_on_three), spec, tmp_path / "s",
                        engine=LocalEngine(2), progress=False, report=False)
    by_case = {row["case"]: row for row in outcome.rows}
    assert sorted(by_case) == list(range(8))
    assert [i for i, r in by_case.items() if r["status"] != "ok"] == [3]  # the right case
    assert "killed by signal 9 (SIGKILL)" in by_case[3]["error"]
    assert by_case[5]["y"] == pytest.approx(2 * 5 / 7)
    again = run_sweep(FunctionRunner(crash_on_three), spec, tmp_path / "s", resume=True,
                      engine=LocalEngine(2), progress=False, report=False)
    assert again.ran == 0 and again.skipped == 8  # --resume does not stop on it


_ORPHAN_PARENT = """
import sys, time
from holoforce.sweep.engines import LocalEngine
engine = LocalEngine(2)
engine.start()
futures = [engine._pool.submit(time.sleep, 600) for _ in range(2)]
time.sleep(1.0)
print(" ".join(str(p) for p in engine._pool._processes), flush=True)
time.sleep(600)
"""



@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
def test_pool_workers_end_when_the_sweep_process_is_killed():
    import os
    import signal
    import subprocess
    import sys
    import time

    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    parent = subprocess.Popen([sys.executable, "-c", _ORPHAN_PARENT], stdout=subprocess.PIPE,
                              env=env, text=True)
    try:
        workers = [int(p) for p in parent.stdout.readline().split()]
        assert len(workers) == 2 and not any(gone(p) for p in workers)
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and not all(gone(p) for p in workers):
            time.sleep(0.1)
        assert all(gone(p) for p in workers)
    finally:
        parent.kill()
        parent.wait()


def blas_threads(_case=None) -> int:
    """The most threads any BLAS library of this process may use (picklable, module level)."""
    from threadpoolctl import threadpool_info

    return max((i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"), default=1)


def test_pool_workers_and_threads_keep_blas_to_one_thread():
    before = blas_threads()
    with LocalEngine(2) as engine:
        assert {n for _, n in engine.imap_unordered(blas_threads, [0, 1, 2])} == {1}
    gil_free = GilFree(lambda overrides: {"n": blas_threads()})
    with ThreadEngine(2) as engine:
        results = [r for _, r in engine.imap_unordered(gil_free, _cases(3))]
    assert {r.metrics["n"] for r in results} == {1}
    assert blas_threads() == before  # the limit is this process's only while the threads run
