"""``holoforce.tune``: from a scenario's uncertainty set to certified, verified gains.

1. the bounds k̄, d̄3, sup d4, δ over the set (:func:`~holoforce.tuning.bounds.bounds_over_set`:
   a Latin hypercube of the set, then a bounded local search for the worst case);
2. the trade-off of LMI (22) over a grid of γ (:func:`~holoforce.tuning.frontier.trade_off`:
   the smallest gains tr K + tr Pm + tr Λf certifying each γ with margin μ, and one run of the
   scenario with each), and a point picked by a stated rule
   (:func:`~holoforce.tuning.frontier.pick`);
3. a verification sweep of the pick over the set (:func:`~holoforce.tuning.verify.verify`); when
   a case fails, the bounds are widened from what it saw
   (:func:`~holoforce.tuning.bounds.widen_at`) and steps 2–3 run again, at most ``iterations``
   more times; when every failure is a divergence in the first
   :data:`~holoforce.tuning.verify.EARLY` of the run, the step is halved instead (the
   integration of a larger K, not the bounds, failed). The same test runs before any sweep
   on the picked point's own run of the curve: when that run diverges early, the step is
   halved and the curve run again (at most :data:`REFINEMENTS` times), so that no sweep of
   the set is spent on a step its gains cannot integrate;
4. the scenario's own gains verified on the same cases, at the scenario's own step (the gains
   as the scenario runs them), and the certificate written
   (:class:`~holoforce.tuning.certificate.Certificate`).

The curve's runs and the verification's cases run on the engine's workers, each with one BLAS
thread (:func:`~holoforce.sweep.engines.one_blas_thread`; this process too while it tunes).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..control import Gains, check_conditions
from ..control.design import design_for_gains
from ..exceptions import DivergenceError, GainError, ScenarioError
from ..scenario import load_scenario, scenario_path
from .bounds import bounds_over_set, widen_at
from .certificate import Certificate
from .frontier import Pick, TradePoint, default_gammas, pick, trade_off
from .plausibility import plausibility_notes
from .verify import (
    EARLY,
    GAIN_KEYS,
    Verification,
    failed_points,
    gain_overrides,
    metric_of,
    stiff,
    verify,
)

#: The metrics of the one run per point of the trade-off curve.
RUN_METRICS = ("peak_tau", "rms_e_m", "rms_lam_err")

#: Step halvings allowed when the picked point's own run diverges early (before a sweep).
REFINEMENTS = 3


def scenario_gains(scenario) -> Gains:
    """The scenario's ``[controller.gains]`` as :class:`~holoforce.control.Gains`."""
    table = scenario.to_table()["controller"].get("gains", {})
    try:
        return Gains.from_dict(table)
    except GainError as exc:
        raise ScenarioError(f"{scenario.source}: key 'controller.gains': {exc}") from None


def run_metrics(path: Path, overrides: Mapping[str, Any]) -> dict[str, float]:
    """Peak τ and the RMS errors of one run of the scenario with these overrides (∞ when the
    run diverges, with ``diverged_at`` its time)."""
    import warnings

    from ..outputs.summary import summarize
    from ..simulation import simulate
    from ..sweep.runner import flatten_metrics

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            log = simulate(path, overrides=dict(overrides))
        except DivergenceError as exc:  # a point of the curve that does not run: its τ is ∞
            at = getattr(exc, "time", None)
            return {**dict.fromkeys(RUN_METRICS, math.inf), "diverged_at": at}
        summary = flatten_metrics(summarize(log))
    return {name: metric_of(summary, name) for name in RUN_METRICS}


@dataclass(frozen=True)
class OneRun:
    """One run of the scenario with these overrides on top of the tuning's (picklable: the
    engines' workers run it)."""

    path: Path
    overrides: dict

    def __call__(self, case: tuple[int, Mapping[str, Any]]) -> dict[str, float]:
        return run_metrics(self.path, {**self.overrides, **case[1]})


def runs_metrics(run: OneRun, cases: Sequence[Mapping[str, Any]], engine) -> list[dict]:
    """``run`` with each case's overrides, on the engine's workers (in the given order)."""
    from ..sweep.engines import LocalEngine

    engine = engine if engine is not None else LocalEngine()
    out: list[dict | None] = [None] * len(cases)
    with engine:
        for (i, _), metrics in engine.imap_unordered(run, list(enumerate(cases))):
            out[i] = metrics
    return out


def probe_points(uset, limit: int = 64) -> list[dict[str, float]]:
    """The set's centre and corners (a Latin hypercube of ``limit`` points beyond 2^d > limit),
    as overrides: where an integration that the gains make too stiff shows first."""
    d = uset.dim
    if 2**d <= limit:
        corners = np.array(list(itertools.product((0.0, 1.0), repeat=d)), dtype=float)
    else:
        corners = uset.unit_points(limit, 0)
    unit = np.vstack([np.full(d, 0.5), corners])
    return [uset.overrides(p) for p in uset.scale(unit)]


