"""``report.md`` of a run of the paper's example: figures and metrics beside the paper's.

For a run of ``examples/paper_two_link.toml`` (Chiu, Lian & Wu 2004, Section 4) the report
shows

* the reconstruction choices the run used (docs/reconstruction.md#choices: the reading of
  the printed "= 5", δ, the direction of the wall friction, whether the initial state was
  projected, where the nominal terms are evaluated, the projection variant, θ̂(0), M_i, κ);
* Figs. 2–6 beside what the paper's figures show (their axes and labels, as far as the text
  extraction of the paper keeps them) and the matching numbers of this run;
* the summary metrics, the checks of the paper's claims (:func:`paper_claims`: motion residual,
  force error against Lemma 3, projection bounds, constraint residual, the L2 criterion (24)),
  and, when given, the same scenario under the baseline controllers.

:func:`write_paper_report` is what ``holoforce run`` calls (``holoforce.outputs.hooks``) for
the paper's example; every other run gets :func:`write_run_report`: its metrics with units, its
figures, the law's guarantees checked on it (the same rows as the paper's claims, the L2
criterion where θ is known, the bound of the integral extension) and where its force error
comes from (:mod:`holoforce.outputs.force_analysis`), with the baselines when asked.
"""
from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

from .. import atomic
from .claims import (
    constraint_criterion,
    paper_claims,
    reconstruction_choices,
    run_claims,
)
from .force_analysis import plain_reading
from .plots import PAPER_FIGURES, RUN_PLOTS, log_meta
from .summary import FORCE_ERROR_SHARE, force_error_note, summarize

#: File name of the report in a run's folder.
REPORT_FILE = "report.md"

#: File name of the baselines' summaries (``--baselines``).
BASELINES_FILE = "baselines.json"


#: What the paper's Figs. 2–6 show, from its text extraction (axis ticks and curve labels).
PAPER_FIGURE_TEXT = {
    "fig2_position": (
        "Fig. 2, joint-1 position: q1(t) against q1d(t) = π/4 + ½ sin t over 0–10 s. The "
        "extraction keeps rad ticks 0, 0.2, …, 1 (q1d itself spans 0.29–1.29 rad)."
    ),
    "fig3_velocity": (
        "Fig. 3, joint-1 velocity: q̇1(t) against q̇1d(t); axis −1.5 … 3 rad/s, with q̇1 "
        "labelled near the top: a peak of about 3 rad/s at the start."
    ),
    "fig4_force_error": (
        "Fig. 4, force tracking error λ̃(t); axis −2 … 3 N. The text: \"the abrupt impulses "
        "arise mainly due to the disturbance of friction force\"."
    ),
    "fig5_estimates": (
        "Fig. 5, estimated parameters; axis 0 … 3.5. θ̂4 and θ̂1 are labelled at the top "
        "(≈ 3–3.5), θ̂2 near 1, θ̂3 near 0.5, θ̂6 and θ̂5 at the bottom."
    ),
    "fig6_torques": (
        "Fig. 6, control inputs, joint 1 solid and joint 2 dashed; axis −50 … 150 N·m."
    ),
}


# --- the markdown ------------------------------------------------------------------------------


def _num(x, unit: str = "", digits: int = 4) -> str:
    if x is None:
        return "n/a"
    if isinstance(x, Sequence) and not isinstance(x, str):
        return "[" + ", ".join(_num(v, "", digits) for v in x) + "]" + (f" {unit}" if unit else "")
    if not math.isfinite(float(x)):
        return str(x)
    return f"{float(x):.{digits}g}" + (f" {unit}" if unit else "")


