"""holoforce: robust adaptive motion/force tracking on uncertain holonomic constraints.

Implements Chiu, Lian & Wu, *Robust adaptive motion/force tracking control design for
uncertain constrained robot manipulators*, Automatica 40 (2004) 2111-2119, for any URDF robot
and any holonomic constraint.

The top level re-exports the everyday names, each imported on first use (``holoforce.Robot``
imports Pinocchio then, ``holoforce.run`` the simulation and outputs), so that
``import holoforce`` loads neither NumPy nor Pinocchio and stays quick. The subpackages
(``holoforce.control``, ``holoforce.constraints``, ...) are reachable as attributes after
``import holoforce``.

``holoforce.run(scenario, out=...)`` does what the ``holoforce run`` command does;
``holoforce.simulate(scenario)`` returns the log only; ``holoforce.tune(scenario, out)`` does
what ``holoforce tune`` does (its stages are the subpackage ``holoforce.tuning``).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from . import exceptions

if TYPE_CHECKING:  # pragma: no cover
    from .constraints import UncertainConstraint, load_constraint
    from .outputs.run import RunResult, run
    from .robot import Configuration, Robot
    from .scenario import Scenario, load_scenario
    from .simulation import Log, simulate
    from .tuning import tune

__version__ = "0.1.0"

_LAZY = {
    "Robot": ("holoforce.robot", "Robot"),
    "Configuration": ("holoforce.robot", "Configuration"),
    "load_constraint": ("holoforce.constraints", "load_constraint"),
    "UncertainConstraint": ("holoforce.constraints", "UncertainConstraint"),
    "simulate": ("holoforce.simulation", "simulate"),
    "load_scenario": ("holoforce.scenario", "load_scenario"),
    "Scenario": ("holoforce.scenario", "Scenario"),
    "Log": ("holoforce.simulation", "Log"),
    "run": ("holoforce.outputs.run", "run"),
    "RunResult": ("holoforce.outputs.run", "RunResult"),
    "tune": ("holoforce.tuning", "tune"),
}

#: Subpackages imported on first access as ``holoforce.<name>``.
_SUBPACKAGES = (
    "constraints", "control", "models", "outputs", "reference", "robot", "scenario", "signals",
    "simulation", "sweep", "tuning",
)  # fmt: skip


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
    elif name in _SUBPACKAGES:
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module 'holoforce' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY, *_SUBPACKAGES})


__all__ = [
    "Configuration",
    "Log",
    "Robot",
    "RunResult",
    "Scenario",
    "UncertainConstraint",
    "__version__",
    "exceptions",
    "load_constraint",
    "load_scenario",
    "run",
    "simulate",
    "tune",
]
