"""Verify gains by a sweep over the uncertainty set: every case run, its worst cases named.

Each case of the set is one full closed-loop run of the scenario at that point of the set with
the gains under test (:func:`holoforce.sweep.sweep_scenario`: the compiled core when the
scenario supports it, on a local process pool or Dask), reduced to its summary and the margin
of the L2 criterion (6)/(24) along the run (min over T of rhs(T) − lhs(T) with d1 = 0,
:func:`holoforce.sweep.metrics.l2_margin`). A case *fails* when it diverged or failed, or when
its L2 margin is negative (the criterion is violated along it); every failure is reported
with the amount and the command that reruns it alone.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..control.design import DESIGNED, compact

#: The metrics a verification reports, and whether its worst is the max (True) or the min.
METRICS: dict[str, bool] = {
    "rms_e_m": True,
    "rms_lam_err": True,
    "peak_tau": True,
    "max_phi": True,
    "l2_margin": False,
}

#: A divergence within this fraction of the run is the integration's, not the law's.
EARLY = 0.05

#: The gains a design sets (and the γ that the filter (5) and criterion (6) use).
GAIN_KEYS = (*DESIGNED, "gamma")


def gain_overrides(gains: Mapping[str, Any]) -> dict[str, Any]:
    """``controller.gains.*`` overrides for K, Pm, Λf, γ (s·I as a number, else nested lists)."""
    out = {}
    for name in GAIN_KEYS:
        if name not in gains:
            continue
        c = compact(np.atleast_2d(np.asarray(gains[name], dtype=float)))
        out[f"controller.gains.{name}"] = (
            float(c) if isinstance(c, float) else np.asarray(c, dtype=float).tolist()
        )
    return out


def _plain_gains(gains: Mapping[str, Any]) -> dict[str, Any]:
    """The gains as JSON data (s·I as a number, else nested lists)."""
    return {k.rpartition(".")[2]: v for k, v in gain_overrides(gains).items()}


def metric_of(row: Mapping[str, Any], name: str) -> float:
    """A row's metric: the value itself, or the largest entry of a vector metric (NaN if none)."""
    if name in row and isinstance(row[name], int | float) and not isinstance(row[name], bool):
        return float(row[name])
    entries = [
        float(v)
        for k, v in row.items()
        if k.startswith(name + ".") and k[len(name) + 1 :].isdigit() and isinstance(v, int | float)
    ]
    return max(entries) if entries else math.nan


@dataclass(frozen=True)
class Failure:
    """A failed case: its index, why, by how much, its point of the set and its rerun command."""

    case: int
    status: str
    reason: str
    params: dict[str, float]
    command: str
    at: float | None = None  #: the time a diverged run stopped (s)

    def to_dict(self) -> dict[str, Any]:
        return {
            "case": self.case,
            "status": self.status,
            "reason": self.reason,
            "params": dict(self.params),
            "command": self.command,
            "at": self.at,
        }