def _figure_rows(claims: dict, summary: dict) -> list[tuple[str, str]]:
    f, mo, fo = claims["figures"], claims["motion"], claims["force"]
    n_tau = len(f["tau_max"])
    tau_text = "; ".join(
        f"τ{j + 1} ∈ [{_num(f['tau_min'][j])}, {_num(f['tau_max'][j])}] N·m "
        f"(peak at t = {_num(f['tau_peak_time'][j], 's', 3)})"
        for j in range(n_tau)
    )
    if f.get("tau_range_after"):
        lo, hi = f["tau_range_after"]
        tau_text += "; after the transient " + ", ".join(
            f"τ{j + 1} ∈ [{_num(lo[j], '', 3)}, {_num(hi[j], '', 3)}]" for j in range(n_tau)
        )
    lam_after = f.get("lam_err_range_after")
    return [
        (
            "fig2_position",
            f"q1 ∈ [{_num(f['q1_range'][0])}, {_num(f['q1_range'][1])}] rad; e_m(0) = "
            f"{_num(mo['e_m0'], 'rad')}, max |e_m| after {claims['transient']:g} s = "
            f"{_num(mo['max_after'], 'rad')}, over the last 2 s = {_num(mo['max_last_2s'], 'rad')}",
        ),
        (
            "fig3_velocity",
            f"peak q̇1 = {_num(f['peak_dq1'], 'rad/s')} at t = {_num(f['peak_dq1_time'], 's', 3)}",
        ),
        (
            "fig4_force_error",
            f"λ̃ ∈ [{_num(f['lam_err_range'][0])}, {_num(f['lam_err_range'][1])}] N over the run"
            + (
                f", [{_num(lam_after[0])}, {_num(lam_after[1])}] N after the transient; RMS "
                f"{_num(fo['rms_after'], 'N')}"
                if lam_after else ""
            ),
        ),
        (
            "fig5_estimates",
            f"θ̂(T) = {_num(f['theta_final'], '', 4)}; range min {_num(f['theta_range'][0], '', 3)},"
            f" max {_num(f['theta_range'][1], '', 3)}" if f["theta_final"] else "no estimates",
        ),
        ("fig6_torques", tau_text),
    ]


def _row(*cells) -> str:
    """One markdown table row; a "|" inside a cell is escaped (GFM)."""
    return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"