def probe_overrides(sim) -> dict[str, float]:
    """The first :data:`~holoforce.tuning.verify.EARLY` of the run (whole steps), no transient."""
    steps = max(1, round(EARLY * float(sim.duration) / float(sim.step)))
    return {"simulation.duration": steps * float(sim.step), "simulation.transient": 0.0}


def diverged_early(metrics: Mapping[str, Any], duration: float) -> bool:
    """Whether a curve run diverged within :data:`~holoforce.tuning.verify.EARLY` of the run."""
    at = metrics.get("diverged_at")
    return at is not None and float(at) <= EARLY * duration


def tune(
    scenario: str | Path | None = None,
    out: str | Path | None = None,
    *,
    overrides: Mapping[str, Any] | None = None,
    size: int | None = None,
    seed: int | None = None,
    rule: str = "torque",
    gammas: Sequence[float] | None = None,
    margin: float = 1.0,
    cost: float = 0.25,
    bound_points: int = 24,
    bound_samples: int = 50,
    search: int = 30,
    iterations: int = 2,
    widen: float = 1.25,
    engine: Any = None,
    curve_runs: bool = True,
    progress: bool = False,
    plots: bool = True,
    log=print,
) -> Certificate:
    """Tune a scenario's K, Pm, Λf, γ over its ``[uncertainty_set]`` and write a certificate.

    Args:
        scenario: a TOML file or the name of an example (default the paper's).
        out: the certificate's folder (default ``runs/<name>_tune``); it also holds the
            verification sweeps (resumable).
        overrides: ``--set`` overrides applied to every run.
        size, seed: of the verification sample (default the set's).
        rule: how a point of the trade-off is picked (:data:`~holoforce.tuning.frontier.RULES`).
        gammas: the γ grid of the trade-off (default 9 points from γ/4 to 4γ).
        margin: μ in P − γ²Q ⪰ μI.
        cost: the ``knee`` rule's allowance.
        bound_points, bound_samples, search: the bounds' Latin hypercube of the set, the
            (q1, t) samples at each point, the local search's evaluations per bound.
        iterations: re-designs allowed after a failed verification.
        widen: the factor a failure raises the bounds by (at least).
        engine: a sweep engine (default a local pool on all cores).
        curve_runs: run the scenario once per γ of the curve (peak τ; needed by ``torque``).
        log: where progress lines go (``print``; ``None``: nowhere).
    """
    say = log or (lambda *a, **k: None)
    from ..sweep.engines import one_blas_thread

    blas = one_blas_thread()  # the bounds' and the LMI's linear algebra is small
    try:
        return _tune(
            scenario, out, overrides, size, seed, rule, gammas, margin, cost, bound_points,
            bound_samples, search, iterations, widen, engine, curve_runs, progress, plots, say,
        )  # fmt: skip
    finally:
        blas.restore_original_limits()


