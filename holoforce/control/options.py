"""The reconstruction choices of the law, one explicit option each (docs/reconstruction.md#choices).

Every reconstruction choice (docs/reconstruction.md) that concerns the controller is a field
here, with the reconstruction's choice as default:

* ``five_reading`` (item 1, the printed "= 5"): ``"rho4"`` (default; δ is then unprinted:
  the gains' ``delta``, else 0.1) or ``"delta"`` (δ = 5, whatever the gains' ``delta`` says:
  that reading *is* the statement δ = 5, so one switch flips it).
* ``evaluate_at`` (item 8, where M*, C*, F* — the q, q̇ arguments of Y — and A* are
  evaluated): ``"measured"`` q, q̇ (default, docs/reconstruction.md#item-8) or
  ``"nominal_manifold"``:
  q2 = ψ*(q1, t) and q̇ = J* q̇1 + v*.
* ``jacobian_at`` (where J*, J̇* are evaluated): ``"nominal_manifold"`` (default): the paper's
  J*(q1) = [I; ∂ψ*/∂q1] at q2 = ψ*(q1, t) and J̇* = ∂J*/∂q1 q̇1 + ∂J*/∂t (docs/theory.md#eq-7,
  docs/example.md#regressor); or
  ``"measured"``: J*(q) = E1 − E2 A2*(q)⁻¹ A1*(q) at the measured q and J̇* along the measured
  q̇. The two agree on the nominal constraint; ``"measured"`` saves a ψ* solve and a second
  constraint evaluation per step.
* ``projection`` (item 9): ``"pomet_praly"`` (11) (default), ``"simplified"`` (Remark 2 as
  printed: a component freezes once it leaves [−M_i, M_i]) or ``"none"``.
* ``theta0`` (item 2, θ̂(0) when the gains leave it unset): ``"nominal"`` (the
  parameterisation's θ, default) or ``"zero"``.
* ``bound_scale``, ``bound_floor`` (item 2, M_i when unset): M_i = 2·abs(θ̂_i(0)) + 1 by default.
* ``y2_norm``, ``y2_bound`` (Remark 2, ‖Y2‖ in (13)): ``"online"`` spectral norm (default) or
  ``"bound"``, a constant ``y2_bound``.

Beyond the paper, ``force_extension`` (a scenario's ``controller.force_extension``) picks the
force loop: ``"none"`` (default: the paper's law exactly), ``"integral"``, ``"composite"`` or
``"normal_adaptive"`` (:mod:`holoforce.control.force_extension`).

The gains' own ``M`` and ``theta0`` win over these defaults when they are set; so does their
``delta`` under ``five_reading = "rho4"``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ControlError, format_choices
from .force_extension import FORCE_EXTENSIONS
from .gains import DEFAULT_DELTA, FIVE_READINGS
from .projection import PROJECTIONS

#: Where the nominal terms are evaluated (docs/reconstruction.md#item-8).
EVALUATION_POINTS = ("measured", "nominal_manifold")

#: How θ̂(0) is chosen when the gains do not give it.
THETA0_CHOICES = ("nominal", "zero")

#: How ‖Y2‖ of (13) is obtained (Remark 2).
Y2_NORMS = ("online", "bound")

#: δ under the reading "= 5 is δ" (docs/example.md#gains, reading 2).
PRINTED_FIVE = 5.0


@dataclass(frozen=True)
class LawOptions:
    """Reconstruction choices of the paper's law (see the module docstring)."""

    five_reading: str = "rho4"
    evaluate_at: str = "measured"
    jacobian_at: str = "nominal_manifold"
    projection: str = "pomet_praly"
    theta0: str = "nominal"
    bound_scale: float = 2.0
    bound_floor: float = 1.0
    y2_norm: str = "online"
    y2_bound: float | None = None
    force_extension: str = "none"

    def __post_init__(self) -> None:
        for name, valid in (
            ("five_reading", FIVE_READINGS),
            ("evaluate_at", EVALUATION_POINTS),
            ("jacobian_at", EVALUATION_POINTS),
            ("projection", PROJECTIONS),
            ("theta0", THETA0_CHOICES),
            ("y2_norm", Y2_NORMS),
            ("force_extension", FORCE_EXTENSIONS),
        ):
            value = getattr(self, name)
            if value not in valid:
                raise ControlError(
                    f"controller option {name} = {value!r} is not valid; valid: "
                    f"{format_choices(valid)}"
                )
        for name in ("bound_scale", "bound_floor"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and np.isfinite(value) and value >= 0):
                raise ControlError(f"controller option {name} must be a number ≥ 0, got {value!r}")
        if self.bound_floor <= 0:
            raise ControlError(
                f"controller option bound_floor must be > 0 (M_i > 0), got {self.bound_floor}"
            )
        if self.y2_norm == "bound":
            b = self.y2_bound
            if b is None or not (isinstance(b, int | float) and np.isfinite(b) and b >= 0):
                raise ControlError(
                    "controller option y2_norm = 'bound' needs y2_bound, a number ≥ 0 bounding "
                    f"‖Y2‖ (Remark 2), got {b!r}"
                )

    @classmethod
    def from_dict(cls, values: Mapping[str, Any] | LawOptions | None) -> LawOptions:
        """Options from a mapping (e.g. a scenario table); unknown keys list the valid ones."""
        if values is None:
            return cls()
        if isinstance(values, LawOptions):
            return values
        if not isinstance(values, Mapping):
            raise ControlError(f"controller options must be a table, got {values!r}")
        valid = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(values) - set(valid))
        if unknown:
            raise ControlError(
                f"unknown controller option(s) {unknown}; valid: {format_choices(valid)}"
            )
        return cls(**dict(values))

    def default_delta(self) -> float:
        """δ of (13) when the gains leave it unset: 0.1 (a guess: docs/reconstruction.md#item-2),
        or 5 under the reading "δ = 5"."""
        return DEFAULT_DELTA if self.five_reading == "rho4" else PRINTED_FIVE

    def default_theta0(self, nominal: np.ndarray) -> np.ndarray:
        """θ̂(0) when the gains leave it unset."""
        nominal = np.asarray(nominal, dtype=float)
        return nominal.copy() if self.theta0 == "nominal" else np.zeros_like(nominal)

    def default_bounds(self, theta0: np.ndarray) -> np.ndarray:
        """M_i = bound_scale·|θ̂_i(0)| + bound_floor when the gains leave M unset."""
        return self.bound_scale * np.abs(np.asarray(theta0, dtype=float)) + self.bound_floor

    def to_dict(self) -> dict[str, Any]:
        """The choices as plain data (for a log's metadata)."""
        return dataclasses.asdict(self)