def _claims_section(
    claims: dict, heading: str = "The paper's claims on this run", share: float | None = None
) -> list[str]:
    """The claims table; ``share``: the force error's share of λd (summary.json's
    ``force_error_share``), said beside "bounded" when it exceeds :data:`FORCE_ERROR_SHARE`."""
    mo, fo, pr, co, cr = (
        claims["motion"], claims["force"], claims["projection"], claims["constraint"],
        claims["criterion"],
    )  # fmt: skip
    T = claims["transient"]
    rows = [
        (
            "motion error converges to a small residual (< 5 % of e_m(0) over the last 2 s)",
            f"e_m(0) = {_num(mo['e_m0'], 'rad')}; after {T:g} s max {_num(mo['max_after'], 'rad')}"
            f", RMS {_num(mo['rms_after'], 'rad')}; last 2 s max {_num(mo['max_last_2s'], 'rad')},"
            f" RMS {_num(mo['rms_last_2s'], 'rad')}",
            _verdict(
                None if mo["e_m0"] == 0.0  # starts on the reference: no residual to compare
                else mo["max_last_2s"] is not None and mo["max_last_2s"] < 0.05 * mo["e_m0"]
            ),
        )
    ]
    l3 = fo.get("lemma3")
    force = f"max |λ̃| after {T:g} s {_num(fo['max_after'], 'N')}, RMS {_num(fo['rms_after'], 'N')}"
    if l3:
        rows.append(
            (
                "force error bounded, of the size Lemma 3 predicts",
                f"{force}; z = λ̃ + kf e_f of (21): max |z| {_num(l3['max_z_after'], 'N')}; "
                f"slow-part gain λ̃/z = {_num(l3['fitted_gain'], '', 3)} against the exact static "
                f"gain (1+γ²)Λf/((1+γ²)Λf+kf) = {_num(l3['static_gain'], '', 3)} and Lemma 3's "
                f"ρ⁻¹ = {_num(l3['rho_inverse'], '', 3)}",
                _force_verdict(claims.get("force_extension", "none")) + _large(share),
            )
        )
    else:
        verdict = "(no force filter: Lemma 3 does not apply)" + _large(share)
        rows.append(("force error bounded", force, verdict))
    if pr:
        rows.append(
            (
                "estimates bounded by the projection (|θ̂_i| < M_i + ε for (11))",
                f"max_t |θ̂_i| = {_many(pr['max_abs'], 4)} against M = {_many(pr['M'], 5)}, "
                f"ε = {_num(pr['epsilon'])} ({pr['kind']}); above M_i: "
                f"{pr['exceeds_M'] or 'none'}; largest |θ̂_i| / bound = "
                f"{_num(pr['max_ratio_to_bound'], '', 4)}",
                _verdict(pr["holds"]),
            )
        )
    eta = claims.get("integral")
    if eta:
        rows.append(
            (
                "force integral bounded by its anti-windup (|η_i| < 1.1 L)",
                f"max_t |η_i| = {_num(eta['max_abs'], 'N')} against L = {_num(eta['limit'], 'N')}"
                f" (bound {_num(eta['bound'], 'N')})",
                _verdict(eta["holds"]),
            )
        )
    phi_after = co["max_phi_after"]
    judge = co.get("criterion") or constraint_criterion({})
    rows.append(
        (
            judge["words"],
            f"max |φ_true| = {_num(co['max_phi'], 'm', 3)} over the run, "
            f"{_num(phi_after, 'm', 3)} after {T:g} s"
            + (
                f" ({100 * phi_after / judge['limit']:.2g} % of w)"
                if judge["compliant"] and phi_after is not None else ""
            ),
            _verdict(None if phi_after is None else phi_after < judge["limit"]),
        )
    )
    if cr:
        rows.append(
            (
                f"L2 criterion (24) for γ = {_num(cr['gamma'])}, for every T",
                f"γ²∫eᵀQe = {_num(cr['lhs'])} ≤ V(t0) + ∫(1/kθ)‖θ̃‖² + ∫‖λ̃‖²/(4ρ4γ²) = "
                f"{_num(cr['V0'])} + {_num(cr['theta_term'])} + {_num(cr['force_term'])} = "
                f"{_num(cr['rhs'])} (d1 = {_num(cr['d1'])}); smallest margin over T "
                f"{_num(cr['min_margin'])}; ratio at T {_num(cr['ratio'], '', 3)}",
                _verdict(cr["holds"]),
            )
        )
    lines = [f"## {heading}", "", _row("claim", "measured", "verdict")]
    lines += ["|---|---|---|", *(_row(*r) for r in rows), ""]
    if cr and "theta_fit_residual" in claims:
        lines += [
            "The L2 criterion is computed with d1 = 0 (the smallest right-hand side (24) "
            "allows: a non-negative margin shows it for any d1) and θ the least-squares fit of "
            "the parameterisation on the true plant (relative residual "
            f"{_num(claims['theta_fit_residual'], '', 2)}: θ is known). Smallest margin over T "
            f"{_num(cr['min_margin'])}; the disturbance energy ∫d1² the run needed "
            f"{_num(max(cr['dissipation_max'], 0.0))}."
            + (
                " With a force extension (24) is no longer the theorem's: the margin is measured."
                if claims.get("force_extension", "none") != "none" else ""
            ),
            "",
        ]
    elif cr:
        lines += [
            "The L2 criterion is computed with d1 = 0, the smallest right-hand side the paper "
            "allows (d1 bounds the disturbance part of sᵀE1ᵀw through a-priori bounds that it "
            "does not print), so a non-negative margin shows (24) for any d1. θ̃ = θ − θ̂ with θ "
            "the printed true parameters (Y θ = the κ-model of the true arm; the unstructured "
            "(1 − κ) part stays in w, as in the paper's proof). The integrated dissipation "
            "inequality (23), which keeps V(T) = "
            f"{_num(cr['V_final'])}: V(T) − V(t0) + γ²∫eᵀQe − ∫(1/kθ)‖θ̃‖² − ∫‖λ̃‖²/(4ρ4γ²) = "
            f"{_num(cr['dissipation_final'])} (largest over T: {_num(cr['dissipation_max'])}); "
            "where positive it is the energy ∫d1² the disturbance must supply. Pointwise, (23) "
            f"needs d1(t)² ≥ V̇ + γ²eᵀQe − (1/kθ)‖θ̃‖² − ‖λ̃‖²/(4ρ4γ²) at "
            f"{100 * cr['fraction_d1_needed']:.1f} % of the samples; the smallest constant d1 "
            f"for all of them is {_num(cr['d1_needed'])}.",
            "",
        ]
        ideal = claims.get("criterion_ideal")
        if ideal:
            lines += [
                "With the *ideal* θ instead (Y θ = the true arm itself, (5/4)θ for the inertial "
                f"part, which breaks |θ_i| ≤ M_i): right-hand side {_num(ideal['rhs'])}, smallest "
                f"margin {_num(ideal['min_margin'])} ({_verdict(ideal['holds'])}).",
                "",
            ]
    return lines