@dataclass(frozen=True)
class Verification:
    """A sweep of one gain set over the set: sizes, worst values, failures, distributions."""

    label: str
    gains: dict[str, Any]
    cases: int
    seed: int
    directory: str
    worst: dict[str, dict[str, Any]]
    failures: list[Failure]
    values: dict[str, list[float]] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return not self.failures

    def to_dict(self) -> dict[str, Any]:
        return {
            "label": self.label,
            "gains": dict(self.gains),
            "cases": self.cases,
            "seed": self.seed,
            "directory": self.directory,
            "worst": self.worst,
            "failures": [f.to_dict() for f in self.failures],
            "values": self.values,
            "passed": self.passed,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Verification:
        return cls(
            d["label"],
            dict(d["gains"]),
            int(d["cases"]),
            int(d["seed"]),
            d["directory"],
            dict(d["worst"]),
            [Failure(**f) for f in d["failures"]],
            dict(d.get("values", {})),
        )


def verify(
    scenario: str | Path,
    gains: Mapping[str, Any],
    out: str | Path,
    *,
    label: str,
    size: int | None = None,
    seed: int | None = None,
    overrides: Mapping[str, Any] | None = None,
    engine: Any = None,
    progress: bool = False,
    resume: bool = True,
) -> Verification:
    """Run the set's cases with ``gains`` (K, Pm, Λf, γ) and reduce them (module docstring).

    ``overrides`` apply to every case (the user's ``--set``); the sweep's folder ``out`` is
    resumable, so an interrupted verification goes on where it stopped (a folder that holds
    another sweep, other gains or another sample, is started over).
    """
    from ..sweep.report import rerun_command
    from ..sweep.sweep import spec_from_set, sweep_scenario

    fixed = {**dict(overrides or {}), **gain_overrides(gains)}
    spec = spec_from_set(scenario, size=size, seed=seed, fixed=fixed)
    from ..sweep.results import SweepMismatchError

    def run(again: bool):
        return sweep_scenario(
            scenario,
            spec,
            out,
            engine=engine,
            resume=again,
            force=not again,
            progress=progress,
            allow_large=True,
        )

    try:
        outcome = run(resume)
    except SweepMismatchError:  # the folder holds another tuning's sweep: start it over
        outcome = run(False)
    rows = sorted(outcome.rows, key=lambda r: r["case"])
    values = {name: [metric_of(r, name) for r in rows] for name in METRICS}
    worst = {}
    for name, is_max in METRICS.items():
        vals = np.array(values[name], dtype=float)
        if not np.any(np.isfinite(vals)):
            worst[name] = {"value": math.nan, "case": None, "command": ""}
            continue
        i = int(np.nanargmax(vals) if is_max else np.nanargmin(vals))
        case = spec.case(rows[i]["case"])
        worst[name] = {
            "value": float(vals[i]),
            "case": case.index,
            "params": dict(case.params),
            "command": rerun_command(scenario, case),
        }
    failures = []
    for r in rows:
        case = spec.case(r["case"])
        margin = metric_of(r, "l2_margin")
        at = None
        if r["status"] != "ok":
            reason = f"{r['status']}: {r.get('error') or ''}".strip()
            if r.get("diverged_at") not in (None, ""):
                at = float(r["diverged_at"])
                reason += f" (at t = {at:.4g} s)"
        elif math.isfinite(margin) and margin < 0:
            reason = f"the L2 criterion (6) is violated along the run by {-margin:.4g}"
        else:
            continue
        failures.append(
            Failure(
                case.index,
                r["status"],
                reason,
                dict(case.params),
                rerun_command(scenario, case),
                at,
            )
        )
    return Verification(
        label,
        _plain_gains(gains),
        len(rows),
        spec.seed,
        str(outcome.directory),
        worst,
        failures,
        values,
    )


def compare(tuned: Verification, reference: Verification) -> list[dict[str, Any]]:
    """Worst values side by side, with which gain set does better on each."""
    out = []
    for name, is_max in METRICS.items():
        a, b = tuned.worst[name]["value"], reference.worst[name]["value"]
        better = (a <= b) if is_max else (a >= b)
        out.append(
            {
                "metric": name,
                "tuned": a,
                "reference": b,
                "tuned_no_worse": bool(better) if math.isfinite(a) and math.isfinite(b) else None,
            }
        )
    return out


def stiff(v: Verification, duration: float, fraction: float = EARLY) -> bool:
    """Whether every failure is a divergence in the first ``fraction`` of the run: the time
    step is too large for the gains (K/λmin(M_r) against h), not the bounds too low."""
    return bool(v.failures) and all(
        f.status == "diverged" and f.at is not None and f.at <= fraction * duration
        for f in v.failures
    )


def failed_points(v: Verification) -> Sequence[dict[str, float]]:
    """The points of the set (as overrides by real key) of the failed cases."""
    return [dict(f.params) for f in v.failures]
