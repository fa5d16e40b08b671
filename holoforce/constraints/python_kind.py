"""A user's own constraint as a kind: ``kind = "python"`` and a factory function.

A definition table (a constraint TOML file, or a scenario's ``[constraint]``)::

    kind = "python"
    factory = "paper_ellipse.py:ellipse"     # FILE.py:FUNCTION (FILE relative to the TOML's
                                             # folder) or "package.module:FUNCTION"
    description = "..."                      # optional
    robot = "paper_two_link"                 # optional: the robot it is written for
    [params]                                 # FUNCTION(robot, **params)
    semi_axes = [0.6, 0.4]
    [uncertainty.robot]                      # optional: the true robot, Robot.perturbed(...)
    link_lengths = { joint2 = 0.95 }

``FUNCTION(robot, **params)`` returns either

* an :class:`~holoforce.constraints.uncertainty.UncertainConstraint`: used as it is (the
  function decides the nominal and the true constraint). If the function has a ``true_robot``
  parameter it is given the plant's robot (``None`` when the plant runs the nominal robot),
  so that the true part can live on it; or
* a :class:`~holoforce.constraints.constraint.Constraint`: there is no uncertainty in the
  constraint itself, true = nominal, but on the plant's robot: when the plant's robot differs
  from ``robot`` (link-length errors), the true constraint is ``FUNCTION(true_robot,
  **params)``, the same definition evaluated with the true kinematics, as the parametric kinds'
  ``nominal.perturbed(robot=true_robot)`` does.

Checked at load time: the file exists, the module imports (an error inside it names the file),
the function exists and is callable, the parameters are a table, the function's exceptions
(named, with the cause kept), the return type, the robot the constraint is on, and φ and A
evaluated once at the constraint's ``reference_q`` and t = 0 (sizes m and m×n, finite).

A FILE.py is loaded with :func:`importlib.util.spec_from_file_location` under a fresh module
name at every load (no ``sys.path`` change; nothing is kept between loads).
"""

from __future__ import annotations

import copy
import importlib
import importlib.util
import inspect
import sys
import uuid
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import ClassVar

import numpy as np

from ..exceptions import ConstraintDefinitionError
from ..robot import Robot
from ..usercode import USER_ERRORS, describe, guard
from .constraint import Constraint
from .definition import ROBOT_TABLE, TableKind, check_robot_errors, true_robot_of
from .table import TableReader
from .uncertainty import UncertainConstraint

#: What ``factory`` expects (in messages).
FACTORY = (
    "'FILE.py:FUNCTION' (FILE relative to the definition's folder) or 'package.module:FUNCTION'"
)