#: Longest vector written out in a claims row (longer ones: their extremes).
MAX_LISTED = 8


def _many(values: Sequence, digits: int) -> str:
    """A vector, or for a long one (many parameters) its range and size."""
    if len(values) <= MAX_LISTED:
        return _num(values, "", digits)
    lo, hi = _num(min(values), "", digits), _num(max(values), "", digits)
    return f"{len(values)} values in [{lo}, {hi}]"


def _large(share: float | None) -> str:
    """What the claims table adds to "bounded" when the force misses its target."""
    if share is None or share <= FORCE_ERROR_SHARE:
        return ""
    return f"; **but large: {100 * share:.0f} % of λd** (see where it comes from, below)"


def _force_verdict(extension: str) -> str:
    if extension == "integral":
        return "bounded; Lemma 3 is the paper's loop: the integral loop's static gain is 0"
    if extension == "composite":
        return "bounded; the static gain is the paper's, z itself is learned"
    if extension == "normal_adaptive":
        return "bounded; the paper's static gain, on what the learned normal feedforward leaves"
    return "bounded; the gain is the exact static one, not ρ⁻¹"


def _verdict(ok) -> str:
    return "n/a" if ok is None else ("holds" if ok else "**fails**")


BASELINE_COLUMNS = (
    ("rms_e_m_after", "RMS e_m after (rad)"),
    ("max_e_m_after", "max e_m after (rad)"),
    ("rms_lam_err_after", "RMS λ̃ after (N)"),
    ("max_lam_err_after", "max λ̃ after (N)"),
    ("peak_tau", "peak τ (N·m)"),
    ("max_phi", "max φ (m)"),
    ("criterion_lhs", "γ²∫eᵀQe"),
)


def baseline_table(rows: Mapping[str, Mapping]) -> list[str]:
    """A markdown table of summaries, one row per controller (the paper's law first)."""
    lines = [
        "| controller | " + " | ".join(label for _, label in BASELINE_COLUMNS) + " |",
        "|---|" + "---|" * len(BASELINE_COLUMNS),
    ]
    for kind, s in rows.items():
        cells = []
        for key, _ in BASELINE_COLUMNS:
            cells.append(_num(s.get(key), "", 4))
        note = " (diverged)" if s.get("diverged") else ""
        lines.append(_row(f"{kind}{note}", *cells))
    return lines


