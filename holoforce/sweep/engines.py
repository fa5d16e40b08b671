"""Where the cases of a sweep run: in this process, a local process pool, or Dask.

An :class:`Engine` takes a picklable function ``case -> result`` and the cases, and yields
``(case, result)`` pairs *as they complete* (in no particular order; the results table sorts
them). Cases are independent and carry their own seeds, so the engine and the number of workers
change only the time a sweep takes, never its results.

* :class:`SerialEngine` runs the cases one after another in this process (for debugging).
* :class:`LocalEngine` is a :class:`concurrent.futures.ProcessPoolExecutor` over all cores by
  default, with at most a few cases queued per worker. Its workers end with the sweep's
  process, however it ends (:func:`holoforce.lifetime.die_with_parent`). A worker that dies
  (killed, out of memory, a crash in compiled code) breaks the pool: the cases it held are run
  again one at a time, each in a process of its own, so that the one that kills its process is
  found; that one is a result of its own (``function.crashed(case, cause)``: the sweep records
  it as failed, with the exit signal), and the sweep goes on in a new pool.
* :class:`ThreadEngine` runs the cases from a thread pool of this process when the function
  says its cases spend their time in compiled code that releases the GIL
  (``function.releases_gil``: a :class:`~holoforce.sweep.runner.SimulationRunner` of a scenario
  that runs on the compiled core); no worker process starts or imports anything, and each
  thread's Python (building the case, its metrics) takes turns with the others' while the
  compiled loops run at once. For the Python path it falls back to a :class:`LocalEngine` of as
  many processes. A crash in compiled code ends the whole sweep process here (the process
  pool isolates it).
* :class:`DaskEngine` submits them to ``dask.distributed``: a ``LocalCluster`` on this machine,
  or the scheduler of a real cluster given by its address (the workers need holoforce installed
  and the scenario file at the same path). Dask is the optional extra ``holoforce[dask]`` and is
  imported only when this engine starts.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import signal
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from .. import lifetime
from ..cores import available_cores
from ..exceptions import SimulationError

#: Cases kept queued per worker: enough to keep workers busy, few enough to stop quickly.
QUEUE_PER_WORKER = 2

ENGINES = ("local", "threads", "dask", "serial")


class EngineError(SimulationError):
    """An engine could not start, or lost its workers (finished cases are kept)."""


def default_workers() -> int:
    """All the cores this process may use (:func:`holoforce.cores.available_cores`)."""
    return available_cores()


def one_blas_thread():
    """Keep BLAS and LAPACK to one thread in this process (until ``.restore_original_limits()``
    of what this returns).

    A sweep's worker is one core: a case's linear algebra is small (the base parameters' QR,
    the true θ's least squares, 7×7 solves), and OpenBLAS's own threads, one per core in every
    worker, only contend with the other workers — on a loaded 2-core machine a 448×84 least
    squares took 1.3 s with them and 9 ms without (threadpoolctl sets the libraries' limits at
    run time, after NumPy has started them).
    """
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


class _Worker:
    """The function a pool worker process runs its cases with, received once at its start."""

    function: Callable | None = None


#: This process's :class:`_Worker` (set in a pool's worker processes only, by _start_worker).
_WORKER = _Worker()


def _start_worker(parent: int, function: Callable | None = None) -> None:
    """A pool worker's first call: end with the sweep's process, one BLAS thread, and keep the
    pool's function (one copy per worker: what it keeps from a case to the next stays)."""
    lifetime.die_with_parent(parent)
    one_blas_thread()
    _WORKER.function = function


def _run_case(case):
    """A pool task: the worker's function on one case (only the case is sent)."""
    return _WORKER.function(case)


def _check_workers(workers: int | None) -> int:
    if workers is None:
        return default_workers()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise EngineError(f"the number of workers must be a positive integer, got {workers!r}")
    return workers


class Engine(ABC):
    """Runs independent cases; use as a context manager so that workers are released."""

    #: Name used on the command line and in the sweep description.
    name: str = ""

    def __enter__(self) -> Engine:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def start(self) -> None:  # noqa: B027 (most engines have nothing to acquire)
        """Acquire the workers (called by ``with``)."""

    def close(self) -> None:  # noqa: B027
        """Release the workers (called by ``with``)."""

    @abstractmethod
    def imap_unordered(self, function: Callable, cases: Iterable) -> Iterator[tuple[Any, Any]]:
        """Yield ``(case, function(case))`` for every case as each one finishes."""

    @property
    @abstractmethod
    def workers(self) -> int:
        """How many cases run at once."""

    def describe(self) -> str:
        return f"{self.name} ({self.workers} worker{'s' if self.workers != 1 else ''})"


class SerialEngine(Engine):
    """Every case in this process, in order."""

    name = "serial"

    def imap_unordered(self, function, cases):
        for case in cases:
            yield case, function(case)

    @property
    def workers(self) -> int:
        return 1


def bounded_unordered(pool: cf.Executor, function, todo, limit: int):
    """Yield ``(case, function(case))`` from ``pool`` as each finishes, with at most ``limit``
    cases submitted and not yet yielded."""
    pending: dict[cf.Future, Any] = {}
    try:
        while True:
            for case in todo:
                pending[pool.submit(function, case)] = case
                if len(pending) >= limit:
                    break
            if not pending:
                return
            done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
            for future in done:
                case = pending.pop(future)
                yield case, future.result()
    finally:
        for future in pending:
            future.cancel()


class ThreadEngine(Engine):
    """Threads of this process for compiled cases (``function.releases_gil``), else processes.

    Args:
        workers: threads (or processes, for the Python path); default: all cores.
    """

    name = "threads"

    def __init__(self, workers: int | None = None) -> None:
        self._workers = _check_workers(workers)
        self._pool: cf.ThreadPoolExecutor | None = None
        self._processes: LocalEngine | None = None
        self._blas = None  # this process's BLAS limit while the threads run cases

    @property
    def workers(self) -> int:
        return self._workers

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._blas is not None:
            self._blas.restore_original_limits()
            self._blas = None
        if self._processes is not None:
            self._processes.close()
            self._processes = None

    def imap_unordered(self, function, cases):
        if not getattr(function, "releases_gil", False):  # the Python path holds the GIL
            if self._processes is None:
                self._processes = LocalEngine(self._workers)
            yield from self._processes.imap_unordered(function, cases)
            return
        if self._pool is None:
            self._blas = one_blas_thread()  # each thread is a core (see one_blas_thread)
            self._pool = cf.ThreadPoolExecutor(self._workers, thread_name_prefix="holoforce")
        limit = self._workers * QUEUE_PER_WORKER
        yield from bounded_unordered(self._pool, function, iter(cases), limit)


class LocalEngine(Engine):
    """A process pool on this machine.

    The pool is made for the function it runs: each worker process receives it once, when it
    starts, and then only the cases, so that what the function keeps from a case to the next
    (a :class:`~holoforce.sweep.runner.SimulationRunner`'s scenario and build cache) stays in
    the worker. :meth:`start` makes a pool for no function yet (its processes start with the
    first task submitted); ``imap_unordered`` of another function replaces it.

    Args:
        workers: processes (default: all cores).
        mp_context: a :mod:`multiprocessing` start method (``"fork"``, ``"spawn"``,
            ``"forkserver"``) or ``None`` for the platform's default.
    """

    name = "local"

    def __init__(self, workers: int | None = None, *, mp_context: str | None = None) -> None:
        self._workers = _check_workers(workers)
        self.mp_context = mp_context
        self._pool: cf.ProcessPoolExecutor | None = None
        self._function: Callable | None = None  # the function the pool's workers hold

    @property
    def workers(self) -> int:
        return self._workers

    def start(self) -> None:
        if self._pool is None:
            self._pool = self._new_pool(self._workers)

    def _bind(self, function: Callable) -> cf.ProcessPoolExecutor:
        """The pool whose workers hold ``function`` (a new one if the pool holds another)."""
        if self._pool is None or self._function is not function:
            self.close()
            self._pool = self._new_pool(self._workers, function)
            self._function = function
        return self._pool

    def _new_pool(self, workers: int, function: Callable | None = None) -> cf.ProcessPoolExecutor:
        """A pool whose workers end with this process and run ``function``."""
        import multiprocessing

        return cf.ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context(self.mp_context),
            initializer=_start_worker,
            initargs=(os.getpid(), function),
        )

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
            self._function = None

    def imap_unordered(self, function, cases):
        todo = iter(cases)
        while True:
            suspects = yield from self._run_pool(function, todo)
            if not suspects:
                return
            self.close()  # the pool is broken: the cases it held are run alone, then a new one
            for case in suspects:
                yield case, self._isolated(function, case)

    def _run_pool(self, function, todo) -> Iterator[tuple[Any, Any]]:
        """Run cases on the pool until they are done (returns []) or it breaks (returns the
        cases it held: one of them killed its worker)."""
        pool = self._bind(function)
        pending: dict[cf.Future, Any] = {}
        limit = self._workers * QUEUE_PER_WORKER
        try:
            while True:
                for case in todo:
                    try:
                        pending[pool.submit(_run_case, case)] = case
                    except cf.process.BrokenProcessPool:  # broken while submitting
                        return [*pending.values(), case]
                    if len(pending) >= limit:
                        break
                if not pending:
                    return []
                done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                for future in done:
                    if isinstance(future.exception(), cf.process.BrokenProcessPool):
                        return list(pending.values())
                for future in done:
                    case = pending.pop(future)
                    yield case, future.result()
        finally:
            for future in pending:
                future.cancel()

    def _isolated(self, function, case) -> Any:
        """``function(case)`` alone in a new process; if the process dies, what
        ``function.crashed(case, cause)`` makes of it (or an :class:`EngineError`)."""
        with self._new_pool(1, function) as alone:
            future = alone.submit(_run_case, case)
            processes = list(getattr(alone, "_processes", {}).values())
            try:
                return future.result()
            except cf.process.BrokenProcessPool:
                pass
        cause = exit_cause(processes)
        crashed = getattr(function, "crashed", None)
        if crashed is None:
            raise EngineError(
                f"a worker process died running case {getattr(case, 'index', case)} ({cause}); "
                "finished cases are saved"
            )
        return crashed(case, cause)


