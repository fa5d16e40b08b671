"""``[controller]``: which law, its gains and its options (the reconstruction choices)."""

from __future__ import annotations

from dataclasses import dataclass

from ..control.factory import CONTROLLER_KINDS
from ..control.force_extension import FORCE_EXTENSIONS
from ..control.gains import Gains
from ..control.options import LawOptions
from ..exceptions import HoloforceError, ScenarioError
from .fields import Part, choice, key, table


@dataclass(frozen=True, kw_only=True)
class ControllerSpec(Part):
    """``[controller]``: ``kind`` (``"paper"``, the law (9)–(13) with (5); or a baseline),
    ``gains`` (:class:`~holoforce.control.gains.Gains` by field name) and ``options``
    (:class:`~holoforce.control.options.LawOptions`). Gains and options are checked here, by
    the classes that own them; their sizes when the controller is built on its robot.
    ``force_extension`` goes beyond the paper: ``"none"`` (its law exactly), ``"integral"``,
    ``"composite"`` or ``"normal_adaptive"`` (:mod:`holoforce.control.force_extension`); it is
    passed to the law as
    :attr:`LawOptions.force_extension` (:meth:`law_options`)."""

    kind: str = key(choice(CONTROLLER_KINDS), doc="the controller", required=True)
    gains: dict = key(table(), {}, "the gains (Gains fields)")
    options: dict = key(table(), {}, "the reconstruction choices (LawOptions fields)")
    force_extension: str = key(
        choice(FORCE_EXTENSIONS), "none",
        "the force loop beyond the paper: none (the paper's law), integral, composite, "
        "normal_adaptive",
    )  # fmt: skip

    def law_options(self) -> dict | None:
        """The controller's LawOptions table: ``options`` plus a force extension other than
        "none" (``None`` when both are empty, as the factory's default)."""
        options = dict(self.options)
        if self.force_extension != "none":
            options["force_extension"] = self.force_extension
        return options or None

    def check(self, source: str, prefix: str) -> None:
        if "force_extension" in self.options:
            raise ScenarioError(
                f"{source}: key {prefix + 'options.force_extension'!r}: set it as "
                f"{prefix + 'force_extension'!r} (one of {list(FORCE_EXTENSIONS)})"
            )
        for name, build in (("gains", Gains.from_dict), ("options", LawOptions.from_dict)):
            try:
                build(dict(getattr(self, name)))
            except HoloforceError as exc:
                raise ScenarioError(f"{source}: key {prefix + name!r}: {exc}") from None
            except (TypeError, ValueError) as exc:
                raise ScenarioError(f"{source}: key {prefix + name!r}: {exc}") from None
