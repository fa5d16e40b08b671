"""Monte Carlo and grid sweeps over a scenario's parameters, on a process pool or on Dask.

A sweep varies scenario parameters (:mod:`.spec`), runs one full simulation per case
(:mod:`.runner`) on an engine (:mod:`.engines`), writes each result as it comes to a resumable
table (:mod:`.results`) and reports the metrics over the swept parameters with the worst cases
(:mod:`.report`). :func:`sweep_scenario` does it all for a scenario file; ``holoforce sweep`` is
its command line.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from .engines import (
        DaskEngine,
        Engine,
        EngineError,
        LocalEngine,
        SerialEngine,
        ThreadEngine,
        make_engine,
    )
    from .results import ResultStore, SweepMismatchError, read_csv
    from .runner import CaseResult, CaseRunner, FunctionRunner, SimulationRunner
    from .spec import Axis, Case, Choice, Range, SweepSpec, SweepSpecError, parse_axis
    from .sweep import SweepOutcome, build_spec, run_sweep, scenario_aliases, sweep_scenario

#: Each public name → its submodule, imported on first use (``holoforce sweep --help`` reads
#: the engines and the spec without importing the simulation that the runner needs).
_LAZY = {
    **dict.fromkeys(
        ("DaskEngine", "Engine", "EngineError", "LocalEngine", "SerialEngine", "ThreadEngine"),
        "engines",
    ),
    "make_engine": "engines",
    **dict.fromkeys(("ResultStore", "SweepMismatchError", "read_csv"), "results"),
    **dict.fromkeys(("CaseResult", "CaseRunner", "FunctionRunner", "SimulationRunner"), "runner"),
    **dict.fromkeys(
        ("Axis", "Case", "Choice", "Range", "SweepSpec", "SweepSpecError", "parse_axis"), "spec"
    ),
    **dict.fromkeys(
        ("SweepOutcome", "build_spec", "run_sweep", "scenario_aliases", "sweep_scenario"), "sweep"
    ),
}


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})


__all__ = [
    "Axis",
    "Case",
    "CaseResult",
    "CaseRunner",
    "Choice",
    "DaskEngine",
    "Engine",
    "EngineError",
    "FunctionRunner",
    "LocalEngine",
    "Range",
    "ResultStore",
    "SerialEngine",
    "SimulationRunner",
    "SweepMismatchError",
    "SweepOutcome",
    "SweepSpec",
    "SweepSpecError",
    "ThreadEngine",
    "build_spec",
    "make_engine",
    "parse_axis",
    "read_csv",
    "run_sweep",
    "scenario_aliases",
    "sweep_scenario",
]
