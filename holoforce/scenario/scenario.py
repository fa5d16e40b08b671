"""A scenario: everything one run needs, as one validated, frozen object.

A scenario file (TOML; ``examples/*.toml``) has one table per part::

    [scenario]    name, description                       ScenarioInfo
    [robot]       the nominal robot and its regressor      RobotSpec
    [constraint]  φ(q, t) = 0, nominal and true             ConstraintSpec
    [plant]       how the true plant differs                PlantSpec
    [desired]     q1d(t) and λd(t)                           DesiredSpec
    [controller]  the law, gains and options                ControllerSpec
    [simulation]  duration, step, rate, integrator, ...     SimulationSpec
    [sweep]       aliases for ``holoforce sweep --vary``    SweepDefaults

:meth:`Scenario.load` reads a file (or a name in the project's ``examples/``), applies dotted
overrides (``{"plant.friction.viscous": 0.3}``: ``--set``, sweeps and ``overrides=`` of the
Python API all act on these keys) and validates everything once; errors name the file, the
dotted key and what is valid. :meth:`Scenario.to_table` is the validated content, defaults
filled in, that a run stores in its log; :meth:`Scenario.from_log` reads it back, the one way
to rebuild a run.
"""

from __future__ import annotations

import dataclasses
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..dotted import get_dotted
from ..exceptions import LogError, ScenarioError, UntrustedCodeError
from ..resources import data_dir
from .constraint import ConstraintSpec, code_of_table
from .controller import ControllerSpec
from .desired import DesiredSpec
from .fields import Check, Part, apply_overrides, integer, key, number, string
from .plant import PlantSpec
from .robot import RobotSpec
from .simulation import SimulationSpec
from .uncertainty_set import UncertaintySetSpec

#: The name of the scenario ``holoforce run`` uses without an argument.
DEFAULT_SCENARIO_NAME = "paper_two_link"


@dataclass(frozen=True, kw_only=True)
class ScenarioInfo(Part):
    """``[scenario]``: the run's name (its default output folder) and a description."""

    name: str = key(string(), doc="the scenario's name", required=True)
    description: str = key(Check(lambda v: isinstance(v, str), "a string"), "", "free text")


_ALIASES = Check(
    lambda v: isinstance(v, Mapping)
    and all(isinstance(x, str) and x.strip() for x in v.values()),
    "a table {short name = 'dotted.scenario.key'}",
)


@dataclass(frozen=True, kw_only=True)
class SweepDefaults(Part):
    """``[sweep]``: ``aliases``, short names for dotted keys (``plant.l1``) in ``--vary``, and
    the largest sweep that starts without ``--allow-large``."""

    aliases: dict = key(_ALIASES, {}, "short names for --vary and --set")
    max_cases: int = key(integer(1), 100_000, "most cases of a sweep (more: --allow-large)")
    max_hours: float = key(
        number(positive=True), 24.0, "longest estimated sweep wall time (h; more: --allow-large)"
    )
    max_workers: int = key(
        integer(0), 0, "most local worker processes (0: the cores of this machine)"
    )


