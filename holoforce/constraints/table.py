"""Checked reads of a definition table (TOML content): every error names the file and the key.

A :class:`TableReader` reads typed values out of nested dicts: numbers, vectors, directions,
matrices, signals, frame and joint names. A failed read raises
:class:`~holoforce.exceptions.ConstraintDefinitionError` saying ``<file>: key '<dotted.key>':
expected <what>, got <value>``. Without a robot (``robot=None``, the robot-free check of
:func:`~holoforce.constraints.loader.check_definition`) the reads that need one (frame and joint
names, the size of ``reference_q``, the columns of a joint-space matrix) check the types only.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping

import numpy as np

from ..exceptions import (
    ConstraintDefinitionError,
    HoloforceError,
    UnknownFrameError,
    format_choices,
)
from ..robot import Robot
from ..signals import Signal
from .geometry import MIN_NORM
from .motion import Motion

#: What a signal key expects (in messages).
SIGNAL = "a number or a signal table {kind = 'sinusoid' | 'polynomial' | 'spline' | 'constant'}"


def is_number(x) -> bool:
    """A real number that is not a bool (TOML's and NumPy's ints and floats)."""
    return isinstance(x, numbers.Real) and not isinstance(x, bool | np.bool_)


def full_key(key: str, prefix: str) -> str:
    """``prefix.key`` (or ``key`` at the top level)."""
    return f"{prefix}.{key}" if prefix else key


class TableReader:
    """Type checks that name the file (``source``) and the key.

    Args:
        source: the file (or ``"<dict>"``) named in every message.
        robot: the robot the definition is built on, or ``None`` for a robot-free check.
    """

    def __init__(self, source: str, robot: Robot | None = None) -> None:
        self.source = source
        self.robot = robot

    @property
    def nv(self) -> int | None:
        """The robot's number of joints n (``None`` without a robot)."""
        return None if self.robot is None else self.robot.nv

    # --- failing -----------------------------------------------------------------------------

    def fail(self, key: str, expected: str, got=None):
        got_text = "" if got is None else f", got {got!r}"
        raise ConstraintDefinitionError(
            f"{self.source}: key {key!r}: expected {expected}{got_text}"
        )

    def missing(self, key: str, prefix: str, expected: str):
        raise ConstraintDefinitionError(
            f"{self.source}: missing key {full_key(key, prefix)!r}: expected {expected}"
        )

    def present(self, data, key: str, prefix: str, required: bool, expected: str) -> bool:
        """Whether ``key`` is in ``data``; a missing ``required`` one is refused."""
        if required and key not in data:
            self.missing(key, prefix, expected)
        return key in data

    def guard(self, build, key: str):
        """Run a constructor; re-raise its errors with the file (and key) in front."""
        try:
            return build()
        except HoloforceError as exc:  # e.g. RobotModelError from Robot.perturbed
            where = f"key {key!r}: " if key else ""
            raise ConstraintDefinitionError(f"{self.source}: {where}{exc}") from exc

    # --- tables and keys ---------------------------------------------------------------------

    def keys(self, table, allowed: Mapping[str, str], prefix: str, refused=None) -> None:
        """Every key of ``table`` is in ``allowed`` ({key: what it expects}).

        ``refused`` ({key: why}) gives a specific message for a key that a kind refuses.
        """
        if not isinstance(table, dict):
            self.fail(prefix, "a table", table)
        for key in table:
            full = full_key(key, prefix)
            if refused and key in refused:
                self.fail(full, refused[key], table[key])
            if key not in allowed:
                expected = "one of " + ", ".join(f"{k} ({what})" for k, what in allowed.items())
                raise ConstraintDefinitionError(
                    f"{self.source}: unknown key {full!r}; expected {expected}"
                )

    def table(self, data, key: str, required: bool = False, prefix: str = ""):
        if not self.present(data, key, prefix, required, "a table"):
            return None
        value = data[key]
        if not isinstance(value, dict):
            self.fail(full_key(key, prefix), "a table", value)
        return value

    # --- scalars -----------------------------------------------------------------------------

    def string(self, data, key: str, prefix: str = "", required: bool = False):
        if not self.present(data, key, prefix, required, "a string"):
            return None
        if not isinstance(data[key], str):
            self.fail(full_key(key, prefix), "a string", data[key])
        return data[key]

    def choice(self, data, key: str, choices, required: bool = False, note: str = ""):
        value = self.string(data, key, required=required)
        if value is not None and value not in choices:
            self.fail(key, f"one of {list(choices)}{note}", value)
        return value

    def number(self, data, key: str, prefix: str = "", required: bool = False):
        if not self.present(data, key, prefix, required, "a number"):
            return None
        value = data[key]
        if not is_number(value):
            self.fail(full_key(key, prefix), "a number", value)
        if not math.isfinite(value):
            self.fail(full_key(key, prefix), "a finite number", value)
        return float(value)

    # --- arrays ------------------------------------------------------------------------------

    def vector(self, data, key: str, size: int | None, prefix: str = "", required: bool = False):
        """A finite float vector of ``size`` numbers (any size ≥ 1 when ``size`` is None)."""
        what = "a list of numbers" if size is None else f"a list of {size} numbers"
        if not self.present(data, key, prefix, required, what):
            return None
        value = data[key]
        full = full_key(key, prefix)
        if isinstance(value, np.ndarray):  # from overrides
            value = value.tolist()
        if (
            not isinstance(value, list | tuple)
            or (len(value) != size if size is not None else not value)
            or not all(is_number(x) for x in value)
        ):
            self.fail(full, what, value)
        arr = np.array(value, dtype=float)
        if not np.isfinite(arr).all():
            self.fail(full, what.replace("numbers", "finite numbers"), value)
        return arr

    def direction(self, data, key: str, prefix: str, required: bool = False):
        arr = self.vector(data, key, 3, prefix=prefix, required=required)
        if arr is not None and np.linalg.norm(arr) < MIN_NORM:
            raise ConstraintDefinitionError(
                f"{self.source}: key {full_key(key, prefix)!r}: singular normal/direction "
                f"{data[key]!r}; expected a non-zero list of 3 numbers"
            )
        return arr

    def matrix(self, data, key: str, prefix: str = "nominal"):
        """An m×n matrix (n = the robot's joints; rows of any equal length without a robot)."""
        n = self.nv
        cols = "n" if n is None else str(n)
        what = f"an m×{cols} list of lists of numbers"
        full = full_key(key, prefix)
        self.present(data, key, prefix, True, what)
        value = data[key]
        if isinstance(value, np.ndarray):  # from overrides
            value = value.tolist()
        rows = value if isinstance(value, list | tuple) else []
        width = n if n is not None else (len(rows[0]) if rows and _is_row(rows[0]) else -1)
        ok = bool(rows) and all(
            _is_row(row) and len(row) == width and all(is_number(x) for x in row) for row in rows
        )
        if not ok:
            note = "" if n is None else f" (n = {n} joints)"
            self.fail(full, f"{what}{note}", value)
        return np.array(value, dtype=float)

    def signal(self, data, key: str, size: int | None, prefix: str):
        """A :class:`Signal` of ``size`` entries (``None`` when absent; types only if no size)."""
        if key not in data:
            return None
        value = data[key]
        full = full_key(key, prefix)
        if not (is_number(value) or isinstance(value, list | tuple | dict | Signal | np.ndarray)):
            self.fail(full, SIGNAL, value)
        try:
            return Motion(value, size, full).signal if size is not None else value
        except ConstraintDefinitionError as exc:
            raise ConstraintDefinitionError(
                f"{self.source}: key {full!r}: expected {SIGNAL} of size {size}: {exc}"
            ) from None

    # --- robot names -------------------------------------------------------------------------

    def reference_q(self, data):
        if "reference_q" not in data:
            return None
        robot = self.robot
        if robot is None:
            return self.vector(data, "reference_q", None)
        value = data["reference_q"]
        if not isinstance(value, list) or len(value) != robot.nq:
            written_for = data.get("robot")
            note = f"; the file is written for robot {written_for!r}" if written_for else ""
            self.fail(
                "reference_q",
                f"a list of {robot.nq} numbers (robot {robot.name!r} has {robot.nq} joints{note})",
                value,
            )
        return self.vector(data, "reference_q", robot.nq)

    def frame(self, data) -> str:
        frame = self.string(data, "frame", required=True)
        if self.robot is None:
            return frame
        try:
            self.robot.frame_id(frame)
        except UnknownFrameError:
            written_for = data.get("robot")
            note = f" (the file is written for robot {written_for!r})" if written_for else ""
            raise ConstraintDefinitionError(
                f"{self.source}: key 'frame': expected a frame of robot {self.robot.name!r}"
                f"{note}, got {frame!r}; its frames are "
                f"{format_choices(self.robot.frame_names, limit=500)}"
            ) from None
        return frame

    def partition(self, data):
        if "partition" not in data:
            return None
        value = data["partition"]
        if not isinstance(value, list) or not value or not all(isinstance(j, str) for j in value):
            self.fail("partition", "a non-empty list of joint names (strings)", value)
        if len(set(value)) != len(value):
            self.fail("partition", "distinct joint names", value)
        if self.robot is not None:
            names = self.robot.joint_names
            for joint in value:
                if joint not in names:
                    self.fail(
                        "partition",
                        f"joint names of robot {self.robot.name!r} ({format_choices(names)})",
                        joint,
                    )
        return list(value)


def _is_row(row) -> bool:
    return isinstance(row, list | tuple) and len(row) > 0
