"""The numbers a report states about a run: the paper's claims checked on it, the
reconstruction choices it used, and the same scenario under the baseline controllers.

:func:`paper_claims` checks the motion residual, the force error against Lemma 3
(:func:`lemma3_force_gain`), the projection bounds, the constraint residual and the L2
criterion (24); :func:`run_claims` adds, for any run, the L2 criterion where θ is known, the
force-extension bounds and where the force error comes from
(:mod:`holoforce.outputs.force_analysis`); :func:`reconstruction_choices` lists the choices of
the reconstruction the run used and how to switch each; :func:`run_baselines` reruns the run's
scenario (rebuilt from its log) with each baseline controller. :mod:`holoforce.outputs.report`
renders them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ..exceptions import LogError
from ..simulation.records import RunRecords
from .plots import log_meta
from .summary import summarize

#: Baseline controllers compared with the paper's law (issue #5), in the report's order.
BASELINE_KINDS = ("no_robust", "no_adaptation", "computed_torque")

#: Window (s) of the centred moving average that isolates the slow part of λ̃ and z.
LOW_PASS_WINDOW = 0.25

#: Relative residual of the least-squares fit of θ below which θ counts as known (the
#: parameterisation represents the true plant's structure): the L2 criterion then applies.
THETA_KNOWN_RESIDUAL = 1e-6

#: The ideal (rigid) constraint's criterion: |φ_true| below this after the transient (m).
RIGID_RESIDUAL = 1e-6


# --- numbers of a run --------------------------------------------------------------------------


#: The log signal of the normal_adaptive extension's estimate θ̂_n (bounded like θ̂).
NORMAL_ESTIMATE = ("theta_hat_normal",)


def _gains(meta: Mapping) -> dict:
    """The resolved gains of the run's controller, else the scenario's ``controller.gains``."""
    ctrl = meta.get("controller")
    describe = ctrl.get("describe") if isinstance(ctrl, Mapping) else None
    if isinstance(describe, Mapping) and isinstance(describe.get("gains"), Mapping):
        return dict(describe["gains"])
    scn = meta.get("scenario")
    section = scn.get("controller", {}) if isinstance(scn, Mapping) else {}
    gains = section.get("gains") if isinstance(section, Mapping) else None
    return dict(gains) if isinstance(gains, Mapping) else {}


def _options(meta: Mapping) -> dict:
    ctrl = meta.get("controller")
    describe = ctrl.get("describe") if isinstance(ctrl, Mapping) else None
    return dict(describe.get("options", {})) if isinstance(describe, Mapping) else {}


def constraint_criterion(meta: Mapping) -> dict[str, Any]:
    """How a run's constraint residual is judged: ``{"limit": m, "words": ..., "compliant": bool}``.

    The ideal engine enforces φ_true = 0: its residual is the integrator's drift, judged
    against :data:`RIGID_RESIDUAL` (1 µm). MuJoCo's contact is compliant: the tool penetrates
    the surface by what its force needs, so the residual is a penetration, judged against the
    contact's own length scale, the impedance width w = ``plant.mujoco.solimp[2]`` (the
    penetration over which MuJoCo's soft contact builds up its stiffness).
    """
    table = meta.get("scenario") if isinstance(meta.get("scenario"), Mapping) else {}
    plant = table.get("plant") if isinstance(table.get("plant"), Mapping) else {}
    if plant.get("engine") == "mujoco":
        solimp = (plant.get("mujoco") or {}).get("solimp")
        try:
            width = float(solimp[2])
        except (TypeError, IndexError, ValueError):
            width = None
        if width is not None and width > 0:
            return {
                "limit": width,
                "compliant": True,
                "words": (
                    "the contact holds (compliant: penetration |φ_true| after the transient "
                    f"below the contact's impedance width w = {width:g} m, plant.mujoco.solimp[2])"
                ),
            }
    return {
        "limit": RIGID_RESIDUAL,
        "compliant": False,
        "words": "the constraint holds (|φ_true| < 1 µm after the transient)",
    }


def _scalar(x) -> float | None:
    if x is None:
        return None
    arr = np.asarray(x, dtype=float)
    return float(arr.reshape(-1)[0]) if arr.size else None


def _moving_average(x: np.ndarray, t: np.ndarray, window: float) -> np.ndarray:
    """Centred moving average of each column over ``window`` seconds (valid part: NaN at ends)."""
    dt = float(np.median(np.diff(t)))
    k = max(1, round(window / dt))
    kernel = np.ones(k) / k
    out = np.full_like(x, np.nan, dtype=float)
    if len(t) < k:  # shorter than the window: no valid part
        return out
    half = (k - 1) // 2
    for j in range(x.shape[1]):
        valid = np.convolve(x[:, j], kernel, mode="valid")
        out[half : half + len(valid), j] = valid
    return out


def lemma3_force_gain(log, transient: float = 1.0) -> dict[str, Any] | None:
    """λ̃ against z = λ̃ + kf e_f of (21): Lemma 3's ρ⁻¹, the exact static gain, the measured one.

    Lemma 3 reads λ̃ ≈ ρ⁻¹ z with ρ = (λmin(Λf) + kf)/λmax(Λf); from (5) the exact relation is
    λ̃ = (D + a)/(D + a + kf) z, a = (1 + γ²)Λf, whose static gain is a/(a + kf). The
    measured gain is the least-squares ratio of the slow parts (moving average over
    :data:`LOW_PASS_WINDOW`) after the transient. ``None`` without a force filter (e_f).
    """
    meta = log_meta(log)
    g = _gains(meta)
    e_f = np.asarray(log.e_f, dtype=float)
    if e_f.shape[1] == 0 or not np.any(e_f) or not g:
        return None
    kf, gamma = float(g["kf"]), float(g["gamma"])
    Lf = np.atleast_2d(np.asarray(g["Lambda_f"], dtype=float))
    eig = np.linalg.eigvalsh(0.5 * (Lf + Lf.T))
    rho = (eig[0] + kf) / eig[-1]
    a = (1.0 + gamma**2) * eig
    static = a / (a + kf)
    t = np.asarray(log.t, dtype=float)
    lam_tilde = np.asarray(log.lam_d, dtype=float) - np.asarray(log.lam, dtype=float)
    z = lam_tilde + kf * e_f
    after = t >= t[0] + transient
    lt_lp = _moving_average(lam_tilde, t, LOW_PASS_WINDOW)
    z_lp = _moving_average(z, t, LOW_PASS_WINDOW)
    ok = after & np.isfinite(lt_lp).all(axis=1)
    if ok.sum() < 2:
        return None
    fitted = [
        float(np.dot(lt_lp[ok, j], z_lp[ok, j]) / np.dot(z_lp[ok, j], z_lp[ok, j]))
        for j in range(z.shape[1])
    ]
    return {
        "rho": float(rho),
        "rho_inverse": float(1.0 / rho),
        "static_gain": static.tolist(),
        "fitted_gain": fitted,
        "max_z_after": float(np.max(np.abs(z[after]))),
        "max_lam_err_after": float(np.max(np.abs(lam_tilde[after]))),
        "rms_ratio_after": float(
            np.sqrt(np.mean(lam_tilde[after] ** 2)) / np.sqrt(np.mean(z[after] ** 2))
        ),
    }


def paper_claims(log, criterion=None, transient: float | None = None) -> dict[str, Any]:
    """The paper's claims measured on a run (JSON-able).

    * ``motion``: e_m(t0), max and RMS of |e_m| after the transient and over the last 2 s;
    * ``force``: max/RMS of |λ̃| after the transient, and :func:`lemma3_force_gain`;
    * ``projection``: max_t |θ̂_i| against M_i and the variant's guarantee (M_i + ε for (11),
      M_i plus one sample's change for Remark 2's);
    * ``constraint``: max |φ_true| over the run and after the transient;
    * ``figures``: the numbers matching the paper's figures (peak q̇1, λ̃ range, θ̂(T), τ);
    * ``criterion``: the L2 criterion's summary (when ``criterion`` is given).
    """
    meta = log_meta(log)
    t = np.asarray(log.t, dtype=float)
    if len(t) < 2:
        raise LogError("the report needs a log with at least 2 samples")
    if transient is None:
        transient = float(meta.get("transient", 1.0))
    e_m = np.asarray(log.e_m, dtype=float)
    lam_tilde = np.asarray(log.lam_d, dtype=float) - np.asarray(log.lam, dtype=float)
    after = t >= t[0] + transient
    if np.count_nonzero(after) < 2:  # a run no longer than its transient: no "after" numbers
        after[:] = False
    last = t >= t[-1] - 2.0

    def mx(x, mask):
        return float(np.max(np.abs(x[mask]))) if mask.any() and x.size else None

    def rms(x, mask):
        return float(np.sqrt(np.mean(np.sum(x[mask] ** 2, axis=1)))) if mask.any() else None

    theta = np.asarray(log.theta_hat, dtype=float)
    projection = None
    records = RunRecords.from_meta(meta)  # typed: the resolved law's M, ε and projection
    M = records.theta_bounds
    if theta.shape[1] and M is not None:
        law = records.law
        eps = float(law.gains.epsilon)
        # θ̂ and, with the normal_adaptive extension, θ̂_n: the same projection bounds both
        extra = getattr(log, "extra", {}) or {}
        estimates = [theta] + [np.asarray(extra[k], float) for k in NORMAL_ESTIMATE if k in extra]
        peak = np.max([np.max(np.abs(x), axis=0) for x in estimates], axis=0)
        kind = law.options.projection
        # (11) guarantees M_i + ε; Remark 2 stops a component after the step that crosses M_i,
        # so its bound is M_i plus the largest one-sample change of θ̂_i
        step = 0.0
        if len(theta) > 1:
            step = np.max([np.max(np.abs(np.diff(x, axis=0)), axis=0) for x in estimates], axis=0)
        limit = M + (eps if kind == "pomet_praly" else step)
        projection = {
            "kind": kind,
            "M": M.tolist(),
            "epsilon": eps,
            "max_abs": peak.tolist(),
            "exceeds_M": [i + 1 for i in range(len(M)) if peak[i] > M[i]],
            "bound": limit.tolist(),
            "max_ratio_to_bound": float(np.max(peak / limit)),
            "holds": bool(np.all(peak < limit)) if kind != "none" else None,
        }
    q1 = np.asarray(log.q, dtype=float)[:, _q1(meta)]
    dq1 = np.asarray(log.dq, dtype=float)[:, _q1(meta)]
    tau = np.asarray(log.tau, dtype=float)
    i_dq = int(np.argmax(np.abs(dq1[:, 0])))
    claims = {
        "transient": transient,
        "motion": {
            "e_m0": float(np.max(np.abs(e_m[0]))),
            "max_after": mx(e_m, after),
            "rms_after": rms(e_m, after),
            "max_last_2s": mx(e_m, last),
            "rms_last_2s": rms(e_m, last),
        },
        "force": {
            "max_after": mx(lam_tilde, after),
            "rms_after": rms(lam_tilde, after),
            "max_last_2s": mx(lam_tilde, last),
            "lemma3": lemma3_force_gain(log, transient),
        },
        "projection": projection,
        "constraint": {
            "max_phi": mx(np.asarray(log.phi, dtype=float), np.ones(len(t), dtype=bool)),
            "max_phi_after": mx(np.asarray(log.phi, dtype=float), after),
            "criterion": constraint_criterion(meta),
        },
        "figures": {
            "q1_range": [float(q1.min()), float(q1.max())],
            "peak_dq1": float(dq1[i_dq, 0]),
            "peak_dq1_time": float(t[i_dq]),
            "lam_err_range": [float(lam_tilde.min()), float(lam_tilde.max())],
            "lam_err_range_after": (
                [float(lam_tilde[after].min()), float(lam_tilde[after].max())]
                if after.any() else None
            ),
            "theta_final": theta[-1].tolist() if theta.shape[1] else [],
            "theta_range": (
                [theta.min(axis=0).tolist(), theta.max(axis=0).tolist()] if theta.shape[1] else []
            ),
            "tau_min": tau.min(axis=0).tolist(),
            "tau_max": tau.max(axis=0).tolist(),
            "tau_peak_time": [
                float(t[int(np.argmax(np.abs(tau[:, j])))]) for j in range(tau.shape[1])
            ],
            "tau_range_after": (
                [tau[after].min(axis=0).tolist(), tau[after].max(axis=0).tolist()]
                if after.any() else None
            ),
        },
        "criterion": criterion.summary() if criterion is not None else None,
    }
    return claims


def _q1(meta: Mapping) -> list[int]:
    part = meta.get("partition")
    if isinstance(part, Mapping) and "q1" in part:
        return [int(i) for i in part["q1"]]
    return [0]


def reconstruction_choices(log) -> list[tuple[str, str, str]]:
    """(choice, value in this run, how to switch it) for the choices of docs/reconstruction.md."""
    meta = log_meta(log)
    scn = meta.get("scenario") if isinstance(meta.get("scenario"), Mapping) else {}
    choices = meta.get("choices") if isinstance(meta.get("choices"), Mapping) else {}
    options = _options(meta)
    g = _gains(meta)
    initial = meta.get("initial") if isinstance(meta.get("initial"), Mapping) else {}
    plant = scn.get("plant", {}) if isinstance(scn, Mapping) else {}
    tf = plant.get("tangential_friction", {}) if isinstance(plant, Mapping) else {}
    five = options.get("five_reading", "rho4")
    direction = choices.get("tangential_friction_direction") or tf.get("direction", "tangent")
    projected = initial.get("projected", choices.get("project_initial_state"))
    kappa = choices.get("kappa")
    rows = [
        (
            "printed \"= 5\" (item 1)",
            "ρ4 = 5 (δ not printed)" if five == "rho4" else "δ = 5",
            '`controller.options.five_reading = "rho4" | "delta"`',
        ),
        ("δ, bound on ‖ΔJ2‖ in (13)", _fmt(g.get("delta")), "`controller.gains.delta`"),
        ("ρ4 (4th block of P)", _fmt(g.get("rho4")), "`controller.gains.rho4`"),
        (
            "wall friction ϑ3, ϑ4 (item 6)",
            "along the wall (paper y, tangent)" if direction == "tangent"
            else "along the normal (paper x, the printed vector order; with ẋ)"
            if direction == "normal"
            else "none",
            '`plant.tangential_friction.direction = "tangent" | "normal"`',
        ),
        (
            "initial state (item 7)",
            (
                f"projected onto the true wall: q {_fmt(initial.get('q_given'))} → "
                f"{_fmt(initial.get('q0'))}, q̇ → {_fmt(initial.get('dq0'))}"
                if projected
                else f"not projected: q(0) = {_fmt(initial.get('q0'))}, |φ(0)| = "
                f"{_fmt(initial.get('phi0'))} (Baumgarte pulls it onto the wall)"
            ),
            "`plant.initial.project = true | false` (with false also "
            "`simulation.project_every_step = false`)",
        ),
        (
            "M*, C*, F*, A* evaluated at (item 8)",
            options.get("evaluate_at", "measured"),
            '`controller.options.evaluate_at = "measured" | "nominal_manifold"`',
        ),
        (
            "J*, J̇* evaluated at",
            options.get("jacobian_at", "nominal_manifold"),
            '`controller.options.jacobian_at`',
        ),
        (
            "projection (item 9)",
            f"{options.get('projection', 'pomet_praly')}, ε = {_fmt(g.get('epsilon'))}",
            '`controller.options.projection = "pomet_praly" | "simplified" | "none"`',
        ),
        ("θ̂(0) (not printed)", _fmt(g.get("theta0")), "`controller.gains.theta0`"),
        ("M_i (not printed)", _fmt(g.get("M")), "`controller.gains.M`"),
        (
            "nominal model factor κ (item 4)",
            _fmt(kappa),
            "`robot.parameterization.kappa`",
        ),
        ("e_f(0), sign(0)", "0, 0", "—"),
    ]
    return rows


def _fmt(x, digits: int = 6) -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return str(x).lower()
    if isinstance(x, int | float | np.floating):
        return f"{float(x):.{digits}g}"
    if isinstance(x, Sequence) and not isinstance(x, str):
        return "[" + ", ".join(_fmt(v, digits) for v in x) + "]"
    return str(x)


# --- any run -----------------------------------------------------------------------------------


def integral_bound(log) -> dict[str, Any] | None:
    """max_t |η_i| of the integral extension against its guarantee (1 + ε/L) L (else None)."""
    from ..control.force_extension import INTEGRAL_EPSILON
    from ..control.gains import DEFAULT_INTEGRAL_LIMIT

    extra = getattr(log, "extra", {}) or {}
    if "force_integral" not in extra:
        return None
    g = _gains(log_meta(log))
    limit = float(g.get("integral_limit") or DEFAULT_INTEGRAL_LIMIT)
    eta = np.asarray(extra["force_integral"], dtype=float)
    peak = float(np.max(np.abs(eta))) if eta.size else 0.0
    bound = (1.0 + INTEGRAL_EPSILON) * limit
    return {"limit": limit, "bound": bound, "max_abs": peak, "holds": bool(peak < bound)}


def run_claims(log, simulation=None, criterion: bool = True) -> dict[str, Any]:
    """:func:`paper_claims` of any run, with what the generic report adds (JSON-able).

    * ``criterion``: the L2 criterion (24) where it applies: the paper's law (or a variant
      with θ̂ and e_f) and θ known, i.e. the least-squares θ on the true plant fits to a
      relative residual below :data:`THETA_KNOWN_RESIDUAL` (``theta_fit_residual``);
    * ``force_sources``: :func:`~holoforce.outputs.force_analysis.force_error_sources`;
    * ``integral``: :func:`integral_bound`; ``force_extension``: the run's option.

    Args:
        log: the run's log.
        simulation: the run's :class:`~holoforce.simulation.Simulation` (default: rebuilt).
        criterion: compute the L2 criterion (the costliest part: M_r along the log).
    """
    from ..control import RobustAdaptiveController
    from .criterion import l2_criterion_of_run, true_parameters
    from .force_analysis import force_error_sources, force_extension_of
    from .rebuild import simulation_of

    sim = simulation if simulation is not None else simulation_of(log)
    crit, fit = None, None
    if criterion and isinstance(sim.controller, RobustAdaptiveController):
        theta, fit = true_parameters(sim.parameterization, sim.plant.robot, sim.plant.friction)
        if fit < THETA_KNOWN_RESIDUAL:
            crit = l2_criterion_of_run(log, sim, theta=theta)
    claims = paper_claims(log, crit)
    claims["theta_fit_residual"] = fit
    claims["force_extension"] = force_extension_of(log_meta(log))
    claims["integral"] = integral_bound(log)
    after = np.asarray(log.t) >= log.t[0] + claims["transient"]
    claims["force_sources"] = force_error_sources(log, sim) if after.sum() >= 2 else None
    return claims


# --- baselines ---------------------------------------------------------------------------------


def run_baselines(
    log,
    kinds: Sequence[str] = BASELINE_KINDS,
    overrides: Mapping[str, Any] | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, dict]:
    """Run the same scenario as ``log`` with each baseline controller; their summaries.

    The scenario is rebuilt from ``log.meta["scenario"]`` with ``controller.kind`` replaced
    (and ``overrides``); a baseline that diverges is reported by its partial log's summary,
    with ``diverged`` set. The baselines keep the run's ``controller.force_extension`` (no_robust
    and no_adaptation: the same law without v_a or without adaptation; computed_torque has its
    own integral force feedback and ignores it). A run with a force extension also gets the
    paper's law without it, as ``"paper (force_extension = none)"``, first.
    """
    from ..exceptions import DivergenceError
    from .force_analysis import force_extension_of
    from .rebuild import simulation_of

    runs = [(kind, {"controller.kind": kind}) for kind in kinds]
    if force_extension_of(log_meta(log)) != "none":
        none = {"controller.kind": "paper", "controller.force_extension": "none"}
        runs.insert(0, ("paper (force_extension = none)", none))
    out = {}
    for kind, changes in runs:
        if progress is not None:
            progress(kind)
        sim = simulation_of(log, {**dict(overrides or {}), **changes})
        try:
            blog = sim.run()
        except DivergenceError as exc:
            if exc.log is None:
                out[kind] = {"diverged": {"time": exc.time, "message": str(exc)}}
                continue
            blog = exc.log
        out[kind] = {**summarize(blog), "criterion_lhs": criterion_lhs(blog)}
    return out


def criterion_lhs(log) -> float | None:
    """γ² ∫ eᵀQe of (6) with the run's γ (e_f = 0 for laws without a force filter)."""
    from .criterion import _cumtrapz, criterion_error

    g = _gains(log_meta(log))
    gamma = g.get("gamma")
    if gamma is None:
        return None
    e_f = np.asarray(log.e_f, dtype=float)
    if e_f.shape[1] == 0:
        e_f = np.zeros((len(log.t), np.asarray(log.lam).shape[1]))
    e = criterion_error(log.s, log.e_m, e_f, float(gamma))
    if not np.isfinite(e).all():
        return None
    Q = g.get("Q")
    Q = np.eye(e.shape[1]) if Q is None else np.asarray(Q, dtype=float)
    if Q.ndim == 0:
        Q = float(Q) * np.eye(e.shape[1])
    rate = float(gamma) ** 2 * np.einsum("ni,ij,nj->n", e, Q, e)
    return float(_cumtrapz(rate, np.asarray(log.t, dtype=float))[-1])
