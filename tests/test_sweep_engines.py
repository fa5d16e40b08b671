"""Engines: the same results from this process, a pool of 1 or 2 workers, and Dask."""

import os
import sys

import numpy as np
import pytest

from holoforce.exceptions import SimulationError
from holoforce.sweep.engines import (
    DaskEngine,
    EngineError,
    LocalEngine,
    SerialEngine,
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


def test_dask_local_cluster_gives_the_serial_results():
    pytest.importorskip("dask.distributed")
    cases = _cases(4)
    serial, _ = _table(SerialEngine(), cases)
    dask, pids = _table(DaskEngine(workers=2), cases)
    assert dask == serial
    assert os.getpid() not in pids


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
