"""The trade-off of LMI (22): the attenuation γ against the size of the gains it costs.

For the bounds k̄, d̄3 over the set and the givens Λm, ρ4, kf, Q, each γ on a grid gets the
smallest gains that certify it with a margin μ (:func:`holoforce.control.design_gains`,
objective ``min_trace``: minimise tr K + tr Pm + tr Λf subject to P − γ²Q ⪰ μI). A larger γ
(a smaller attenuation level 1/γ in criterion (6)) costs larger gains: with Q = I,
K = (k̄ + γ² + μ) I, and Λf = (max(kf/4, ρ4) + γ² + μ) I. Each point can also carry the peak
torque and the RMS errors of one run of the scenario itself with its gains, so that the curve
reads γ against peak τ as well as against ‖K‖.

:func:`pick` chooses a point by a stated rule (:data:`RULES`):

* ``"knee"``: the largest γ whose gain size tr K + tr Pm + tr Λf stays within
  (1 + ``cost``) × that of the smallest γ on the grid (attenuation bought while it is cheap);
* ``"torque"``: the largest γ whose run's peak τ is at most ``peak_tau_limit`` (the scenario's
  gains' peak τ on the same run); when none is, the bounds forbid it (K ≥ k̄ sets the torque
  whatever γ), the certificate says so, and the point of least peak τ is taken (on the paper
  example also the point of least RMS λ̃ and RMS e_m within 1 %);
* ``"gamma"``: the grid's point nearest the scenario's γ.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..control import Gains
from ..control.design import DESIGNED, DesignResult, compact, design_for_gains
from ..exceptions import ControlError, format_choices

#: The rules that pick a point of the trade-off curve (see the module docstring).
RULES = ("knee", "torque", "gamma")


@dataclass(frozen=True)
class TradePoint:
    """One point of the curve: γ, the designed gains by name (:data:`DESIGNED`: K, Pm, Λf),
    their sizes and (optionally) a run's peak τ and RMS errors."""

    gamma: float
    designed: Mapping[str, Any]
    min_eig: float
    K_norm: float
    size: float
    run: dict[str, float] = field(default_factory=dict)

    def gains(self) -> dict[str, Any]:
        """The designed gains and γ by name (the keys of a scenario's ``controller.gains``)."""
        return {**{name: self.designed[name] for name in DESIGNED}, "gamma": self.gamma}

    def to_dict(self) -> dict[str, Any]:
        return {
            "gamma": self.gamma,
            **{name: _plain(self.designed[name]) for name in DESIGNED},
            "min_eig": self.min_eig,
            "K_norm": self.K_norm,
            "size": self.size,
            "run": dict(self.run),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TradePoint:
        return cls(
            float(d["gamma"]),
            {name: d[name] for name in DESIGNED},
            float(d["min_eig"]),
            float(d["K_norm"]),
            float(d["size"]),
            dict(d.get("run", {})),
        )


def _plain(x: Any) -> Any:
    c = compact(np.atleast_2d(np.asarray(x, dtype=float)))
    return float(c) if isinstance(c, float) else np.asarray(c, dtype=float).tolist()


def default_gammas(gamma: float, count: int = 9) -> list[float]:
    """A geometric grid of γ from γ/4 to 4γ around the scenario's γ (``count`` points)."""
    return [float(g) for g in np.geomspace(gamma / 4.0, 4.0 * gamma, count)]


def trade_off(
    gains: Gains,
    k_bar: float,
    d3_bar: float,
    gammas: Sequence[float],
    *,
    n1: int,
    m: int,
    margin: float = 1.0,
    run: Callable[[DesignResult], Mapping[str, float]] | None = None,
) -> list[TradePoint]:
    """The designed gains at each γ (and ``run(result)``'s metrics, when given)."""
    points = []
    for g in sorted(float(x) for x in gammas):
        res = design_for_gains(gains, k_bar, d3_bar, gamma=g, n1=n1, m=m, margin=margin)
        designed = {name: compact(value) for name, value in res.designed().items()}
        size = float(sum(np.trace(value) for value in res.designed().values()))
        knorm = float(np.linalg.norm(res.K, 2))
        metrics = dict(run(res)) if run is not None else {}
        points.append(TradePoint(g, designed, res.min_eig, knorm, size, metrics))
    return points


@dataclass(frozen=True)
class Pick:
    """The chosen point, the rule, and the sentence that says why."""

    index: int
    rule: str
    reason: str


def pick(
    points: Sequence[TradePoint],
    rule: str = "knee",
    *,
    cost: float = 0.25,
    peak_tau_limit: float | None = None,
    gamma: float | None = None,
) -> Pick:
    """The point of the curve that ``rule`` chooses (see the module docstring)."""
    if rule not in RULES:
        raise ControlError(f"unknown pick rule {rule!r}; valid: {format_choices(RULES)}")
    if not points:
        raise ControlError("the trade-off curve has no points")
    if rule == "gamma":
        if gamma is None:
            raise ControlError("the rule 'gamma' needs the scenario's γ")
        i = int(np.argmin([abs(p.gamma - gamma) for p in points]))
        return Pick(i, rule, f"the grid's γ nearest the scenario's γ = {gamma:g}")
    if rule == "knee":
        base = points[0].size
        ok = [i for i, p in enumerate(points) if p.size <= (1.0 + cost) * base]
        i = max(ok, key=lambda j: points[j].gamma)
        return Pick(
            i,
            rule,
            f"the largest γ whose tr K + tr Pm + tr Λf is within {1 + cost:g}× that "
            f"of the smallest γ = {points[0].gamma:.4g} ({base:.4g})",
        )
    taus = [p.run.get("peak_tau", np.nan) for p in points]
    if peak_tau_limit is None or np.any(np.isnan(taus)):
        raise ControlError("the rule 'torque' needs each point's run (peak_tau) and a limit")
    ok = [i for i, t in enumerate(taus) if t <= peak_tau_limit]
    if ok:
        i = max(ok, key=lambda j: points[j].gamma)
        return Pick(
            i,
            rule,
            f"the largest γ whose run's peak τ ≤ {peak_tau_limit:.4g} N·m (the "
            "scenario's gains on the same run)",
        )
    i = int(np.argmin(taus))
    return Pick(
        i,
        rule,
        f"no γ on the grid keeps the run's peak τ ≤ {peak_tau_limit:.4g} N·m (the scenario's "
        f"gains): the bounds forbid it (K ≥ k̄ whatever γ); the least peak τ, {taus[i]:.4g} N·m",
    )