class PythonKind(TableKind):
    """The ``python`` kind: a constraint returned by a user's factory function."""

    kind = "python"
    TABLE_KEYS: ClassVar[dict[str, str]] = {
        "factory": FACTORY,
        "params": "a table of keyword arguments: FUNCTION(robot, **params)",
        "uncertainty": "a table with only [uncertainty.robot] (the true robot's errors)",
    }

    @classmethod
    def _check_sources(cls, reader: TableReader, data: Mapping, base_dir) -> None:
        """The factory: its file or module imports, the function exists."""
        load_factory(reader, data["factory"], base_dir)

    @classmethod
    def normalised(cls, data: Mapping, base_dir=None) -> dict:
        """A copy whose ``factory`` FILE is an absolute path (it rebuilds from any folder)."""
        out = copy.deepcopy(dict(data))
        target, function = split_factory(TableReader("<normalise>"), out["factory"])
        if target.endswith(".py"):
            out["factory"] = f"{_factory_file(target, base_dir)}:{function}"
        return out

    @classmethod
    def from_table(
        cls,
        reader: TableReader,
        data: Mapping,
        *,
        name: str,
        true_robot: Robot | None = None,
        base_dir=None,
    ) -> UncertainConstraint:
        """``FUNCTION(robot, **params)`` as an :class:`UncertainConstraint` (module docstring)."""
        params, uncertainty = cls._read(reader, data)
        fn = load_factory(reader, data["factory"], base_dir)
        label = f"factory {data['factory']!r}"
        robot = reader.robot
        plant = true_robot if true_robot is not None else true_robot_of(reader, uncertainty)
        if plant is robot:
            plant = None
        extra = {"true_robot": plant} if _accepts(fn, "true_robot") else {}
        result = _call(reader, fn, label, robot, params, extra)
        if isinstance(result, UncertainConstraint):
            if plant is not None and not extra and result.true.robot is robot:
                reader.fail(
                    "factory",
                    f"{label} to build the true constraint on the plant's robot "
                    f"{plant.name!r}: give the function a true_robot parameter, or return a "
                    "Constraint (then it is called again with the true robot)",
                    "an UncertainConstraint whose true part is on the nominal robot",
                )
            uc = result
        elif isinstance(result, Constraint):
            true = result
            if plant is not None:
                true = _call(reader, fn, label, plant, params, extra)
                if not isinstance(true, Constraint):
                    _wrong_type(reader, label, true, "with the true robot")
            uc = reader.guard(lambda: UncertainConstraint(result, true, name=name), "factory")
        else:
            _wrong_type(reader, label, result, "")
        _check_constraints(reader, label, uc, robot)
        return uc

    @classmethod
    def _read(cls, reader: TableReader, data: Mapping):
        """The checked (params, [uncertainty]) of a table."""
        cls._read_top(reader, data)
        reader.string(data, "factory", required=True)
        split_factory(reader, data["factory"])
        params = reader.table(data, "params") or {}
        if "true_robot" in params:
            reader.fail("params.true_robot", "no such parameter: true_robot is given by holoforce")
        uncertainty = reader.table(data, "uncertainty") or {}
        reader.keys(uncertainty, {"robot": ROBOT_TABLE}, "uncertainty")
        check_robot_errors(reader, uncertainty)
        return dict(params), uncertainty


# --- the factory ---------------------------------------------------------------------------


def split_factory(reader: TableReader, spec: str) -> tuple[str, str]:
    """(FILE.py or package.module, FUNCTION) of ``"TARGET:FUNCTION"``."""
    target, sep, function = spec.rpartition(":")
    if not sep or not target or not function.isidentifier():
        reader.fail("factory", FACTORY, spec)
    if not target.endswith(".py") and not all(p.isidentifier() for p in target.split(".")):
        reader.fail("factory", f"{FACTORY}: {target!r} is neither a .py file nor a module", spec)
    return target, function


def load_factory(reader: TableReader, spec: str, base_dir=None) -> Callable:
    """The function named by ``spec`` (imports its file or module afresh for a file)."""
    target, function = split_factory(reader, spec)
    if target.endswith(".py"):
        path = _factory_file(target, base_dir)
        if not path.is_file():
            where = "" if Path(target).is_absolute() else f" (relative to {_base(base_dir)})"
            reader.fail("factory", f"an existing Python file{where}", f"{target}: not found")
        module, what = _load_file(reader, path), f"file {path}"
    else:
        module, what = _import_module(reader, target), f"module {target!r}"
    if not hasattr(module, function):
        names = sorted(k for k, v in vars(module).items() if callable(v) and not k.startswith("_"))
        reader.fail("factory", f"a function of {what} (it has {names or 'no functions'})", function)
    fn = getattr(module, function)
    if not callable(fn):
        reader.fail("factory", f"a callable FUNCTION in {what}", f"{function} = {fn!r}")
    return fn


def _base(base_dir) -> Path:
    return Path.cwd() if base_dir is None else Path(base_dir)


def _factory_file(target: str, base_dir) -> Path:
    path = Path(target).expanduser()
    return (path if path.is_absolute() else _base(base_dir) / path).resolve()


