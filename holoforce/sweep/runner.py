"""One case of a sweep: a full simulation with the case's overrides, reduced to its metrics.

A :class:`CaseRunner` is what the engines send to their workers (it must pickle). Calling it on
a :class:`~holoforce.sweep.spec.Case` never raises for a problem of the run itself: a run that
diverges (:class:`~holoforce.exceptions.DivergenceError`) is recorded as ``diverged`` with the
time it stopped, any other error as ``failed``; both carry the error's type and message and mark
the row ``diverged=True`` (the run did not stay within bounds), and the sweep goes on.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import threading
import tomllib
import warnings
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..exceptions import DivergenceError, HoloforceError, ScenarioError, UserCodeError
from ..usercode import USER_ERRORS
from .notes import recording_notes
from .spec import Case

if TYPE_CHECKING:  # pragma: no cover
    from ..simulation.build_cache import BuildCache

#: Status of a run: finished, stopped by the simulator's divergence checks, or raised an error.
OK, DIVERGED, FAILED = "ok", "diverged", "failed"


@dataclass(frozen=True)
class CaseResult:
    """What one run gives back: status, error, the time it diverged, metrics, warnings, and
    the library's notes (its info-level ``logging`` messages, e.g. the initial state projected:
    the sweep says them once, aggregated, instead of once per case; not in the table)."""

    index: int
    status: str
    error: str = ""
    diverged_at: float | None = None
    metrics: dict = field(default_factory=dict)
    warnings: str = ""
    notes: tuple[str, ...] = ()

    @property
    def diverged(self) -> bool:
        """True when the run did not finish within bounds (diverged or failed)."""
        return self.status != OK


class _ThreadWarnings:
    """``warnings.showwarning`` for the cases running at once in threads of one process.

    :class:`warnings.catch_warnings` swaps the process's warning state and is not safe when
    two threads use it (the thread engine runs cases at once): each case's warnings are
    recorded here per thread instead. While any case runs the filter is "always" (every warning
    of a case is recorded, as ``catch_warnings`` with ``simplefilter("always")`` did); the last
    case to finish restores the filters and the original ``showwarning``.
    """

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.local = threading.local()
        self.active = 0
        self.saved: tuple | None = None

    def show(self, message, category, filename, lineno, file=None, line=None) -> None:
        records = getattr(self.local, "records", None)
        if records is None:  # a warning of a thread that runs no case
            self.saved[0](message, category, filename, lineno, file, line)
            return
        records.append(warnings.WarningMessage(message, category, filename, lineno, file, line))

    @contextlib.contextmanager
    def recording(self) -> Iterator[list]:
        """The warnings this thread raises inside the block, as a list of WarningMessage."""
        with self.lock:
            if self.active == 0:
                self.saved = (warnings.showwarning, warnings.filters[:])
                warnings.showwarning = self.show
                warnings.simplefilter("always")
            self.active += 1
        self.local.records = records = []
        try:
            yield records
        finally:
            self.local.records = None
            with self.lock:
                self.active -= 1
                if self.active == 0:
                    warnings.showwarning, warnings.filters[:] = self.saved
                    self.saved = None


#: The one recorder of this process (the warnings machinery it hooks is per process).
_WARNINGS = _ThreadWarnings()

class CaseRunner(ABC):
    """Runs one case; subclasses implement :meth:`run` (and :meth:`validate`)."""

    #: Whether :meth:`run` spends its time in compiled code that releases the GIL, so that
    #: cases run at once from threads of one process (the ``threads`` engine; else processes).
    releases_gil: bool = False

    @abstractmethod
    def run(self, overrides: Mapping[str, object]) -> Mapping[str, object]:
        """The metrics of one run with these scenario overrides (may raise anything)."""

    def validate(self, cases: Sequence[Case]) -> None:  # noqa: B027 (optional)
        """Raise a clear error for a problem that every case would have (an unknown key).

        Called once before anything runs or is written. A problem of some cases' values only
        is not raised here: those cases are recorded as failed.
        """

    def metric_names(self) -> frozenset[str] | None:
        """The names of the metrics a case returns, known before any run (``None``: not known;
        a vector metric ``v`` gives columns ``v.0``, ``v.1``, a table ``t`` gives ``t.key``)."""
        return None

    def estimate(self, case: Case) -> float | None:
        """Estimated wall-clock seconds of one case (``None``: unknown), to size a sweep."""
        return None

    def crashed(self, case: Case, cause: str) -> CaseResult:
        """The result of a case whose process died (the engine found it by running it alone)."""
        return CaseResult(case.index, FAILED, error=f"WorkerCrash: {cause} running this case")

    def __call__(self, case: Case) -> CaseResult:
        with _WARNINGS.recording() as caught, recording_notes() as notes:
            try:
                metrics = flatten_metrics(self.run(case.overrides))
            except UserCodeError as exc:  # user code raised: a failed run, not a divergence
                result = _failure(case, FAILED, exc, getattr(exc, "time", None), caught)
            except DivergenceError as exc:
                result = _failure(case, DIVERGED, exc, getattr(exc, "time", None), caught)
            except USER_ERRORS as exc:  # a failed run (sys.exit too) is a result, not the end
                result = _failure(case, FAILED, exc, None, caught)
            else:
                warned = _warning_text(caught)
                result = CaseResult(case.index, OK, metrics=metrics, warnings=warned)
        return dataclasses.replace(result, notes=tuple(notes))


def _failure(case: Case, status: str, exc: BaseException, time, caught) -> CaseResult:
    at = float(time) if time is not None and math.isfinite(float(time)) else None
    return CaseResult(
        case.index, status, error=error_text(exc), diverged_at=at, warnings=_warning_text(caught)
    )


def error_text(exc: BaseException) -> str:
    """``"TypeName: message"`` on one line."""
    message = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {message}" if message else type(exc).__name__


def _warning_text(caught) -> str:
    messages = []
    for w in caught:
        text = " ".join(str(w.message).split())
        if text not in messages:
            messages.append(text)
    return " | ".join(messages)


def flatten_metrics(metrics: Mapping[str, object], prefix: str = "") -> dict:
    """Metrics as flat scalar columns: nested tables as ``a.b``, vectors as ``a.0``, ``a.1``.

    Numbers become Python ``float``/``int``/``bool`` (so that tables hold plain values written with
    ``repr`` precision); strings stay; ``None`` stays ``None``.
    """
    if not isinstance(metrics, Mapping):
        raise TypeError(f"a case must return a mapping of metrics, got {type(metrics).__name__}")
    flat: dict = {}
    for name, value in metrics.items():
        key = f"{prefix}{name}"
        if isinstance(value, Mapping):
            flat.update(flatten_metrics(value, prefix=f"{key}."))
        elif isinstance(value, str) or value is None:
            flat[key] = value
        else:
            arr = np.asarray(value)
            if arr.ndim == 0:
                flat[key] = _scalar(arr[()])
            else:
                for i, item in enumerate(arr.ravel()):
                    flat[f"{key}.{i}"] = _scalar(item)
    return flat


def _scalar(value):
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value)
    return str(value)


class FunctionRunner(CaseRunner):
    """A runner around a plain function ``overrides -> metrics`` (module level, so it pickles)."""

    def __init__(self, function: Callable[[Mapping[str, object]], Mapping[str, object]]) -> None:
        if not callable(function):
            raise TypeError(f"FunctionRunner needs a callable, got {function!r}")
        self.function = function

    def run(self, overrides):
        return self.function(overrides)


class SimulationRunner(CaseRunner):
    """A full closed-loop simulation of a scenario file, summarised by its metrics.

    The runner carries the scenario's path *and* its text: a worker loads the file when it
    holds that text, else (a remote Dask worker without the file, or a file edited since the
    sweep started) it builds the scenario from the text. Either way it applies the case's
    overrides, builds the run with :func:`holoforce.simulation.build_simulation`, runs it and
    reduces the log with
    :func:`holoforce.outputs.summary.summarize` (RMS/max e_m and λ̃ after the transient, peak τ,
    max |φ|, ...). The summary's wall-clock entries (:data:`VOLATILE`) are dropped, so that a
    case's row does not depend on the machine, the engine or the load.

    Args:
        scenario: the scenario TOML.
        transient: seconds excluded from the "after the transient" metrics (``None``: the
            scenario's ``simulation.transient``).
        metrics: more metrics, each a picklable function ``log -> {name: value}`` (module
            level), merged into the summary (e.g. the margin of the L2 criterion (6)/(24));
            one whose ``takes_simulation`` is true is called ``f(log, simulation)`` with the
            run's own simulation.
    """

    #: Summary entries left out of the table: timings, and what the row already says.
    VOLATILE = ("wall_time", "realtime_factor", "diverged", "scenario")

    def __init__(
        self,
        scenario: str | Path,
        *,
        transient: float | None = None,
        metrics: Sequence[Callable[[object], Mapping[str, object]]] = (),
    ) -> None:
        self.scenario = str(Path(scenario).resolve())
        try:
            self.text = Path(self.scenario).read_text()
        except OSError as exc:
            raise ScenarioError(f"cannot read scenario {self.scenario}: {exc}") from exc
        if transient is not None and not (math.isfinite(transient) and transient >= 0):
            raise ValueError(f"the transient must be a non-negative time, got {transient!r}")
        if not all(callable(m) for m in metrics):
            raise TypeError(f"metrics must be callables log -> dict, got {metrics!r}")
        self.transient = transient
        self.metrics = tuple(metrics)
        self._scenario = None  # the file's scenario, read once per worker (not per case)
        self._workers = threading.local()  # each worker thread's BuildCache

    def __getstate__(self) -> dict:  # each worker process reads the file and builds anew
        return {**self.__dict__, "_scenario": None, "_workers": None}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._workers = threading.local()

    def build_cache(self) -> BuildCache:
        """This worker's (this thread's) :class:`~holoforce.simulation.build_cache.BuildCache`:
        what one case's build leaves for the next one that reads the same scenario sections.

        One per thread, as the pieces it holds are used by one build at a time; a process
        pool's worker receives the runner once (:class:`~holoforce.sweep.engines.LocalEngine`)
        and keeps its cache for all its cases."""
        cache = getattr(self._workers, "cache", None)
        if cache is None:
            from ..simulation.build_cache import BuildCache

            cache = self._workers.cache = BuildCache()
        return cache

    def metric_names(self) -> frozenset[str]:
        """The summary's keys but :data:`VOLATILE`, and each extra metric's (its function name,
        or its ``metric_names`` attribute)."""
        from ..outputs.summary import SUMMARY_KEYS

        extra = [getattr(m, "metric_names", (getattr(m, "__name__", ""),)) for m in self.metrics]
        names = set(SUMMARY_KEYS) - set(self.VOLATILE)
        return frozenset(names.union(*extra))

    def validate(self, cases: Sequence[Case]) -> None:
        """Load the scenario with the first case's overrides (an unknown or mistyped key is
        an error), then build the first case's simulation without running it; if that fails,
        and the last case fails the same way, the problem is not one of the values: raise it.
        """
        from ..scenario import load_scenario

        load_scenario(self.scenario, overrides=dict(cases[0].overrides))
        error = self._build_error(cases[0])
        if error is None:
            return
        if len(cases) > 1 and str(self._build_error(cases[-1])) != str(error):
            return  # a problem of the first case's values: it is recorded as a failed run
        raise ScenarioError(
            f"the sweep cannot start: {error} (with the overrides of the first and the last case)"
        ) from error

    def estimate(self, case: Case) -> float | None:
        """Its steps (duration / step) at :data:`~holoforce.simulation.budget.SECONDS_PER_STEP`."""
        from ..scenario import load_scenario
        from ..simulation.budget import SECONDS_PER_STEP, steps_of

        sim = load_scenario(self.scenario, overrides=dict(case.overrides)).simulation
        return steps_of(sim.duration, sim.step) * SECONDS_PER_STEP

    def _build_error(self, case: Case) -> HoloforceError | None:
        """The error building the case raises (None: it builds); records whether it runs
        compiled (:attr:`releases_gil`)."""
        from ..simulation import build_simulation
        from ..simulation.compiled import choose_backend

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                sim = build_simulation(self.scenario, overrides=dict(case.overrides))
            except HoloforceError as exc:
                return exc
        self.releases_gil = choose_backend(sim).name == "compiled"
        return None

    def _source(self):
        """The sweep's scenario, read once per worker (this runner keeps it): the file if it
        still holds the sweep's text, else a scenario from the text (a case applies its
        overrides to it; a :class:`~holoforce.scenario.Scenario` is not changed by its use)."""
        if self._scenario is not None:
            return self._scenario
        from ..scenario import Scenario, load_scenario

        try:
            same = Path(self.scenario).read_text() == self.text
        except OSError:
            same = False
        if same:
            scenario = load_scenario(self.scenario)
        else:
            scenario = Scenario.from_table(
                tomllib.loads(self.text), source=self.scenario,
                base_dir=Path(self.scenario).parent,
            )  # fmt: skip
        self._scenario = scenario
        return scenario

    def run(self, overrides):
        from ..outputs.summary import summarize
        from ..simulation import build_simulation

        simulation = build_simulation(
            self._source(), overrides=dict(overrides), cache=self.build_cache()
        )
        log = simulation.run()
        summary = summarize(log, transient=self.transient)
        for extra in self.metrics:  # a metric that takes the simulation is spared its rebuild
            takes = getattr(extra, "takes_simulation", False)
            summary.update(extra(log, simulation) if takes else extra(log))
        return {k: v for k, v in summary.items() if k not in self.VOLATILE}
