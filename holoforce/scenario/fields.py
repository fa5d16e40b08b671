"""The typed parts of a scenario: one home for each key's default, allowed values and check.

A scenario part is a frozen dataclass whose fields are declared with :func:`key` (a value
checked by a :class:`Check`) or :func:`part` (a nested part, a sub-table). :class:`Part` reads
and writes such a class from and to its TOML table::

    @dataclass(frozen=True)
    class NoiseSpec(Part):
        q: float | list = key(number_or_numbers(nonneg=True), 0.0, "std of q (rad)")
        force_lowpass_hz: float = key(number(nonneg=True), 0.0, "cut-off (Hz, 0: off)")

    NoiseSpec.from_table({"q": 1e-4}, source="my.toml", prefix="plant.noise.")
    NoiseSpec().to_table()            # {"q": 0.0, "force_lowpass_hz": 0.0}

Errors are :class:`~holoforce.exceptions.ScenarioError` naming the file, the dotted key and
what was expected (the valid keys of a table for an unknown key, the valid values of a
choice). Values are kept as plain TOML data (numbers, strings, lists, tables), deep-copied in
and out, so that ``from_table(to_table(x)) == x`` and a part is never changed behind a user's
back.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import Any, ClassVar, Self

from ..dotted import apply_dotted
from ..exceptions import HoloforceError, ScenarioError, TrajectoryError
from ..signals import signal_from_spec

_MISSING = dataclasses.MISSING


# --- checks ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Check:
    """A predicate on a TOML value and the words for what it expects."""

    test: Callable[[Any], bool]
    expected: str
    #: What a valid value becomes in the part (a choice's enum member); None: kept as it is.
    convert: Callable[[Any], Any] | None = None

    def __call__(self, value: Any) -> bool:
        return bool(self.test(value))


def is_number(v: Any) -> bool:
    """A finite int or float (not a bool)."""
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def is_numbers(v: Any) -> bool:
    """A non-empty list of finite numbers."""
    return isinstance(v, list | tuple) and len(v) > 0 and all(is_number(x) for x in v)


def string() -> Check:
    return Check(lambda v: isinstance(v, str) and bool(v), "a non-empty string")


def strings() -> Check:
    return Check(
        lambda v: isinstance(v, list) and all(isinstance(x, str) for x in v), "a list of strings"
    )


def choice(choices) -> Check:
    """One of ``choices``: a tuple of strings, or a string enum (the value then becomes its
    member)."""
    convert = choices if isinstance(choices, type) and issubclass(choices, StrEnum) else None
    choices = tuple(str(c) for c in choices)
    return Check(
        lambda v: isinstance(v, str) and v in choices, f"one of {list(choices)}", convert
    )


def number(positive: bool = False, nonneg: bool = False) -> Check:
    if positive:
        return Check(lambda v: is_number(v) and v > 0, "a number > 0")
    if nonneg:
        return Check(lambda v: is_number(v) and v >= 0, "a number >= 0")
    return Check(is_number, "a number")


def integer(minimum: int = 0) -> Check:
    return Check(
        lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= minimum,
        f"an integer >= {minimum}",
    )


def boolean() -> Check:
    return Check(lambda v: isinstance(v, bool), "true or false")


def numbers(size: int | None = None) -> Check:
    if size is None:
        return Check(is_numbers, "a non-empty list of numbers")
    return Check(lambda v: is_numbers(v) and len(v) == size, f"a list of {size} numbers")


def number_or_numbers(nonneg: bool = False) -> Check:
    def test(v):
        values = [v] if is_number(v) else v if is_numbers(v) else None
        return values is not None and (not nonneg or all(x >= 0 for x in values))

    sign = "non-negative " if nonneg else ""
    return Check(test, f"a finite {sign}number or a list of them (one per joint)")


def table() -> Check:
    return Check(lambda v: isinstance(v, Mapping), "a table")


def number_table(words: str = "a table {name = number}") -> Check:
    return Check(
        lambda v: isinstance(v, Mapping) and all(is_number(x) for x in v.values()), words
    )


def is_signal(v: Any) -> bool:
    """A signal spec: a number, a list of numbers, or a signal table that builds."""
    if is_number(v) or is_numbers(v):
        return True
    if not isinstance(v, Mapping):
        return False
    try:
        signal_from_spec(dict(v))
    except TrajectoryError:
        return False
    return True


SIGNAL_WORDS = (
    "a signal: a number, a list, or a table {kind = 'sinusoid' | 'polynomial' | 'spline' | "
    "'constant', ...} with that kind's keys"
)


def signal() -> Check:
    return Check(is_signal, SIGNAL_WORDS)


def either(*checks: Check) -> Check:
    return Check(lambda v: any(c(v) for c in checks), " or ".join(c.expected for c in checks))


# --- declaring fields --------------------------------------------------------------------------


def key(check: Check, default: Any = _MISSING, doc: str = "", *, required: bool = False) -> Any:
    """A field holding one TOML value.

    Args:
        check: what the value must be.
        default: its value when the table does not give it (``None``: absent, and left out of
            :meth:`Part.to_table`); a required key has none.
        doc: what the key means, with its unit (shown by ``holoforce`` in error messages).
        required: the table must give it.
    """
    meta = {"check": check, "doc": doc, "required": required}
    if required:
        return dataclasses.field(metadata=meta)
    default = None if default is _MISSING else default
    if isinstance(default, list | dict):
        value = copy.deepcopy(default)
        return dataclasses.field(default_factory=lambda: copy.deepcopy(value), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def part(cls: type[Part], doc: str = "") -> Any:
    """A field holding a nested part (a sub-table, built with its defaults when absent)."""
    return dataclasses.field(default_factory=cls, metadata={"part": cls, "doc": doc})


def record(cls: type, doc: str = "") -> Any:
    """A field holding a record of a lower layer (``Gains``, ``LawOptions``): a sub-table read
    by the record's own ``from_dict`` (its fields, defaults and checks are declared there and
    nowhere else), written back by its ``to_dict``. An error names the record's field
    (``controller.gains.K``) when the record's exception says which (its ``.key``)."""
    return dataclasses.field(default_factory=cls, metadata={"record": cls, "doc": doc})


