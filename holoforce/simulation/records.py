"""The typed part of a log's metadata: the records a run was built from (``meta["records"]``).

A run stores, beside its scenario table, the resolved records of its parts
(rfc/0017-resolved-records.md): the law (:class:`~holoforce.control.record.LawRecord`: every
gain at full size, every option), the joint friction resolved per joint
(:class:`~holoforce.scenario.plant.FrictionSpec`), the run (:class:`~holoforce.scenario.
simulation.SimulationSpec`), the scenario's name and the parameter names. Readers (plots,
report, view) take them from :meth:`RunRecords.from_meta`, typed, and guess nothing.

The table carries a ``format`` number. A log without ``records`` (written before them, or
assembled by hand) reads as empty records; a log whose records have another format is refused
with :class:`~holoforce.exceptions.LogError` naming both numbers.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control.record import LawRecord
from ..exceptions import HoloforceError, LogError
from ..scenario.plant import FrictionSpec
from ..scenario.simulation import SimulationSpec

#: The version of ``meta["records"]`` this holoforce writes and reads.
RECORDS_FORMAT = 1


@dataclass(frozen=True)
class RunRecords:
    """The records of one run (all optional: a hand-made log may give only some).

    Attributes:
        name: the scenario's name ("" when unknown): the run's title.
        law: the resolved law, None for a controller without a record.
        run: the ``[simulation]`` record (step, duration, guards...).
        friction: the joint friction, one value per joint.
        parameter_names: the names of θ (the parameterisation's), () when unknown.
    """

    name: str = ""
    law: LawRecord | None = None
    run: SimulationSpec | None = None
    friction: FrictionSpec | None = None
    parameter_names: tuple[str, ...] = ()

    @property
    def theta_bounds(self) -> np.ndarray | None:
        """The projection bounds M_i of (10)–(11) (None without a law, or with r = 0)."""
        if self.law is None or self.law.gains.M is None or not len(self.law.gains.M):
            return None
        return self.law.gains.M

    @property
    def max_residual(self) -> float | None:
        """The run's tolerance on |φ| (``simulation.max_residual``), None when unknown."""
        return None if self.run is None else float(self.run.max_residual)

    def to_table(self) -> dict[str, Any]:
        """Plain JSON data (what ``meta["records"]`` holds)."""
        return {
            "format": RECORDS_FORMAT,
            "name": self.name,
            "law": None if self.law is None else self.law.to_table(),
            "run": None if self.run is None else self.run.to_table(),
            "friction": None if self.friction is None else self.friction.to_table(),
            "parameter_names": list(self.parameter_names),
        }

    @classmethod
    def from_meta(cls, meta: Mapping[str, Any] | None) -> RunRecords:
        """The records of a log's ``meta`` (empty ones when it has none).

        Raises:
            LogError: the records have another format, or do not read back.
        """
        table = (meta or {}).get("records")
        if table is None:
            return cls()
        if not isinstance(table, Mapping) or table.get("format") != RECORDS_FORMAT:
            found = table.get("format") if isinstance(table, Mapping) else type(table).__name__
            raise LogError(
                f"the log's records have format {found!r}; this holoforce reads format "
                f"{RECORDS_FORMAT} (a log written by another version: run the scenario again)"
            )
        try:
            law, run, friction = table.get("law"), table.get("run"), table.get("friction")
            return cls(
                name=str(table.get("name") or ""),
                law=None if law is None else LawRecord.from_table(law),
                run=None if run is None else SimulationSpec.from_table(run, "<log>", "simulation."),
                friction=None if friction is None
                else FrictionSpec.from_table(friction, "<log>", "plant.friction."),
                parameter_names=tuple(str(x) for x in table.get("parameter_names") or ()),
            )  # fmt: skip
        except HoloforceError as exc:
            raise LogError(f"the log's records cannot be read back: {exc}") from None
