"""How a constraint kind builds itself from its definition table (a constraint TOML's content).

A kind is a class with a ``kind`` name, registered in a
:class:`~holoforce.constraints.registry.ConstraintKinds`, that implements two class methods:

* ``check_table(reader, data, base_dir)``: a robot-free check of the whole table (known keys,
  types, sizes that do not depend on the robot), returning a normalised copy that builds the
  same constraint from any working directory;
* ``from_table(reader, data, *, name, true_robot, base_dir)``: the
  :class:`~holoforce.constraints.uncertainty.UncertainConstraint` it defines on
  ``reader.robot``.

:class:`TableKind` is the part every kind shares (``check_table`` = the kind's ``_read``, then
``normalised``, a deep copy unless the kind resolves something; the top-level keys and the
check of the nominal/true pair), used by the expression and python kinds as they are.
:class:`TableDefined`, built on it, implements both for the parametric kinds (plane, line,
sphere, point, joint_linear), whose table is::

    kind, description, robot, partition, reference_q, <the kind's TABLE_KEYS (frame, ...)>
    [nominal]            the kind's NOMINAL_KEYS: the arguments of its constructor
    [uncertainty]        the kind's UNCERTAINTY_KEYS: the deltas of its ``perturbed``
    [uncertainty.robot]  the robot's own errors: Robot.perturbed(**this table)

The true constraint is ``nominal.perturbed(robot=true_robot, **deltas)``: the same kind on the
plant's robot, with the parameter deltas. Each kind declares its keys (with what each expects:
the one home of its schema) and reads them in ``nominal_arguments`` and ``delta_arguments``.
"""

from __future__ import annotations

import copy
from abc import abstractmethod
from collections.abc import Mapping
from pathlib import Path
from typing import ClassVar

from ..exceptions import format_choices
from ..robot import Robot
from .table import TableReader
from .uncertainty import UncertainConstraint

#: Keys every kind accepts at the top of its table.
DESCRIPTION_KEYS = {
    "description": "a string",
    "robot": "a robot name (string): the robot the definition is written for",
    "kind": "a constraint kind (string)",
}

#: Keys of the parametric kinds after their own TABLE_KEYS.
PARAMETRIC_KEYS = {
    "partition": "a list of joint names (the m dependent joints q2)",
    "reference_q": "a list of n numbers (joint values)",
    "nominal": "a table of the kind's parameters",
    "uncertainty": "a table of parameter deltas",
}

#: The keys of [uncertainty.robot]: the arguments of Robot.perturbed.
ROBOT_KEYS = {
    "link_lengths": "a table {joint = length (m)}",
    "joint_origin_offsets": "a table {joint = delta (m) or [dx, dy, dz]}",
    "mass_scale": "a number or a table {link = scale}",
    "inertia_scale": "a number or a table {link = scale}",
    "payload": "a list [link, mass, [x, y, z]] or a list of them",
}

#: What [uncertainty.robot] expects (in messages).
ROBOT_TABLE = "a table of robot errors (Robot.perturbed arguments)"


def check_robot_errors(reader: TableReader, uncertainty: Mapping) -> dict | None:
    """The checked [uncertainty.robot] table (joint names only with a robot), or ``None``."""
    table = reader.table(uncertainty, "robot", prefix="uncertainty")
    if not table:
        return None
    reader.keys(table, ROBOT_KEYS, "uncertainty.robot")
    robot = reader.robot
    for key in ("link_lengths", "joint_origin_offsets"):
        sub = table.get(key)
        if sub is not None and not isinstance(sub, dict):
            reader.fail(f"uncertainty.robot.{key}", ROBOT_KEYS[key], sub)
        for joint in sub or {}:
            known = robot is None or joint in robot.joint_names
            if not known and not robot.model.existJointName(joint):
                reader.fail(
                    f"uncertainty.robot.{key}.{joint}",
                    f"a joint of robot {robot.name!r} ({format_choices(robot.joint_names)})",
                    joint,
                )
    return table


def true_robot_of(reader: TableReader, uncertainty: Mapping) -> Robot | None:
    """``robot.perturbed(**[uncertainty.robot])``, or ``None`` without that table."""
    table = check_robot_errors(reader, uncertainty)
    if not table:
        return None
    return reader.guard(lambda: reader.robot.perturbed(**table), "uncertainty.robot")