def required_part(cls: type[Part], doc: str = "") -> Any:
    """A nested part the table must give (it has required keys of its own)."""
    return dataclasses.field(metadata={"part": cls, "doc": doc, "required": True})


# --- the base class -----------------------------------------------------------------------------


class Part:
    """Base of the scenario's frozen parts: :meth:`from_table`, :meth:`to_table`, :meth:`check`.

    Subclasses are frozen dataclasses whose fields use :func:`key` and :func:`part`; they may
    override :meth:`check` for rules that span several keys (it runs after every key passed).
    """

    #: Keys whose value is a free table kept as given (no check of its own keys).
    FREE: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def from_table(cls, table: Mapping[str, Any] | None, source: str = "<scenario>",
                   prefix: str = "") -> Self:  # fmt: skip
        """Check a TOML table and build the part (defaults filled in).

        Args:
            table: the table (``None``: an empty one).
            source: the file, for messages.
            prefix: the table's dotted key with a trailing dot (``"plant.noise."``).

        Raises:
            ScenarioError: an unknown key (the message lists the valid ones), a missing
                required key, or a value that fails its check.
        """
        table = {} if table is None else table
        where = f"[{prefix[:-1]}]" if prefix else "the top level"
        if not isinstance(table, Mapping):
            raise ScenarioError(f"{source}: key {prefix[:-1]!r}: expected a table, got {table!r}")
        fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        names = {_toml_name(f): f for f in fields.values()}
        unknown = sorted(set(table) - set(names))
        if unknown:
            raise ScenarioError(
                f"{source}: unknown key {prefix + unknown[0]!r}; valid keys in {where}: "
                f"{sorted(names)}"
            )
        values = {}
        for name, f in names.items():
            dotted = prefix + name
            sub = f.metadata.get("part")
            if name not in table:
                if f.metadata.get("required"):
                    if sub is not None:
                        values[f.name] = sub.from_table({}, source, dotted + ".")
                        continue
                    raise ScenarioError(
                        f"{source}: missing required key {dotted!r} "
                        f"({f.metadata['check'].expected})"
                    )
                continue
            value = table[name]
            if sub is not None:
                values[f.name] = sub.from_table(value, source, dotted + ".")
                continue
            if "record" in f.metadata:
                values[f.name] = _read_record(f.metadata["record"], value, source, dotted)
                continue
            check: Check = f.metadata["check"]
            if not check(value):
                raise ScenarioError(
                    f"{source}: key {dotted!r}: expected {check.expected}, got {value!r}"
                )
            values[f.name] = _plain(value) if check.convert is None else check.convert(value)
        obj = cls(**values)
        obj.check(source, prefix)
        return obj

    def check(self, source: str, prefix: str) -> None:
        """Rules across keys (a subclass's; the default has none). Raises ScenarioError."""

    def to_table(self) -> dict[str, Any]:
        """The part as a TOML table (absent optional keys left out; deep copies)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if value is None:
                continue
            if isinstance(value, Part):
                out[_toml_name(f)] = value.to_table()
            elif "record" in f.metadata:
                table = value.to_dict()  # unset (None) entries left out, as TOML has no null
                out[_toml_name(f)] = _plain({k: v for k, v in table.items() if v is not None})
            else:
                out[_toml_name(f)] = _plain(value)
        return out

    def error(self, source: str, dotted: str, message: str) -> ScenarioError:
        return ScenarioError(f"{source}: key {dotted!r}: {message}")


def _read_record(cls: type, value: Any, source: str, dotted: str) -> Any:
    """``cls.from_dict(value)``, its errors as ScenarioErrors naming the key."""
    if not isinstance(value, Mapping):
        raise ScenarioError(f"{source}: key {dotted!r}: expected a table, got {value!r}")
    valid = cls.field_names()
    unknown = sorted(set(value) - set(valid))
    if unknown:
        raise ScenarioError(
            f"{source}: unknown key {dotted + '.' + str(unknown[0])!r}; valid keys in "
            f"[{dotted}]: {sorted(valid)}"
        )
    try:
        return cls.from_dict(_plain(value))
    except HoloforceError as exc:
        key = getattr(exc, "key", None)
        where = f"{dotted}.{key}" if key else dotted
        raise ScenarioError(f"{source}: key {where!r}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{source}: key {dotted!r}: {exc}") from None


def _toml_name(f: dataclasses.Field) -> str:
    """The field's key in TOML (``lambda_`` is ``lambda``)."""
    return f.metadata.get("toml", f.name.rstrip("_"))