def build_report(
    log,
    summary: Mapping | None = None,
    claims: Mapping | None = None,
    baselines: Mapping[str, Mapping] | None = None,
    figures: Sequence[str] = PAPER_FIGURES,
) -> str:
    """The markdown text of ``report.md``; figures are linked by name (``fig2_position.png``)."""
    meta, summary, sim, ctrl = _context(log, summary)
    claims = dict(claims) if claims is not None else paper_claims(log)
    name = meta.get("scenario_name") or "run"
    lines = [
        f"# {name}: Chiu, Lian & Wu (2004), Section 4",
        "",
        f"Scenario `{meta.get('scenario_path') or '<scenario>'}`"
        + (f" with overrides `{json.dumps(meta['overrides'])}`" if meta.get("overrides") else "")
        + f"; controller `{ctrl.get('kind', '?')}`; {_num(summary.get('duration'), 's')} simulated "
        f"with {sim.get('integrator', '?')} at h = {_num(sim.get('step'), 's')}"
        + (
            f" in {_num(summary.get('wall_time'), 's', 3)} of wall time"
            if summary.get("wall_time") else ""
        )
        + ". The reconstruction of the paper is docs/theory.md; rfc/0007-validation.md says what "
        "is validated and how.",
        *_backend_lines(summary),
        "",
        "## Reconstruction choices of this run",
        "",
        "| choice (its item in docs/reconstruction.md) | this run | switch |",
        "|---|---|---|",
    ]
    lines += [_row(a, b, c) for a, b, c in reconstruction_choices(log)]
    lines += [
        "",
        "## Figures 2–6 beside the paper's",
        "",
        "| this run | the paper's figure | this run's numbers |",
        "|---|---|---|",
    ]
    for fig, numbers in _figure_rows(claims, summary):
        if fig not in figures:
            continue
        lines.append(_row(f"![{fig}]({fig}.png)", PAPER_FIGURE_TEXT[fig], numbers))
    lines += ["", "## Metrics (summary.json)", "", "| metric | value |", "|---|---|"]
    for key in (
        "rms_e_m", "max_e_m", "rms_e_m_after", "max_e_m_after", "rms_lam_err", "max_lam_err",
        "rms_lam_err_after", "max_lam_err_after", "peak_tau", "peak_tau_per_joint",
        "theta_hat_final", "max_phi", "realtime_factor",
    ):  # fmt: skip
        lines.append(_row(key, _num(summary.get(key), "", 5)))
    lines.append("")
    lines += _claims_section(claims, share=summary.get("force_error_share"))
    lines += contact_section(summary.get("contact"))
    note = (
        "no_robust: v_a = 0 in (9); no_adaptation: θ̂ = θ̂(0); computed_torque: reduced-order "
        "computed torque on the nominal physical arm with integral force feedback "
        "(holoforce/control/baselines.py). \"after\" = after the transient."
    )
    lines += _baselines_section(summary, claims, ctrl, baselines, note)
    return "\n".join(lines)


def _baselines_section(summary, claims, ctrl, baselines, note: str) -> list[str]:
    """The baselines' table beside this run's row, or how to get it."""
    lines = ["## Baselines on the same scenario", ""]
    if baselines:
        paper_row = {**summary, "criterion_lhs": (claims.get("criterion") or {}).get("lhs")}
        lines += baseline_table({ctrl.get("kind", "paper"): paper_row, **baselines})
        lines += ["", note]
    else:
        lines.append("Not run (use `holoforce run --baselines`).")
    return [*lines, ""]


def _context(log, summary: Mapping | None) -> tuple[dict, dict, Mapping, Mapping]:
    """(meta, summary, simulation options, controller) of a log, for a report's header."""
    meta = log_meta(log)
    summary = dict(summary) if summary is not None else summarize(log)
    sim = meta.get("simulation", {}) if isinstance(meta.get("simulation"), Mapping) else {}
    ctrl = meta.get("controller", {}) if isinstance(meta.get("controller"), Mapping) else {}
    return meta, summary, sim, ctrl


#: What each figure of :func:`~holoforce.outputs.plots.plot_run` shows.
RUN_FIGURE_TEXT = {
    "tracking": "motion: q1 against q1d, and e_m (rad or m)",
    "force": "force: λ against λd, and λ̃ = λd − λ (N)",
    "estimates": "estimates θ̂ with their bounds ±M_i",
    "torques": "joint torques τ (N·m or N)",
    "residual": "true constraint residual |φ_true| (log scale)",
}