class TableKind:
    """The table protocol's shared part: every kind built from a definition table (a mixin).

    A kind names itself (``kind``), declares its top-level keys (``TABLE_KEYS``, with what each
    expects; ``REFUSED_KEYS``, keys refused with a specific reason) and implements
    :meth:`_read` (check every key; robot-free when ``reader.robot`` is None) and
    :meth:`from_table`. ``check_table`` is ``_read``, then :meth:`_check_sources`, then
    :meth:`normalised`: one check, one copy, for every kind.
    """

    kind: ClassVar[str] = ""
    TABLE_KEYS: ClassVar[dict[str, str]] = {}
    REFUSED_KEYS: ClassVar[dict[str, str]] = {}

    @classmethod
    @abstractmethod
    def _read(cls, reader: TableReader, data: Mapping):
        """Check every key of the table; what :meth:`from_table` builds from (the kind's own)."""

    @classmethod
    @abstractmethod
    def from_table(
        cls,
        reader: TableReader,
        data: Mapping,
        *,
        name: str,
        true_robot: Robot | None = None,
        base_dir=None,
    ) -> UncertainConstraint:
        """The nominal constraint on ``reader.robot`` and the true one, as a pair.

        ``true_robot`` (the plant's robot) replaces [uncertainty.robot] when given.
        """

    @classmethod
    def top_keys(cls) -> dict[str, str]:
        """Every key allowed at the top of the table, with what it expects."""
        return {**DESCRIPTION_KEYS, **cls.TABLE_KEYS}

    @classmethod
    def check_table(cls, reader: TableReader, data: Mapping, base_dir=None) -> dict:
        """Check every key (robot-free when ``reader.robot`` is None); a normalised copy."""
        cls._read(reader, data)
        cls._check_sources(reader, data, base_dir)
        return cls.normalised(data, base_dir)

    @classmethod
    def normalised(cls, data: Mapping, base_dir: Path | None = None) -> dict:
        """A copy of the table that builds the same constraint anywhere (nothing to resolve)."""
        return copy.deepcopy(dict(data))

    @classmethod
    def _check_sources(cls, reader: TableReader, data: Mapping, base_dir) -> None:
        """Check what the table names outside itself (a file, a module): nothing by default."""

    @classmethod
    def _read_top(cls, reader: TableReader, data: Mapping) -> None:
        """The top-level keys known (or refused with their reason); description, robot strings."""
        reader.keys(data, cls.top_keys(), "", cls.REFUSED_KEYS)
        for key in ("description", "robot"):
            reader.string(data, key)

    @staticmethod
    def _pair(
        reader: TableReader,
        nominal,
        partition,
        plant_robot: Robot | None,
        changes: Mapping,
        key: str,
        name: str,
    ) -> UncertainConstraint:
        """The nominal constraint's partition checked (m joints, A2 regular), the true one
        ``nominal.perturbed(robot=plant_robot, **changes)`` (its errors named under ``key``),
        and the pair."""
        if partition is not None and len(partition) != nominal.m:
            reader.fail("partition", f"a list of m = {nominal.m} joint names", partition)
        reader.guard(lambda: nominal.partition, "partition")
        true = reader.guard(lambda: nominal.perturbed(robot=plant_robot, **changes), key)
        return reader.guard(lambda: UncertainConstraint(nominal, true, name=name), "")


class TableDefined(TableKind):
    """A parametric constraint kind built from [nominal] and [uncertainty] (a mixin).

    Class attributes (the kind's schema, ``{key: what it expects}``), besides
    :class:`TableKind`'s ``kind``, ``TABLE_KEYS`` and ``REFUSED_KEYS``:
        NOMINAL_KEYS: the keys of [nominal].
        UNCERTAINTY_KEYS: the keys of [uncertainty] (besides [uncertainty.robot]).
    """

    NOMINAL_KEYS: ClassVar[dict[str, str]] = {}
    UNCERTAINTY_KEYS: ClassVar[dict[str, str]] = {}

    # --- what a kind implements -----------------------------------------------------------------

    @classmethod
    @abstractmethod
    def nominal_arguments(cls, reader: TableReader, data: Mapping, table: Mapping) -> dict:
        """Keyword arguments of the constructor (besides robot, partition, reference_q, name)
        read from the top of the table (``data``) and its [nominal] ``table``."""

    @classmethod
    @abstractmethod
    def delta_arguments(cls, reader: TableReader, table: Mapping, nominal: Mapping) -> dict:
        """Keyword arguments of ``perturbed`` read from [uncertainty] (``nominal``: the
        constructor arguments, e.g. for the size of a joint-space offset)."""

    # --- the table protocol ---------------------------------------------------------------------

    @classmethod
    def top_keys(cls) -> dict[str, str]:
        """Every key allowed at the top of the table, with what it expects."""
        return {**super().top_keys(), **PARAMETRIC_KEYS}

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
        """The nominal constraint on ``reader.robot`` and the true one (module docstring).

        ``true_robot`` (the plant's robot) replaces [uncertainty.robot] when given.
        """
        if "frame" in cls.TABLE_KEYS and isinstance(data, dict) and "frame" in data:
            reader.frame(data)  # first: a file for another robot fails here, most clearly
        args, common, uncertainty, deltas = cls._read(reader, data)
        common["name"] = name
        nominal = reader.guard(lambda: cls(reader.robot, **args, **common), "nominal")
        plant = true_robot if true_robot is not None else true_robot_of(reader, uncertainty)
        partition = common.get("partition")
        return cls._pair(reader, nominal, partition, plant, deltas, "uncertainty", name)

    @classmethod
    def _read(cls, reader: TableReader, data: Mapping):
        """(constructor arguments, common arguments, [uncertainty], perturbed arguments)."""
        cls._read_top(reader, data)
        nominal = reader.table(data, "nominal", required=True)
        uncertainty = reader.table(data, "uncertainty") or {}
        reader.keys(nominal, cls.NOMINAL_KEYS, "nominal")
        reader.keys(uncertainty, {**cls.UNCERTAINTY_KEYS, "robot": ROBOT_TABLE}, "uncertainty")
        common = {"reference_q": reader.reference_q(data)}
        partition = reader.partition(data)
        if partition is not None:
            common["partition"] = partition
        args = cls.nominal_arguments(reader, data, nominal)
        deltas = cls.delta_arguments(reader, uncertainty, args)
        if reader.robot is None:
            check_robot_errors(reader, uncertainty)
        return args, common, uncertainty, deltas