def _load_file(reader: TableReader, path: Path):
    """Execute ``path`` as a new module (a unique name, registered only while it runs)."""
    name = f"holoforce_user_constraint_{path.stem}_{uuid.uuid4().hex}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        reader.fail("factory", "a Python file importlib can load", str(path))
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses and typing look the module up while it runs
    try:
        with guard():  # its module code runs: no os.chdir (holoforce.usercode)
            spec.loader.exec_module(module)
    except USER_ERRORS as exc:
        raise ConstraintDefinitionError(
            f"{reader.source}: key 'factory': importing {path} failed: {describe(exc)}"
        ) from exc
    finally:
        sys.modules.pop(name, None)
    return module


def _import_module(reader: TableReader, target: str):
    try:
        with guard():
            return importlib.import_module(target)
    except ModuleNotFoundError as exc:
        if exc.name and target.startswith(exc.name):
            reader.fail("factory", f"an importable module ({FACTORY})", f"{target}: {exc}")
        raise ConstraintDefinitionError(
            f"{reader.source}: key 'factory': importing module {target!r} failed: {exc}"
        ) from exc
    except USER_ERRORS as exc:
        raise ConstraintDefinitionError(
            f"{reader.source}: key 'factory': importing module {target!r} failed: "
            f"{type(exc).__name__}: {exc}"
        ) from exc


def _accepts(fn: Callable, name: str) -> bool:
    try:
        parameters = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(p.name == name or p.kind is p.VAR_KEYWORD for p in parameters)


def _call(reader: TableReader, fn: Callable, label: str, robot: Robot, params, extra):
    try:
        return fn(robot, **params, **extra)
    except USER_ERRORS as exc:
        raise ConstraintDefinitionError(
            f"{reader.source}: key 'factory': {label} raised {describe(exc)} "
            f"(called as {getattr(fn, '__name__', 'FUNCTION')}(robot, "
            f"{', '.join(f'{k}=...' for k in params) or 'no params'}))"
        ) from exc


def _wrong_type(reader: TableReader, label: str, value, when: str):
    suffix = f" {when}" if when else ""
    reader.fail(
        "factory",
        f"{label} to return a holoforce Constraint or UncertainConstraint{suffix}",
        f"{type(value).__name__}: {value!r}"[:200],
    )


def _check_constraints(reader: TableReader, label: str, uc: UncertainConstraint, robot) -> None:
    """The nominal part is on ``robot``; φ and A of both parts have sizes m and m×n."""
    if uc.nominal.robot is not robot:
        reader.fail(
            "factory",
            f"{label} to build the constraint on the robot it is given ({robot.name!r})",
            f"a constraint on robot {uc.nominal.robot.name!r}",
        )
    for part, c in (("nominal", uc.nominal), ("true", uc.true)):
        q = c.reference_q
        try:
            raw = {"value": c.value(q, 0.0), "jacobian": c.jacobian(q, 0.0)}
        except USER_ERRORS as exc:
            raise ConstraintDefinitionError(
                f"{reader.source}: key 'factory': the {part} constraint of {label} fails at "
                f"its reference_q {np.round(q, 4).tolist()}, t = 0: {type(exc).__name__}: {exc}"
            ) from exc
        for method, out in raw.items():
            if out is None:
                reader.fail(
                    "factory",
                    f"arrays from {type(c).__name__}.{method}(q, t) of the {part} constraint "
                    f"of {label}",
                    "None (is a return statement missing?)",
                )
        phi = np.asarray(raw["value"], dtype=float)
        A = np.asarray(raw["jacobian"], dtype=float)
        if phi.shape != (c.m,) or A.shape != (c.m, c.n):
            reader.fail(
                "factory",
                f"the {part} constraint of {label} to give φ of size m = {c.m} and A of shape "
                f"({c.m}, {c.n}) at its reference_q",
                f"φ of shape {phi.shape} and A of shape {A.shape}",
            )
        if not (np.isfinite(phi).all() and np.isfinite(A).all()):
            reader.fail(
                "factory",
                f"finite φ and A of the {part} constraint of {label} at its reference_q",
                f"φ = {phi.tolist()}, A = {A.tolist()}",
            )