def _tune(
    scenario, out, overrides, size, seed, rule, gammas, margin, cost, bound_points,
    bound_samples, search, iterations, widen, engine, curve_runs, progress, plots, say,
) -> Certificate:  # fmt: skip
    clock = {}
    path = scenario_path(scenario)
    overrides = dict(overrides or {})
    sc = load_scenario(path, overrides=overrides)
    uset = sc.uncertainty_set.resolve(sc)
    gains = scenario_gains(sc)
    out = Path(out) if out is not None else Path("runs") / f"{sc.folder_name}_tune"
    seed = uset.seed if seed is None else int(seed)
    size = uset.size if size is None else int(size)
    notes = plausibility_notes(sc)
    for n in notes:
        say(f"warning: {n}")

    t0 = time.perf_counter()
    say(f"bounds over the set ({uset.dim} keys, {bound_points} points + search) ...")
    bounds = bounds_over_set(
        sc, uset, gains, points=bound_points, samples=bound_samples, search=search, seed=seed
    )
    clock["bounds"] = time.perf_counter() - t0
    for name, b in bounds.bounds.items():
        say(
            f"  {name} = {b.value:.6g} (sampling {b.sampled:.6g}, "
            f"search +{100 * b.raised_by:.3g} %)"
        )
    n1, m = bounds.n1, bounds.m
    ref_gains = _gains_of(gains)
    grid = list(gammas) if gammas is not None else default_gammas(gains.gamma)

    run_over = dict(overrides)  # every run's overrides (a smaller step joins them if needed)

    def halve_step(why: str) -> None:
        step = float(sc.with_overrides(run_over).simulation.step) / 2.0
        run_over["simulation.step"] = step
        notes.append(
            f"{why} (the integration, not the law: K/λmin(M_r) against the step); the tuned "
            f"gains' runs use simulation.step = {step:g} s from here on"
        )
        say(notes[-1])

    def over_set(gain_set, folder: str, label: str, over) -> Verification:
        """The verification of ``gain_set`` over the set's cases (``out/sweeps/folder``)."""
        return verify(
            path, gain_set, out / "sweeps" / folder, label=label, size=size, seed=seed,
            overrides=over, engine=engine, progress=progress,
        )  # fmt: skip

    def probe(point) -> str | None:
        """Why the point's gains do not integrate at the step in its first moments at the
        set's centre and corners (None: they do)."""
        t0 = time.perf_counter()
        short = OneRun(
            path, {**run_over, **probe_overrides(sc.with_overrides(run_over).simulation)}
        )
        points = probe_points(uset)
        cases = [{**p, **gain_overrides(_gains_of(point))} for p in points]
        probes = runs_metrics(short, cases, engine)
        clock["probes"] = clock.get("probes", 0.0) + time.perf_counter() - t0
        bad = [(p, r) for p, r in zip(points, probes, strict=True) if "diverged_at" in r]
        if not bad:
            return None
        return (
            f"diverged in {len(bad)} of {len(points)} probes of the set's centre and corners "
            f"(e.g. at t = {bad[0][1]['diverged_at']} s at {bad[0][0]})"
        )

    history = []
    it = refinements = 0
    while True:
        t0 = time.perf_counter()
        curve = trade_off(gains, bounds["k_bar"], bounds["d3_bar"], grid, n1=n1, m=m, margin=margin)
        ref_run = {}
        if curve_runs:  # one run per point, and the scenario's gains', on the engine's workers
            sets = [gain_overrides(_gains_of(p)) for p in curve] + [gain_overrides(ref_gains)]
            runs = runs_metrics(OneRun(path, dict(run_over)), sets, engine)
            curve = [dataclasses.replace(p, run=r) for p, r in zip(curve, runs, strict=False)]
            ref_run = runs[-1]
        clock[f"trade_off_{it}" + (f"_{refinements}" if refinements else "")] = (
            time.perf_counter() - t0
        )
        duration = float(sc.with_overrides(run_over).simulation.duration)
        found = _pick_integrable(
            curve, rule, cost, ref_run.get("peak_tau"), gains.gamma, duration, probe, say
        )
        if found is None:  # no point of the curve integrates at this step
            if refinements >= REFINEMENTS:
                raise GainError(
                    f"no point of the trade-off integrates at simulation.step = "
                    f"{sc.with_overrides(run_over).simulation.step:g} s after {REFINEMENTS} "
                    "halvings of the step; give a smaller simulation.step"
                )
            refinements += 1
            halve_step(
                "no point of the trade-off integrated at the step (each one's own run, or its "
                f"probes of the set's centre and corners, diverged within {100 * EARLY:g} % of "
                "the run), before any verification"
            )
            continue
        chosen, point = found
        tuned_gains = _gains_of(point)
        design = design_for_gains(
            gains, bounds["k_bar"], bounds["d3_bar"], gamma=point.gamma, n1=n1, m=m, margin=margin
        )
        t0 = time.perf_counter()
        say(f"verifying the pick over {size} cases of the set ...")
        tuned = over_set(tuned_gains, f"tuned_{it}", "tuned", run_over)
        clock[f"verify_{it}"] = time.perf_counter() - t0
        summary = (
            f"iteration {it}: k̄ = {bounds['k_bar']:.6g}, d̄3 = {bounds['d3_bar']:.6g}, "
            f"γ = {point.gamma:.4g}: {len(tuned.failures)} of {tuned.cases} cases failed"
        )
        history.append(
            {
                "iteration": it,
                "summary": summary,
                "failures": [f.to_dict() for f in tuned.failures[:10]],
            }
        )
        say(summary)
        for f in tuned.failures[:5]:
            say(f"  case {f.case}: {f.reason}\n    {f.command}")
        if tuned.passed or it == int(iterations):
            break
        it += 1
        if stiff(tuned, duration):  # the step, not the bounds: halve it and verify again
            halve_step(
                f"iteration {it - 1}: every failed case diverged within {100 * EARLY:g} % of "
                "the run"
            )
            continue
        bounds = widen_at(bounds, sc, failed_points(tuned)[:5], gains, factor=widen)

    t0 = time.perf_counter()
    say(f"verifying the scenario's gains on the same {size} cases ...")
    own_step = float(sc.simulation.step)
    if "simulation.step" in run_over and run_over["simulation.step"] != own_step:
        notes.append(
            f"the scenario's gains are verified at the scenario's own simulation.step = "
            f"{own_step:g} s, as the scenario runs them (they integrate there: the smaller "
            f"step {run_over['simulation.step']:g} s is the tuned K's need, and RK4's error "
            "at either step is far below the differences the comparison shows)"
        )
    reference = over_set(ref_gains, "reference", "scenario", overrides)
    clock["verify_reference"] = time.perf_counter() - t0

    lmi = _lmi_record(design, gains, bounds, n1, m, ref_run)
    cert = Certificate(
        scenario=str(path),
        uncertainty_set={**uset.describe(), "size": size, "seed": seed},
        bounds=bounds,
        givens={
            "Lambda_m": _plain(gains.Lambda_m),
            "kf": gains.kf,
            "rho4": gains.rho4,
            "margin": margin,
            "Q": None if gains.Q is None else _plain(gains.Q),
        },
        gains={k: _plain(v) for k, v in tuned_gains.items()},
        lmi=lmi,
        curve=curve,
        pick=chosen,
        tuned=tuned,
        reference=reference,
        iterations=history,
        timings=clock,
        notes=notes,
    )
    cert.write(out, plots=plots)
    say(f"certificate: {out / 'certificate.md'} ({'PASSED' if cert.passed else 'NOT PASSED'})")
    return cert