#: The summary metrics of the generic report: (key, words, unit).
RUN_METRICS = (
    ("rms_e_m_after", "RMS ‖e_m‖ after the transient", "rad (m for prismatic q1)"),
    ("max_e_m_after", "max |e_m,i| after the transient", "rad (m for prismatic q1)"),
    ("rms_e_m", "RMS ‖e_m‖ over the run", "rad"),
    ("rms_lam_err_after", "RMS ‖λ̃‖ after the transient", "N"),
    ("max_lam_err_after", "max |λ̃_i| after the transient", "N"),
    ("rms_lam_err", "RMS ‖λ̃‖ over the run", "N"),
    ("peak_tau", "peak |τ_i|", "N·m"),
    ("peak_tau_per_joint", "peak |τ_i| per joint", "N·m"),
    ("max_phi", "max |φ_true|", "m"),
    ("duration", "simulated", "s"),
    ("wall_time", "wall time", "s"),
    ("realtime_factor", "real-time factor", "simulated s / wall s"),
)


def _force_sources_section(numbers: Mapping | None, note: str | None = None) -> list[str]:
    lines = ["## Where the force error comes from", ""]
    if note is not None:
        lines += [f"**{note}**", ""]
    if not numbers:
        return [*lines, "Not computed (the run is shorter than its transient).", ""]
    lines += ["| source of z = f − λ | RMS after the transient (N) | share of z |", "|---|---|---|"]
    for s in numbers["sources"].values():
        share = "n/a" if s["share"] is None else f"{100 * s['share']:.1f} %"
        lines.append(_row(s["words"], _num(s["rms"], "", 3), share))
    lines += [
        "",
        *plain_reading(numbers),
        "",
        "The split is exact (max |z − Σ sources| = "
        f"{_num(numbers['identity_residual'], '', 2)} N): the dependent-joint rows of the true "
        "dynamics at the logged (t, q, q̇, τ), with q̈ and λ from the true plant "
        "(holoforce/outputs/force_analysis.py).",
        "",
    ]
    return lines


def build_run_report(
    log,
    summary: Mapping | None = None,
    claims: Mapping | None = None,
    baselines: Mapping[str, Mapping] | None = None,
    figures: Sequence[str] = RUN_PLOTS,
) -> str:
    """The markdown of ``report.md`` for any run (``claims``: :func:`run_claims`)."""
    meta, summary, sim, ctrl = _context(log, summary)
    claims = dict(claims) if claims is not None else run_claims(log)
    ext = claims.get("force_extension", "none")
    lines = [
        f"# {meta.get('scenario_name') or 'run'}: run report",
        "",
        f"Scenario `{meta.get('scenario_path') or '<scenario>'}`"
        + (f" with overrides `{json.dumps(meta['overrides'])}`" if meta.get("overrides") else "")
        + f"; controller `{ctrl.get('kind', '?')}`, force extension `{ext}`; "
        f"{_num(summary.get('duration'), 's')} simulated with {sim.get('integrator', '?')} at "
        f"h = {_num(sim.get('step'), 's')}; transient {_num(claims['transient'], 's')}.",
        *_backend_lines(summary),
        "",
        "## Metrics (summary.json)",
        "",
        "| metric | value |",
        "|---|---|",
    ]
    for key, words, unit in RUN_METRICS:
        lines.append(_row(f"{words} (`{key}`)", _num(summary.get(key), unit, 4)))
    lines += ["", "## Figures", "", "| figure | what it shows |", "|---|---|"]
    lines += [_row(f"![{f}]({f}.png)", RUN_FIGURE_TEXT.get(f, f)) for f in figures]
    lines.append("")
    share = summary.get("force_error_share")
    lines += _claims_section(claims, heading="The law's guarantees on this run", share=share)
    lines += _force_sources_section(claims.get("force_sources"), force_error_note(summary))
    lines += contact_section(summary.get("contact"))
    note = (
        "no_robust: v_a = 0 in (9); no_adaptation: θ̂ = θ̂(0); computed_torque: reduced-order "
        "computed torque on the nominal robot with integral force feedback; the first two "
        "keep the run's force extension (holoforce/outputs/claims.py run_baselines)."
    )
    lines += _baselines_section(summary, claims, ctrl, baselines, note)
    return "\n".join(lines)