def _plain(value: Any) -> Any:
    """Plain TOML data: tables as dicts, lists as lists, deep-copied."""
    if isinstance(value, StrEnum):
        return str(value)
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist") and hasattr(value, "dtype"):  # a resolved record's array
        return value.tolist()
    return copy.deepcopy(value)


def check_values(
    cls: type[Part], values: Mapping[str, Any], error: type[Exception], what: str
) -> None:
    """Check ``values`` by the checks of ``cls``'s keys (a runtime class built without a
    scenario: the rule is declared once, on the key, as its default is: a runtime class's
    default is the part's, ``FrictionSpec.stick_velocity``).

    Raises:
        error: ``"<what> <key> must be <expected>, got <value>"`` for the first that fails.
    """
    fields = {_toml_name(f): f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    for name, value in values.items():
        check: Check = fields[name].metadata["check"]
        plain = value.tolist() if hasattr(value, "tolist") else value
        if not check(plain):
            raise error(f"{what} {name} must be {check.expected}, got {value!r}")


def field_docs(cls: type[Part], prefix: str = "") -> dict[str, str]:
    """``{dotted key: what it expects (its doc)}`` for a part and its nested parts."""
    out: dict[str, str] = {}
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        name = prefix + _toml_name(f)
        sub = f.metadata.get("part")
        if sub is not None:
            out.update(field_docs(sub, name + "."))
            continue
        if "check" not in f.metadata:  # a plain field (ConstraintSpec's): no documented key
            continue
        doc = f.metadata.get("doc", "")
        if "record" in f.metadata:
            expected = "a table"
        elif f.metadata.get("check") is None:  # a free table: its kind checks its keys
            out[name] = doc
            continue
        else:
            expected = f.metadata["check"].expected
        out[name] = f"{expected}; {doc}" if doc else expected
    return out


# --- dotted overrides -----------------------------------------------------------------------


def apply_overrides(data: Mapping, overrides: Mapping[str, Any], source: str) -> dict:
    """A deep copy of ``data`` (plain TOML data) with ``{"a.b.c": value}`` set."""
    return _plain(apply_dotted(data, overrides, source, ScenarioError))