def _pick_integrable(curve, rule, cost, peak_tau_limit, gamma, duration, probe, say):
    """The rule's pick among the points whose gains integrate at the step: a point whose own
    run diverged within :data:`~holoforce.tuning.verify.EARLY` of the run, or whose ``probe``
    says why it diverged, is left out and the rule picks again; ``None`` when none is left."""
    left = list(range(len(curve)))
    while left:
        points = [curve[i] for i in left]
        chosen = pick(points, rule, cost=cost, peak_tau_limit=peak_tau_limit, gamma=gamma)
        index = left[chosen.index]
        point = curve[index]
        say(
            f"pick γ = {point.gamma:.4g}: "
            + ", ".join(f"{name} = {value}" for name, value in point.designed.items())
            + f" ({chosen.reason})"
        )
        if diverged_early(point.run, duration):
            why = f"its own run diverged at t = {point.run['diverged_at']:.4g} s"
        else:
            why = probe(point)
        if why is None:
            if len(left) < len(curve):
                reason = f"{chosen.reason}, among the points that integrate at the step"
                chosen = Pick(index, chosen.rule, reason)
            else:
                chosen = Pick(index, chosen.rule, chosen.reason)
            return chosen, point
        say(f"  γ = {point.gamma:.4g} does not integrate at the step: {why}; left out")
        left.remove(index)
    return None


def _gains_of(point: TradePoint | Gains) -> dict[str, Any]:
    """The designed gains and γ (:data:`~holoforce.tuning.verify.GAIN_KEYS`) of a trade-off
    point or of the scenario's gains."""
    if isinstance(point, TradePoint):
        return point.gains()
    return {k: getattr(point, k) for k in GAIN_KEYS}


def _plain(x: Any) -> Any:
    arr = np.asarray(x, dtype=float)
    return float(arr) if arr.ndim == 0 else arr.tolist()


def _lmi_record(design, gains: Gains, bounds, n1: int, m: int, ref_run) -> dict[str, Any]:
    conds = [_cond(c) for c in design.conditions]
    ref = [_cond(c) for c in check_conditions(gains, bounds["k_bar"], bounds["d3_bar"], n1, m)]
    also = [
        f"km ≥ sup d4: km = {gains.km:g}, sup d4 = {bounds['d4_bar']:.4g} "
        f"({'ok' if gains.km >= bounds['d4_bar'] else 'NOT met'})",
    ]
    if gains.delta is not None:
        also.append(
            f"δ ≥ sup‖ΔJ2‖: δ = {gains.delta:g}, estimated {bounds['delta']:.4g} "
            f"({'ok' if gains.delta >= bounds['delta'] else 'NOT met'})"
        )
    return {
        "min_eig": design.min_eig,
        "block_min_eigs": list(design.block_min_eigs),
        "certified_gamma": design.certified_gamma,
        "conditions": conds,
        "reference_conditions": ref,
        "conditions_hold": all(c["holds"] for c in conds) and design.min_eig > 0,
        "solver": design.solver,
        "status": design.status,
        "also_needed": also,
        "reference_run": dict(ref_run),
    }


def _cond(c) -> dict[str, Any]:
    return {
        "name": c.name,
        "expression": c.expression,
        "lhs": c.lhs,
        "rhs": c.rhs,
        "holds": c.holds,
    }
