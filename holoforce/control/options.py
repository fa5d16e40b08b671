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

Beyond the reconstruction, ``regressor`` picks how the law gets the products of Y it uses
(Y θ̂, Yᵀ J* s and the rows E2ᵀ Y): ``"recursive"`` by one recursion over the bodies without
forming Y (:mod:`holoforce.robot.regressor_product`), for a standard or base parameterisation
of Pinocchio's; any other (the paper's closed form, a user's) forms Y. ``"explicit"`` forms Y
always (the reference; the same numbers to round-off). ``"auto"`` (default) is each backend's
faster form: the recursion in the compiled core (≈ 0.35× the explicit work there), Y formed in
Python (its two regressor calls cost less than the recursion's dozen Pinocchio calls from
Python, rfc/0020).

Beyond the paper, ``force_extension`` (a scenario's ``controller.force_extension``) picks the
force loop: ``"none"`` (default: the paper's law exactly), ``"integral"``, ``"composite"`` or
``"normal_adaptive"`` (:mod:`holoforce.control.force_extension`).

The gains' own ``M`` and ``theta0`` win over these defaults when they are set; so does their
``delta`` under ``five_reading = "rho4"``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from ..exceptions import ControlError, format_choices
from .force_extension import FORCE_EXTENSIONS
from .gains import DEFAULT_DELTA, FIVE_READINGS
from .projection import PROJECTIONS


def choices(name: str, values: tuple[str, ...]) -> type[StrEnum]:
    """A string enum of ``values`` (declared where they are used: the projection's kinds in
    projection.py, ...): a record's choice field holds one of its members, which compares
    equal to its string."""
    return StrEnum(name, {v.upper(): v for v in values})


#: The reading of the printed "= 5" (docs/reconstruction.md#item-1).
FiveReading = choices("FiveReading", FIVE_READINGS)

#: Where the nominal terms are evaluated (docs/reconstruction.md#item-8).
EvaluationPoint = choices("EvaluationPoint", ("measured", "nominal_manifold"))
EVALUATION_POINTS = tuple(EvaluationPoint)

#: How θ̂(0) is chosen when the gains do not give it.
Theta0Choice = choices("Theta0Choice", ("nominal", "zero"))
THETA0_CHOICES = tuple(Theta0Choice)

#: How ‖Y2‖ of (13) is obtained (Remark 2).
Y2Norm = choices("Y2Norm", ("online", "bound"))
Y2_NORMS = tuple(Y2Norm)

#: How the law gets Y θ̂, Yᵀ J* s and E2ᵀ Y (the module docstring).
RegressorForm = choices("RegressorForm", ("auto", "recursive", "explicit"))
REGRESSOR_FORMS = tuple(RegressorForm)

#: The projection of (11) and the force loop beyond the paper.
ProjectionKind = choices("ProjectionKind", PROJECTIONS)
ForceExtension = choices("ForceExtension", FORCE_EXTENSIONS)

#: δ under the reading "= 5 is δ" (docs/example.md#gains, reading 2).
PRINTED_FIVE = 5.0


def _choice(enum: type[StrEnum], default: str) -> Any:
    return field(default=enum(default), metadata={"choices": enum})


def _number(default: float | None, rule: str) -> Any:
    return field(default=default, metadata={"rule": rule})


def option_error(name: str, message: str) -> ControlError:
    """A :class:`ControlError` about option ``name`` (its ``.key``: a scenario's error names
    ``controller.options.<name>``)."""
    exc = ControlError(message)
    exc.key = name
    return exc


@dataclass(frozen=True)
class LawOptions:
    """Reconstruction choices of the paper's law (see the module docstring): each choice a
    string enum, each number with its rule; checked once, here."""

    five_reading: FiveReading = _choice(FiveReading, "rho4")
    evaluate_at: EvaluationPoint = _choice(EvaluationPoint, "measured")
    jacobian_at: EvaluationPoint = _choice(EvaluationPoint, "nominal_manifold")
    projection: ProjectionKind = _choice(ProjectionKind, "pomet_praly")
    theta0: Theta0Choice = _choice(Theta0Choice, "nominal")
    bound_scale: float = _number(2.0, ">= 0")
    bound_floor: float = _number(1.0, "> 0")
    y2_norm: Y2Norm = _choice(Y2Norm, "online")
    y2_bound: float | None = _number(None, ">= 0")
    force_extension: ForceExtension = _choice(ForceExtension, "none")
    regressor: RegressorForm = _choice(RegressorForm, "auto")

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            enum = f.metadata.get("choices")
            if enum is not None:
                if value not in tuple(enum):
                    raise option_error(
                        f.name,
                        f"controller option {f.name} = {value!r} is not valid; valid: "
                        f"{format_choices(tuple(enum))}",
                    )
                object.__setattr__(self, f.name, enum(value))
            elif value is not None or f.name != "y2_bound":
                object.__setattr__(self, f.name, _checked_number(f.name, value, f.metadata["rule"]))
        if self.y2_norm == "bound" and self.y2_bound is None:
            raise option_error(
                "y2_bound",
                "controller option y2_norm = 'bound' needs y2_bound, a number ≥ 0 bounding "
                "‖Y2‖ (Remark 2), got None",
            )

    @classmethod
    def field_names(cls) -> list[str]:
        """The keys accepted by :meth:`from_dict` (and a scenario's ``[controller.options]``)."""
        return [f.name for f in dataclasses.fields(cls)]

    @classmethod
    def from_dict(cls, values: Mapping[str, Any] | LawOptions | None) -> LawOptions:
        """Options from a mapping (e.g. a scenario table); unknown keys list the valid ones."""
        if values is None:
            return cls()
        if isinstance(values, LawOptions):
            return values
        if not isinstance(values, Mapping):
            raise ControlError(f"controller options must be a table, got {values!r}")
        valid = cls.field_names()
        unknown = sorted(set(values) - set(valid))
        if unknown:
            raise ControlError(
                f"unknown controller option(s) {unknown}; valid: {format_choices(valid)}"
            )
        return cls(**dict(values))

    def replace(self, **changes: Any) -> LawOptions:
        """A copy with some options changed (checked again)."""
        return dataclasses.replace(self, **changes)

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
        """The choices as plain data (strings and numbers: for a log's metadata)."""
        return {k: (str(v) if isinstance(v, StrEnum) else v) for k, v in
                dataclasses.asdict(self).items()}  # fmt: skip


def _checked_number(name: str, value: Any, rule: str) -> float:
    """A number option: finite, ≥ 0 (``rule`` ``">= 0"``) or > 0 (``"> 0"``)."""
    ok = isinstance(value, int | float) and not isinstance(value, bool) and np.isfinite(value)
    if not ok or value < 0 or (rule == "> 0" and value == 0):
        bound = "≥ 0" if rule == ">= 0" else "> 0"
        raise option_error(
            name, f"controller option {name} must be a number {bound}, got {value!r}"
        )
    return float(value)