def _backend_lines(summary: Mapping) -> list[str]:
    """``Backend: python (why)`` (the finite-difference note of an opaque φ included)."""
    backend = summary.get("backend")
    if not isinstance(backend, Mapping) or not backend.get("name"):
        return []
    reason = backend.get("reason")
    return ["", f"Backend: {backend['name']}" + (f" ({reason})." if reason else ".")]


def contact_section(contact: Mapping | None) -> list[str]:
    """The lift-offs and impacts of a run on a contact engine (``summary["contact"]``)."""
    if not contact:
        return []
    def times(key: str) -> str:
        values = contact.get(key) or []
        return ", ".join(f"{x:.3f}" for x in values) + (" …" if len(values) >= 20 else "") or "–"

    return [
        "## Contact (MuJoCo engine)",
        "",
        "The plant's contact is unilateral: the tool may lift off the true surface. λ is then 0",
        "and the 3-D view hides the measured force arrow (the desired force's stays).",
        "",
        "| | value |",
        "|---|---|",
        _row("first contact", _num(contact.get("first_contact"), "s")),
        _row("lift-offs", str(contact.get("lift_offs", 0))),
        _row("lift-off times (s)", times("lift_off_times")),
        _row("impacts", str(contact.get("impacts", 0))),
        _row("impact times (s)", times("impact_times")),
        _row("time without contact", _num(contact.get("time_without_contact"), "s")),
        "",
    ]


def write_run_report(
    log,
    out_dir: str | Path,
    summary: Mapping | None = None,
    baselines: Mapping[str, Mapping] | None = None,
    simulation=None,
    criterion: bool = True,
) -> list[Path]:
    """Write ``report.md`` of any run (and ``baselines.json`` when baselines are given)."""
    out = Path(out_dir)
    claims = run_claims(log, simulation, criterion=criterion)
    return _write(build_run_report(log, summary, claims, baselines), out, baselines)


def _write(report: str, out: Path, baselines: Mapping | None) -> list[Path]:
    """``report.md`` and, with baselines, ``baselines.json`` (atomically)."""
    written = [write_text(report, out / REPORT_FILE)]
    if baselines:
        text = json.dumps(baselines, indent=2, allow_nan=True) + "\n"
        written.append(write_text(text, out / BASELINES_FILE))
    return written


def write_text(text: str, path: str | Path) -> Path:
    """Write text atomically (temporary file in the same folder, then ``os.replace``)."""
    return atomic.write_text(path, text)


def write_paper_report(
    log,
    out_dir: str | Path,
    summary: Mapping | None = None,
    baselines: Mapping[str, Mapping] | None = None,
    simulation=None,
    criterion: bool = True,
) -> list[Path]:
    """Write ``report.md`` (and ``baselines.json`` when baselines are given) into ``out_dir``.

    The L2 criterion needs the run's true plant: ``simulation`` or, by default, the one rebuilt
    from the log's scenario. Only the paper's law (and its no_robust / no_adaptation variants)
    gets a criterion row.
    """
    from ..control import RobustAdaptiveController
    from .criterion import l2_criterion_of_run, reduced_inertia_along
    from .rebuild import simulation_of

    out = Path(out_dir)
    crit = ideal = None
    if criterion:
        sim = simulation if simulation is not None else simulation_of(log)
        if isinstance(sim.controller, RobustAdaptiveController):
            M_r = reduced_inertia_along(log, sim.plant)
            crit = l2_criterion_of_run(log, sim, M_r=M_r)
            ideal = l2_criterion_of_run(log, sim, convention="ideal", M_r=M_r)
    claims = paper_claims(log, crit)
    if ideal is not None:
        claims["criterion_ideal"] = ideal.summary()
    return _write(build_report(log, summary, claims, baselines), out, baselines)
