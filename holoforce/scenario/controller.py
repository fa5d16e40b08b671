"""``[controller]``: which law, its gains and its options (the reconstruction choices)."""

from __future__ import annotations

from dataclasses import dataclass

from ..control.factory import CONTROLLER_KINDS
from ..control.force_extension import FORCE_EXTENSIONS
from ..control.gains import Gains
from ..control.options import ForceExtension, LawOptions
from ..exceptions import ScenarioError
from .fields import Part, choice, key, record


@dataclass(frozen=True, kw_only=True)
class ControllerSpec(Part):
    """``[controller]``: ``kind`` (``"paper"``, the law (9)–(13) with (5); or a baseline),
    ``gains`` (a :class:`~holoforce.control.gains.Gains`, its fields the keys of
    ``[controller.gains]``) and ``options`` (a :class:`~holoforce.control.options.LawOptions`,
    ``[controller.options]``). Both records declare their own defaults and checks; their
    sizes are checked when the law is resolved on its robot
    (:class:`~holoforce.control.record.LawRecord`). ``force_extension`` goes beyond the paper:
    ``"none"`` (its law exactly), ``"integral"``, ``"composite"`` or ``"normal_adaptive"``
    (:mod:`holoforce.control.force_extension`); the law reads it as
    :attr:`LawOptions.force_extension` (:meth:`law_options`)."""

    kind: str = key(choice(CONTROLLER_KINDS), doc="the controller", required=True)
    gains: Gains = record(Gains, "the gains (Gains fields)")
    options: LawOptions = record(LawOptions, "the reconstruction choices (LawOptions fields)")
    force_extension: ForceExtension = key(
        choice(ForceExtension), LawOptions.force_extension,
        "the force loop beyond the paper: none (the paper's law), integral, composite, "
        "normal_adaptive",
    )  # fmt: skip

    def law_options(self) -> LawOptions:
        """The law's options: ``options`` with ``force_extension`` set."""
        return self.options.replace(force_extension=self.force_extension)

    def check(self, source: str, prefix: str) -> None:
        if self.options.force_extension != "none":
            raise ScenarioError(
                f"{source}: key {prefix + 'options.force_extension'!r}: set it as "
                f"{prefix + 'force_extension'!r} (one of {list(FORCE_EXTENSIONS)})"
            )

    def to_table(self) -> dict:
        """The table, ``options`` without ``force_extension`` (the ``force_extension`` key's)."""
        table = super().to_table()
        table["options"].pop("force_extension", None)
        return table
