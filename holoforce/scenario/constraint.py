"""``[constraint]``: the holonomic constraint φ(q, t) = 0, nominal (the controller's) and true.

Two forms, one table:

* a **named definition**: ``name`` is a file stem in the project's ``constraints/`` or a path
  to a constraint TOML (relative to the scenario's folder), with optional ``overrides``, a
  table of the definition's keys changed for this scenario (``overrides.uncertainty.offset``);
* an **inline definition**: the keys a constraint TOML has, ``kind`` first, e.g. a user's own
  φ as ``kind = "python"``, ``factory = "my_phi.py:make"`` (relative to the scenario's folder)
  and ``[constraint.params]``.

The definition's own keys are checked by the constraint kind that reads them (the registry of
:mod:`holoforce.constraints`), without a robot, when the scenario is loaded; what needs the
robot (frames, joint names) when it is built.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Self

from ..exceptions import HoloforceError, ScenarioError
from .fields import Part, _plain


def flatten(table: Mapping, prefix: str = "") -> dict:
    """Nested override tables as dotted keys (a signal table, with ``kind``, stays whole)."""
    out = {}
    for k, v in table.items():
        if isinstance(v, Mapping) and v and "kind" not in v:
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


@dataclass(frozen=True, kw_only=True)
class ConstraintSpec(Part):
    """``[constraint]``: a named definition with overrides, or an inline definition."""

    name: str | None = None
    overrides: dict = field(default_factory=dict)
    definition: dict | None = None
    base_dir: str | None = None  #: the scenario's folder (relative paths are resolved there)

    @classmethod
    def from_table(cls, table: Mapping[str, Any] | None, source: str = "<scenario>",
                   prefix: str = "", base_dir: str | Path | None = None) -> Self:  # fmt: skip
        where = prefix[:-1] or "constraint"
        if not isinstance(table, Mapping):
            raise ScenarioError(f"{source}: key {where!r}: expected a table, got {table!r}")
        base = None if base_dir is None else str(Path(base_dir).resolve())
        if "kind" in table:
            if "name" in table or "overrides" in table:
                bad = "name" if "name" in table else "overrides"
                raise ScenarioError(
                    f"{source}: key {prefix + bad!r}: an inline definition (with 'kind') takes "
                    "the definition's keys; 'name' and 'overrides' belong to a named definition"
                )
            from ..constraints import check_definition

            try:
                definition = check_definition(_plain(table), source, base_dir=base)
            except HoloforceError as exc:
                raise ScenarioError(f"{source}: [{where}]: {exc}") from None
            return cls(definition=definition, base_dir=base)
        unknown = sorted(set(table) - {"name", "overrides"})
        if unknown:
            raise ScenarioError(
                f"{source}: unknown key {prefix + unknown[0]!r}; valid keys in [{where}]: "
                "['name', 'overrides'] for a named definition, or 'kind' and that kind's keys "
                "for an inline one"
            )
        name = table.get("name")
        if not isinstance(name, str) or not name:
            raise ScenarioError(
                f"{source}: missing required key {prefix + 'name'!r} (a constraint name in "
                "constraints/ or a path to a constraint TOML), or give an inline definition "
                "with 'kind'"
            )
        overrides = table.get("overrides", {})
        if not isinstance(overrides, Mapping):
            raise ScenarioError(
                f"{source}: key {prefix + 'overrides'!r}: expected a table, got {overrides!r}"
            )
        return cls(name=_resolve_name(name, base), overrides=_plain(overrides), base_dir=base)

    def to_table(self) -> dict[str, Any]:
        if self.definition is not None:
            return _plain(self.definition)
        return {"name": self.name, "overrides": _plain(self.overrides)}

    @property
    def label(self) -> str:
        """A short name: the definition's name, or the inline kind."""
        if self.name is not None:
            return Path(self.name).stem if self.name.endswith(".toml") else self.name
        return f"{self.definition.get('kind')}_constraint" if self.definition else "constraint"

    def dotted_overrides(self) -> dict[str, Any]:
        """The overrides of a named definition as dotted keys."""
        return flatten(self.overrides)


def code_of_table(table: Any, base_dir: str | Path | None = None) -> list[str]:
    """The Python code a ``[constraint]`` table would import and run, found without running
    it: the ``factory`` (``FILE.py:FUNCTION`` made absolute, or ``module:FUNCTION``) of a
    ``kind = "python"`` definition, inline or in the named constraint TOML (read as data, with
    the table's overrides). ``[]`` for the built-in kinds."""
    if not isinstance(table, Mapping):
        return []
    base = Path(base_dir) if base_dir else Path.cwd()
    definition, folder = table, base
    if "kind" not in table and isinstance(table.get("name"), str):
        import tomllib

        from ..constraints.loader import apply_overrides, constraint_path

        try:
            path = constraint_path(table["name"], base)
            definition = tomllib.loads(path.read_text())
            overrides = flatten(table.get("overrides") or {})
            definition = apply_overrides(definition, overrides, path) if overrides else definition
        except (HoloforceError, OSError, ValueError):
            return []  # a definition that cannot be read imports nothing (it fails to load)
        folder = path.parent
    factory = definition.get("factory") if definition.get("kind") == "python" else None
    if not isinstance(factory, str):
        return []  # no factory: the definition is refused before anything is imported
    target, _, function = factory.rpartition(":")
    if target.endswith(".py"):
        file = Path(target).expanduser()
        return [f"{(file if file.is_absolute() else folder / file).resolve()}:{function}"]
    return [factory]


def _resolve_name(name: str, base_dir: str | None) -> str:
    """A path relative to the scenario's folder made absolute; a name left as it is."""
    path = Path(name)
    if base_dir is not None and (path.suffix == ".toml" or len(path.parts) > 1):
        candidate = path if path.is_absolute() else Path(base_dir) / path
        if candidate.is_file():
            return str(candidate.resolve())
    if path.suffix == ".toml" and path.is_file():
        return str(path.resolve())
    return name
