"""The law's resolved record: what the Python law and the compiled core are both built from.

A :class:`LawRecord` holds the law's kind, its gains resolved to full size (Λm, K, Pm of size
n − m, Λf of size m, Γ, M, θ̂(0) of size r, δ, and the force extensions' ki_f, integral
limit and kc filled in) and its options (:class:`~holoforce.control.options.LawOptions`).
Field names are the scenario's: ``gains.K`` is ``controller.gains.K``, ``options.projection``
is ``controller.options.projection``. Every default and check is the one of
:class:`~holoforce.control.gains.Gains` or :class:`LawOptions`; :meth:`LawRecord.resolve` is
the one place the law's unset values are chosen (rfc/0017-resolved-records.md).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ControlError
from .gains import Gains
from .options import LawOptions


@dataclass(frozen=True)
class LawRecord:
    """The resolved law (see the module docstring).

    Attributes:
        kind: the controller kind (``"paper"``, ``"no_robust"``, ``"no_adaptation"``,
            ``"computed_torque"``).
        gains: the resolved :class:`Gains` (``gains.sizes`` = (n − m, m, r)).
        options: the :class:`LawOptions`.
    """

    kind: str
    gains: Gains
    options: LawOptions

    def __post_init__(self) -> None:
        if not isinstance(self.gains, Gains) or self.gains.sizes is None:
            raise ControlError(f"a LawRecord needs resolved Gains, got {self.gains!r}")
        if not isinstance(self.options, LawOptions):
            raise ControlError(f"a LawRecord needs LawOptions, got {self.options!r}")

    @classmethod
    def resolve(
        cls,
        kind: str,
        gains: Gains | Mapping[str, Any],
        options: LawOptions | Mapping[str, Any] | None,
        sizes: tuple[int, int, int],
        nominal_theta: np.ndarray,
        *,
        diagonal_gamma: bool = False,
    ) -> LawRecord:
        """The record of a law of ``kind`` with n − m, m, r = ``sizes``.

        Unset gains take the options' choices: θ̂(0) (the nominal ``nominal_theta`` or
        zero), M_i = bound_scale·|θ̂_i(0)| + bound_floor, δ (0.1, or 5 under the reading
        "δ = 5", which then wins over the gains' δ). ``diagonal_gamma``: the element-wise
        projection (11) needs a diagonal Γ.

        Raises:
            GainError: gains of the wrong size, not positive definite, |θ̂_i(0)| ≥ M_i...
            ControlError: an invalid option.
        """
        opts = LawOptions.from_dict(options)
        g = Gains.from_dict(gains)
        if opts.five_reading == "delta" and g.delta is not None:
            g = g.replace(delta=None)  # the reading *is* δ = 5 (LawOptions.default_delta)
        theta0 = opts.default_theta0(nominal_theta) if g.theta0 is None else g.theta0
        bounds = opts.default_bounds(theta0) if g.M is None else g.M
        n1, m, r = sizes
        resolved = g.resolve(
            n1, m, r, delta=opts.default_delta(), theta0=theta0, M=bounds,
            diagonal_gamma=diagonal_gamma,
        )  # fmt: skip
        return cls(str(kind), resolved, opts)

    @property
    def sizes(self) -> tuple[int, int, int]:
        """(n − m, m, r)."""
        return self.gains.sizes  # type: ignore[return-value]

    def to_table(self) -> dict[str, Any]:
        """Plain data (numbers, nested lists, strings): what a log stores."""
        n1, m, r = self.sizes
        return {
            "kind": self.kind,
            "sizes": {"n1": n1, "m": m, "r": r},
            "gains": self.gains.to_dict(),
            "options": self.options.to_dict(),
        }

    @classmethod
    def from_table(cls, table: Mapping[str, Any]) -> LawRecord:
        """The record of :meth:`to_table` (resolved again: the same values)."""
        try:
            sizes = table["sizes"]
            gains = Gains.from_dict(table["gains"]).resolve(
                int(sizes["n1"]), int(sizes["m"]), int(sizes["r"])
            )
            return cls(str(table["kind"]), gains, LawOptions.from_dict(table["options"]))
        except (KeyError, TypeError) as exc:
            raise ControlError(f"not a law record table: {exc!r}") from None


def record_fields(record: Any) -> list[str]:
    """The public field names of a record (``dataclasses.fields`` without the private ones):
    what the compiled core's struct of that record must list."""
    return [f.name for f in dataclasses.fields(record) if not f.name.startswith("_")]
