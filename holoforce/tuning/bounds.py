"""The bounds k̄ (14), d̄3 (15), sup d4 and δ over a whole uncertainty set.

At one point p of the set (one true plant: link lengths, masses, friction, constraint, ...)
:func:`scenario_bounds` samples the true constrained system against the nominal model
(:func:`holoforce.control.estimate_bounds`, over the box q1d(t) sweeps). Over the set,

    k̄ = sup_{p ∈ P} k̄(p),   d̄3 = sup_{p ∈ P} d̄3(p),

which :func:`bounds_over_set` estimates in two stages: the maxima over a Latin hypercube of P,
then a bounded local search from the worst point (:func:`holoforce.tuning.search.search_worst`)
for k̄ and d̄3; sup d4 and δ are the maxima over every point evaluated. Each
:class:`SetBound` says how it was obtained and how much the search raised it over the sample.
Both stages *under*-estimate a supremum; :func:`widen_at` raises the bounds at points where a
verification run failed, with more samples and a larger velocity ball there.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..control import Gains, estimate_bounds
from ..control.bounds import BoundEstimate, RegressorDynamics
from ..exceptions import HoloforceError, ScenarioError
from .search import search_worst

#: The bounds estimated over the set, in the order they are reported.
BOUND_NAMES = ("k_bar", "d3_bar", "d4_bar", "delta")

#: The bounds the local search raises (the others are maxima over the evaluated points).
SEARCHED = ("k_bar", "d3_bar")


def scenario_bounds(
    scenario: Any,
    gains: Gains,
    *,
    margin: float = 0.1,
    samples: int = 200,
    dq1_max: float | None = None,
    seed: int = 0,
) -> tuple[BoundEstimate, int, int]:
    """k̄, d̄3, sup d4, δ of one scenario (one true plant) and its (n − m, m).

    (q1, t) are sampled over the box q1d(t) sweeps over the run, widened by ``margin`` (rad),
    and t over [0, duration]; the nominal model is the parameterisation at θ0.
    """
    from ..simulation.simulate import build_simulation

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = build_simulation(scenario)
    plant, uc = sim.plant, sim.constraint
    n, m = sim.robot.nv, uc.nominal.m
    duration = float(sim.scenario.get("simulation.duration", 10.0))
    ts = np.linspace(0.0, duration, 400)
    q1d = np.array([sim.q1d.value(float(t)) for t in ts])
    theta = sim.controller.gains.theta0 if sim.parameterization is not None else None
    nominal = RegressorDynamics(sim.parameterization, theta)
    est = estimate_bounds(
        nominal,
        plant,  # the true M, C, F (friction, disturbance, unstructured terms)
        uc.nominal,
        uc.true,
        q1_low=q1d.min(axis=0) - margin,
        q1_high=q1d.max(axis=0) + margin,
        t_range=(0.0, duration),
        Lambda_m=np.asarray(gains.Lambda_m),
        kf=gains.kf,
        q1d=sim.q1d,
        lambda_d=sim.lambda_d,
        n_samples=samples,
        dq1_max=dq1_max,
        seed=seed,
    )
    return est, n - m, m


@dataclass(frozen=True)
class SetBound:
    """One bound over the set: its value, the sampled maximum, where, and how it was found."""

    name: str
    value: float
    sampled: float
    at: dict[str, float]
    how: str

    @property
    def raised_by(self) -> float:
        """value / sampled − 1: what the search (or a widening) added to plain sampling."""
        return 0.0 if self.sampled == 0 else self.value / self.sampled - 1.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "value": self.value,
            "sampled": self.sampled,
            "raised_by": self.raised_by,
            "at": dict(self.at),
            "how": self.how,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> SetBound:
        return cls(d["name"], float(d["value"]), float(d["sampled"]), dict(d["at"]), d["how"])


@dataclass(frozen=True)
class SetBounds:
    """The bounds over the set (by name: ``k_bar``, ``d3_bar``, ``d4_bar``, ``delta``)."""

    bounds: dict[str, SetBound]
    points: int
    samples: int
    evaluations: int
    n1: int
    m: int
    notes: tuple[str, ...] = field(default=())

    def __getitem__(self, name: str) -> float:
        return self.bounds[name].value

    def to_dict(self) -> dict[str, Any]:
        return {
            "bounds": {k: b.to_dict() for k, b in self.bounds.items()},
            "points": self.points,
            "samples": self.samples,
            "evaluations": self.evaluations,
            "n1": self.n1,
            "m": self.m,
            "notes": list(self.notes),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> SetBounds:
        return cls(
            {k: SetBound.from_dict(b) for k, b in d["bounds"].items()},
            int(d["points"]),
            int(d["samples"]),
            int(d["evaluations"]),
            int(d["n1"]),
            int(d["m"]),
            tuple(d.get("notes", ())),
        )


class _Evaluator:
    """The bounds at points of the set (unit coordinates), cached."""

    def __init__(self, scenario, uset, gains, samples, margin, seed) -> None:
        self.scenario, self.uset, self.gains = scenario, uset, gains
        self.samples, self.margin, self.seed = samples, margin, seed
        self.cache: dict[tuple, BoundEstimate] = {}
        self.sizes = (0, 0)

    def __call__(self, u: np.ndarray) -> BoundEstimate:
        point = self.uset.scale(u)[0]
        key = tuple(np.round(point, 12))  # a point of the set (a zero-width range: one point)
        if key not in self.cache:
            over = self.uset.overrides(point)
            try:
                sc = self.scenario.with_overrides(over)
                est, n1, m = scenario_bounds(
                    sc, self.gains, margin=self.margin, samples=self.samples, seed=self.seed
                )
            except HoloforceError as exc:
                raise ScenarioError(
                    f"cannot estimate the bounds at the point {over} of the uncertainty set: {exc}"
                ) from exc
            self.sizes = (n1, m)
            self.cache[key] = est
        return self.cache[key]

    def params(self, u: np.ndarray) -> dict[str, float]:
        return self.uset.overrides(self.uset.scale(u)[0])

    def params_of(self, key: tuple) -> dict[str, float]:
        return self.uset.overrides(np.array(key))


def bounds_over_set(
    scenario: Any,
    uset: Any,
    gains: Gains,
    *,
    points: int = 24,
    samples: int = 50,
    search: int = 30,
    margin: float = 0.1,
    seed: int = 0,
) -> SetBounds:
    """k̄, d̄3 (sampled, then searched), sup d4 and δ (sampled) over the set.

    Args:
        scenario: the scenario (its own values are the set's fixed part).
        uset: its :class:`~holoforce.scenario.uncertainty_set.UncertaintySet`.
        gains: Λm and kf enter the bounds.
        points: the Latin hypercube of the set (plus its centre).
        samples: (q1, t) samples of :func:`estimate_bounds` at each point.
        search: evaluations allowed to the local search of each searched bound.
        margin: widening (rad) of the q1 box.
    """
    ev = _Evaluator(scenario, uset, gains, samples, margin, seed)
    unit = dataclasses.replace(uset, sampling="lhs", size=int(points), seed=int(seed))
    sample = np.vstack([np.full(uset.dim, 0.5), unit.unit_points()])
    ests = [ev(u) for u in sample]
    out: dict[str, SetBound] = {}
    calls = 0
    for name in SEARCHED:
        values = np.array([getattr(e, name) for e in ests])
        worst = search_worst(
            lambda u, n=name: getattr(ev(u), n), sample, values, max_evaluations=search
        )
        how = (
            f"max over {len(sample)} points of the set (Latin hypercube + centre, {samples} "
            f"(q1, t) samples each), then a bounded Powell search of {worst.evaluations} "
            f"evaluations from the worst point (raised it by {100 * worst.raised_by:.3g} %)"
        )
        calls += worst.evaluations
        out[name] = SetBound(name, worst.value, worst.sampled, ev.params(worst.at), how)
    every = list(ev.cache.items())
    for name in BOUND_NAMES:
        if name in out:
            continue
        key, est = max(every, key=lambda kv, n=name: getattr(kv[1], n))
        sampled = max(getattr(e, name) for e in ests)
        how = f"max over the {len(every)} points evaluated (sampled and searched)"
        out[name] = SetBound(name, getattr(est, name), sampled, ev.params_of(key), how)
    n1, m = ev.sizes
    return SetBounds(out, len(sample), samples, calls, n1, m)


def widen_at(
    bounds: SetBounds,
    scenario: Any,
    cases: Sequence[Mapping[str, float]],
    gains: Gains,
    *,
    factor: float = 1.25,
    margin: float = 0.1,
) -> SetBounds:
    """The bounds raised from what failed verification runs saw.

    At each failed case's point of the set the bounds are estimated again with 4× the
    (q1, t) samples and twice the velocity ball; each bound becomes the largest of its value,
    those estimates and ``factor`` × its value (a failure says the estimate was too low even
    where sampling could not find it).
    """
    new = dict(bounds.bounds)
    where = {}
    for over in cases:
        sc = scenario.with_overrides(dict(over))
        est0, _, _ = scenario_bounds(sc, gains, margin=margin, samples=bounds.samples)
        vmax = 2.0 * max(2.0 * est0.rho1, 1.0)
        est, _, _ = scenario_bounds(
            sc, gains, margin=margin, samples=4 * bounds.samples, dq1_max=vmax
        )
        for name in BOUND_NAMES:
            if getattr(est, name) > where.get(name, (0.0, None))[0]:
                where[name] = (getattr(est, name), dict(over))
    for name, b in bounds.bounds.items():
        seen, at = where.get(name, (0.0, None))
        value = max(b.value * factor, seen)
        how = (
            f"{b.how}; widened after failed verification runs to max(×{factor:g}, "
            f"{seen:.4g} re-estimated at the failed cases with 4× samples, 2× velocities)"
        )
        new[name] = SetBound(name, value, b.sampled, at if seen > b.value else b.at, how)
    note = f"widened at {len(cases)} failed case(s)"
    return SetBounds(
        new,
        bounds.points,
        bounds.samples,
        bounds.evaluations,
        bounds.n1,
        bounds.m,
        (*bounds.notes, note),
    )