#: The scenario's tables and the part that reads each.
SECTIONS: dict[str, type[Part]] = {
    "scenario": ScenarioInfo,
    "robot": RobotSpec,
    "constraint": ConstraintSpec,
    "plant": PlantSpec,
    "desired": DesiredSpec,
    "controller": ControllerSpec,
    "simulation": SimulationSpec,
    "sweep": SweepDefaults,
    "uncertainty_set": UncertaintySetSpec,
}


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A validated scenario (see the module docstring).

    Attributes:
        info, robot, constraint, plant, desired, controller, simulation, sweep: the parts.
        source: where it came from, for messages (the file, or ``"<scenario>"``).
        path: the file (``None`` for one built from a table).
        text: the file's text as read (``""`` without a file).
        overrides: the dotted-key overrides applied on top of the file's tables.
        base_dir: the folder relative paths in it are resolved against (the file's).
    """

    info: ScenarioInfo
    robot: RobotSpec
    constraint: ConstraintSpec
    plant: PlantSpec
    desired: DesiredSpec
    controller: ControllerSpec
    simulation: SimulationSpec = field(default_factory=SimulationSpec)
    sweep: SweepDefaults = field(default_factory=SweepDefaults)
    uncertainty_set: UncertaintySetSpec = field(default_factory=UncertaintySetSpec)
    source: str = "<scenario>"
    path: Path | None = None
    text: str = ""
    overrides: dict = field(default_factory=dict)
    base_dir: str | None = None

    # --- construction -----------------------------------------------------------------------

    @classmethod
    def load(
        cls, path: str | Path | None = None, overrides: Mapping[str, Any] | None = None
    ) -> Scenario:
        """Read and validate a scenario file, or a name in the project's ``examples/``.

        Raises:
            ScenarioError: no such file, invalid TOML, an unknown key, a missing required key
                or a value of the wrong type (the message names the file and the dotted key).
        """
        file = scenario_path(path)
        try:
            text = file.read_text(encoding="utf-8")
        except OSError as exc:
            raise ScenarioError(f"cannot read scenario {file}: {exc}") from None
        try:
            table = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"{file}: not valid TOML: {exc}") from None
        return cls.from_table(
            table, source=str(file), base_dir=file.parent, overrides=overrides, path=file,
            text=text,
        )  # fmt: skip

    @classmethod
    def from_table(
        cls,
        table: Mapping[str, Any],
        source: str = "<scenario>",
        base_dir: str | Path | None = None,
        overrides: Mapping[str, Any] | None = None,
        *,
        path: Path | None = None,
        text: str = "",
    ) -> Scenario:
        """A scenario from nested tables (as a TOML file gives them), ``overrides`` applied."""
        if not isinstance(table, Mapping):
            raise ScenarioError(f"{source}: a scenario must be a table, got {table!r}")
        raw = apply_overrides(table, overrides or {}, source)
        unknown = sorted(set(raw) - set(SECTIONS))
        if unknown:
            raise ScenarioError(
                f"{source}: unknown key {unknown[0]!r}; valid keys in the top level: "
                f"{sorted(SECTIONS)}"
            )
        base = None if base_dir is None else str(Path(base_dir).resolve())
        return cls(
            **_parts(raw, SECTIONS, source, base), source=source, path=path, text=text,
            overrides=dict(overrides or {}), base_dir=base,
        )  # fmt: skip

    @classmethod
    def from_log(cls, log, trust_code: bool | None = None) -> Scenario:
        """The scenario of a logged run (``log.meta["scenario"]``), to rebuild the run.

        A log is data: a scenario that names Python code (a ``kind = "python"`` constraint's
        factory) is read back only if ``trust_code`` (default: the log's own ``trust_code``,
        true for a log made in this process, false for one read by ``Log.load``), since
        reading it back imports that code.

        Raises:
            UntrustedCodeError: the scenario names code and it is not trusted (names the file).
            LogError: the log has no scenario, or it cannot be read back.
        """
        meta = getattr(log, "meta", None)
        meta = meta if isinstance(meta, Mapping) else {}
        table = meta.get("scenario")
        if not isinstance(table, Mapping) or "robot" not in table:
            raise LogError(
                "the log's metadata holds no scenario to rebuild the run from (a run assembled "
                "by hand: pass its robot and constraint to the output functions)"
            )
        source = meta.get("scenario_path") or "<log>"
        base = meta.get("scenario_base_dir")
        trusted = getattr(log, "trust_code", False) if trust_code is None else trust_code
        code = code_of_table(table.get("constraint"), base)
        if code and not trusted:
            raise UntrustedCodeError(
                f"rebuilding this run from its log would import and run {', '.join(code)} "
                "(the scenario's constraint.factory): a log is data, so holoforce does not run "
                "the code it names. If you trust that file, pass --trust-code "
                "(Log.load(path, trust_code=True) or Scenario.from_log(log, trust_code=True))"
            )
        try:
            return cls.from_table(table, source=f"{source} (from the log)", base_dir=base)
        except ScenarioError as exc:
            raise LogError(f"the log's scenario cannot be read back: {exc}") from None

    def with_overrides(self, overrides: Mapping[str, Any] | None) -> Scenario:
        """A new scenario with more dotted-key overrides (validated again).

        Only the sections the keys reach are read again (``plant.friction.viscous`` reads
        ``[plant]`` anew); the others are this scenario's own parts, unchanged — what reading
        the whole table again would give, at a fraction of the cost (a sweep's every case).
        """
        if not overrides:
            return self
        touched = {str(key).split(".", 1)[0] for key in overrides}
        if not touched <= set(SECTIONS):  # an unknown top-level key: the whole table says so
            return Scenario.from_table(
                self.to_table(), self.source, self.base_dir, overrides, path=self.path,
                text=self.text,
            )  # fmt: skip
        names = [name for name in SECTIONS if name in touched]
        own = {name: self._part(name).to_table() for name in names}
        raw = apply_overrides(own, overrides, self.source)
        parts = _parts(raw, {name: SECTIONS[name] for name in names}, self.source, self.base_dir)
        return dataclasses.replace(self, **parts, overrides={**self.overrides, **dict(overrides)})

    def _part(self, section: str) -> Part:
        """The part that reads the table ``section`` (``[scenario]`` is :attr:`info`)."""
        return getattr(self, _attribute(section))

    # --- reading ----------------------------------------------------------------------------

    @property
    def name(self) -> str:
        return self.info.name

    @property
    def folder_name(self) -> str:
        """The run's default folder under ``runs/``: its name as one safe path component.

        Characters other than letters, digits, ``.``, ``_`` and ``-`` become ``_`` and leading
        dots are dropped. A name that is a path (``/``, ``\\``, ``..``) is refused: a shared
        scenario file must not decide where files land outside ``runs/``.

        Raises:
            ScenarioError: the name is a path (give ``--out DIR``, or a plain name).
        """
        name = self.info.name
        if "/" in name or "\\" in name or name.strip() in (".", ".."):
            raise self.error(
                "scenario.name",
                f"{name!r} is a path; the default output is runs/<name>, so the name must be a "
                "plain name (letters, digits, '.', '_', '-'): rename it or give --out DIR",
            )
        safe = re.sub(r"[^A-Za-z0-9._-]", "_", name).lstrip(".")
        return safe or "run"

    def to_table(self) -> dict[str, Any]:
        """The validated content, defaults filled in (JSON- and TOML-serialisable)."""
        parts = {
            "scenario": self.info, "robot": self.robot, "constraint": self.constraint,
            "plant": self.plant, "desired": self.desired, "controller": self.controller,
            "simulation": self.simulation, "sweep": self.sweep,
            "uncertainty_set": self.uncertainty_set,
        }  # fmt: skip
        return {name: p.to_table() for name, p in parts.items()}

    def get(self, dotted: str, default: Any = None) -> Any:
        """The value at a dotted key of :meth:`to_table` (``"plant.friction.viscous"``)."""
        return get_dotted(self.to_table(), dotted, default)

    def error(self, dotted: str, message: str) -> ScenarioError:
        """A :class:`ScenarioError` naming this scenario's file and ``dotted`` key."""
        return ScenarioError(f"{self.source}: key {dotted!r}: {message}")


def _attribute(section: str) -> str:
    """The Scenario field of a table: its name, but ``info`` for ``[scenario]``."""
    return "info" if section == "scenario" else section


def _parts(raw: Mapping, sections: Mapping[str, type[Part]], source: str, base: str | None):
    """The parts of ``sections`` read from their tables in ``raw`` (missing: defaults)."""
    parts: dict[str, Any] = {}
    for name, part_cls in sections.items():
        sub = raw.get(name, {})
        if part_cls is ConstraintSpec:
            parts["constraint"] = ConstraintSpec.from_table(sub, source, "constraint.", base)
        else:
            parts[_attribute(name)] = part_cls.from_table(sub, source, name + ".")
    return parts


# --- finding scenario files ------------------------------------------------------------------


def examples_dir() -> Path:
    """The project's example scenarios (installed with the package)."""
    return data_dir("examples")


def available_scenarios() -> list[str]:
    """Names of the example scenarios (file stems in ``examples/``)."""
    folder = examples_dir()
    return sorted(p.stem for p in folder.glob("*.toml")) if folder.is_dir() else []


def scenario_path(path: str | Path | None) -> Path:
    """The file of a scenario: a path, or ``examples/<name>.toml``; default the paper's."""
    if path is None:
        path = DEFAULT_SCENARIO_NAME
    p = Path(path)
    if p.is_file():
        return p
    candidate = examples_dir() / f"{p.name}.toml"
    if p.suffix != ".toml" and len(p.parts) == 1 and candidate.is_file():
        return candidate
    raise ScenarioError(
        f"scenario file not found: {p} (nor examples/{p.name}.toml); examples: "
        f"{available_scenarios()}"
    )


def load_scenario(
    path: str | Path | None = None, overrides: Mapping[str, Any] | None = None
) -> Scenario:
    """:meth:`Scenario.load` (a file, a name in ``examples/``, default the paper's example)."""
    return Scenario.load(path, overrides)


def parse_override(text: str) -> tuple[str, Any]:
    """``"KEY=VALUE"`` (VALUE a TOML literal, or a bare string) as ``(key, value)``."""
    dotted, sep, value = text.partition("=")
    dotted, value = dotted.strip(), value.strip()
    if not sep or not dotted or not value:
        raise ScenarioError(f"an override must look like KEY=VALUE, got {text!r}")
    try:
        return dotted, tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        return dotted, value