def exit_cause(processes) -> str:
    """How a worker ended: ``killed by signal 9 (SIGKILL)`` or ``exited with code 3``."""
    for process in processes:
        process.join(timeout=5)
        code = process.exitcode
        if code is not None and code < 0:
            try:
                name = signal.Signals(-code).name
            except ValueError:
                name = "unknown signal"
            hint = " (out of memory?)" if -code == signal.SIGKILL else ""
            return f"the worker process was killed by signal {-code} ({name}){hint}"
        if code:
            return f"the worker process exited with code {code}"
    return "the worker process died"


class DaskEngine(Engine):
    """``dask.distributed``: a ``LocalCluster`` here, or a running scheduler.

    Args:
        scheduler: the scheduler address (``tcp://host:8786``); ``None`` starts a
            ``LocalCluster`` of ``workers`` single-threaded worker processes.
        workers: worker processes of the local cluster (default: all cores). With a scheduler,
            the cluster's own size is used.
        timeout: seconds to wait for the scheduler.
    """

    name = "dask"

    def __init__(
        self, scheduler: str | None = None, workers: int | None = None, *, timeout: float = 30.0
    ) -> None:
        if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
            raise EngineError(f"bad Dask scheduler address {scheduler!r}")
        self.scheduler = scheduler
        self.timeout = float(timeout)
        self._workers = _check_workers(workers)
        self._client = None
        self._cluster = None

    @property
    def workers(self) -> int:
        if self._client is not None and self.scheduler is not None:
            info = self._client.scheduler_info()
            return max(1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()))
        return self._workers

    def describe(self) -> str:
        where = self.scheduler or "LocalCluster"
        return f"dask at {where} ({self.workers} worker{'s' if self.workers != 1 else ''})"

    def start(self) -> None:
        if self._client is not None:
            return
        distributed = import_distributed()
        try:
            if self.scheduler is None:
                self._cluster = distributed.LocalCluster(
                    n_workers=self._workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                )
                self._client = distributed.Client(self._cluster)
            else:
                self._client = distributed.Client(self.scheduler, timeout=f"{self.timeout}s")
        except OSError as exc:
            self.close()
            where = self.scheduler or "a LocalCluster"
            raise EngineError(f"cannot start Dask with {where}: {exc}") from exc

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def imap_unordered(self, function, cases):
        if self._client is None:
            self.start()
        distributed = import_distributed()
        client = self._client
        todo = iter(cases)
        pending: dict = {}
        queue = distributed.as_completed()

        def submit_next() -> None:
            for case in todo:
                future = client.submit(function, case, pure=False)
                pending[future] = case
                queue.add(future)
                return

        try:
            for _ in range(max(1, self.workers) * QUEUE_PER_WORKER):
                submit_next()
            for future in queue:
                case = pending.pop(future)
                try:
                    result = future.result()
                except Exception as exc:  # the worker was lost: KilledWorker, CommClosedError
                    crashed = getattr(function, "crashed", None)
                    if crashed is None:
                        raise EngineError(
                            f"Dask lost case {getattr(case, 'index', case)}: {exc}; finished "
                            "cases are saved, rerun with --resume"
                        ) from exc
                    result = crashed(case, f"Dask lost its worker: {type(exc).__name__}: {exc}")
                future.release()
                submit_next()
                yield case, result
        finally:
            if pending:
                client.cancel(list(pending))
            queue.clear()


def import_distributed():
    """``dask.distributed``, or a clear error naming the extra to install."""
    try:
        import dask.distributed as distributed
    except ImportError as exc:
        raise EngineError(
            "the Dask engine needs dask.distributed: pip install 'holoforce[dask]'"
        ) from exc
    return distributed


def make_engine(
    name: str = "local", *, workers: int | None = None, scheduler: str | None = None
) -> Engine:
    """An engine by name: ``"local"`` (default), ``"threads"``, ``"dask"`` or ``"serial"``."""
    if scheduler is not None and name != "dask":
        raise EngineError(f"--scheduler needs --engine dask (got --engine {name})")
    if name == "local":
        return LocalEngine(workers)
    if name == "threads":
        return ThreadEngine(workers)
    if name == "dask":
        return DaskEngine(scheduler, workers)
    if name == "serial":
        if workers not in (None, 1):
            raise EngineError(f"the serial engine runs one case at a time, not {workers}")
        return SerialEngine()
    raise EngineError(f"unknown engine {name!r}; choose one of {', '.join(map(repr, ENGINES))}")
