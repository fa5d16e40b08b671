"""Metrics of a run (``summary.json``): tracking and force errors, torques, estimates, residual.

With e_m = q1d − q1 and λ̃ = λd − λ (docs/theory.md#errors), over the whole run and "after the
transient" (t ≥ t0 + transient):

* ``rms_e_m``, ``max_e_m``, ``rms_e_m_after``, ``max_e_m_after``: RMS over time of the
  Euclidean norm ‖e_m(t)‖, and the largest |e_m,i(t)| (rad or m); ``max_norm_e_m`` (and
  ``_after``): the largest ‖e_m(t)‖, the statistic to read beside the RMS of the norm;
* ``rms_lam_err``, ``max_lam_err``, ``max_norm_lam_err`` (and ``_after``): the same for λ̃ (N);
  ``rms_lam_d_after``, the RMS of ‖λd‖ after the transient, and ``force_error_share``,
  ``rms_lam_err_after / rms_lam_d_after``: the force error as a share of the force asked for
  (:func:`force_error_note` speaks up above :data:`FORCE_ERROR_SHARE`);
* ``force_extension``: the run's ``controller.force_extension``;
* ``e_m_unit``: "rad", "m" or "rad, m" (the units of the independent joints);
* ``peak_tau`` (max |τ_i|) and ``peak_tau_per_joint``; ``theta_hat_final``; ``max_phi``
  (max |φ_true|); ``wall_time`` (s) and ``realtime_factor`` (simulated / wall time).

The RMS uses the trapezoidal rule over the logged times (exact for a uniform grid's mean
when the log is decimated).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..atomic import write_text
from ..exceptions import LogError

#: Transient (s) used when neither the caller nor the log's meta gives one.
DEFAULT_TRANSIENT = 1.0

#: Above this share of the desired force (RMS ‖λ̃‖ / RMS ‖λd‖ after the transient) the summary
#: and the report say that the force is missed and name the force extensions.
FORCE_ERROR_SHARE = 0.10

#: The force extensions' measured effect, quoted by :func:`force_error_note`: RMS λ̃ (N) after
#: 1 s of a 4 s run of ``examples/panda_plane.toml`` for each ``controller.force_extension``
#: (the table of docs/force-extensions.md#measured, which tests/test_summary.py holds to these).
EXTENSION_EFFECT = {
    "example": "panda_plane",
    "none": 7.10,
    "normal_adaptive": 0.055,
    "integral": 0.031,
}

#: The keys of :func:`summarize` (``contact`` only for runs with contact events, MuJoCo's):
#: what a sweep can rank by before any run (vectors and tables as ``key.0``, ``key.sub``).
SUMMARY_KEYS = (
    "scenario",
    "backend",
    "duration",
    "samples",
    "transient",
    "rms_e_m",
    "max_e_m",
    "rms_e_m_after",
    "max_e_m_after",
    "max_norm_e_m",
    "max_norm_e_m_after",
    "e_m_unit",
    "rms_lam_err",
    "max_lam_err",
    "rms_lam_err_after",
    "max_lam_err_after",
    "max_norm_lam_err",
    "max_norm_lam_err_after",
    "rms_lam_d_after",
    "force_error_share",
    "force_extension",
    "peak_tau",
    "peak_tau_per_joint",
    "theta_hat_final",
    "max_phi",
    "wall_time",
    "realtime_factor",
    "diverged",
    "contact",
)


def _rms(t: np.ndarray, x: np.ndarray) -> float:
    """sqrt( (1/T) ∫ ‖x(t)‖² dt ), trapezoidal; the plain mean for one sample."""
    if x.shape[1] == 0 or len(t) == 0:
        return 0.0
    sq = np.sum(x * x, axis=1)
    span = float(t[-1] - t[0])
    if len(t) < 2 or span <= 0:
        return float(math.sqrt(np.mean(sq)))
    return float(math.sqrt(np.trapezoid(sq, t) / span))


def _max(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if x.size else 0.0


def _max_norm(x: np.ndarray) -> float:
    """max over time of the Euclidean norm ‖x(t)‖."""
    return float(np.max(np.linalg.norm(x, axis=1))) if x.size else 0.0


def motion_unit(meta: dict) -> str:
    """The unit of e_m: "rad" (revolute q1 joints), "m" (prismatic), "rad, m" (both), or ""
    when the log's meta does not say."""
    kinds, part = meta.get("joint_types"), meta.get("partition")
    if not isinstance(kinds, list) or not isinstance(part, dict) or "q1" not in part:
        return ""
    try:
        q1 = [str(kinds[int(i)]) for i in part["q1"]]
    except (IndexError, TypeError, ValueError):
        return ""
    prismatic = {k.removeprefix("JointModel").startswith("P") or "prismatic" in k.lower()
                 for k in q1}  # fmt: skip
    return ", ".join(u for p, u in ((False, "rad"), (True, "m")) if p in prismatic)


def summarize(log, transient: float | None = None) -> dict:
    """The metrics of a :class:`~holoforce.simulation.log.Log` as a JSON-able dict.

    Args:
        log: the run's log.
        transient: seconds excluded from the ``*_after`` metrics (default: the scenario's
            ``simulation.transient`` stored in ``log.meta``, else 1 s).

    A run no longer than the transient (fewer than two samples at t ≥ t0 + transient) has
    ``None`` for the ``*_after`` metrics.

    Raises:
        LogError: the log is empty, or the transient is negative.
    """
    t = np.asarray(log.t, dtype=float)
    if len(t) == 0:
        raise LogError("cannot summarise an empty log")
    meta = dict(getattr(log, "meta", {}) or {})
    if transient is None:
        transient = meta.get("transient", DEFAULT_TRANSIENT)
    transient = float(transient)
    duration = float(t[-1] - t[0])
    if not math.isfinite(transient) or transient < 0:
        raise LogError(f"transient must be a non-negative number of seconds, got {transient}")
    after = t >= t[0] + transient
    has_after = int(np.count_nonzero(after)) >= 2  # never from a single sample
    e_m = np.asarray(log.e_m, dtype=float)
    lam_d = np.asarray(log.lam_d, dtype=float)
    lam_err = lam_d - np.asarray(log.lam, dtype=float)
    tau = np.asarray(log.tau, dtype=float)
    theta = np.asarray(log.theta_hat, dtype=float)
    wall = meta.get("wall_time")
    rms_lam_err_after = _rms(t[after], lam_err[after]) if has_after else None
    rms_lam_d_after = _rms(t[after], lam_d[after]) if has_after else None
    summary = {
        "scenario": meta.get("scenario_name"),
        "duration": duration,
        "samples": len(t),
        "transient": transient,
        "rms_e_m": _rms(t, e_m),
        "max_e_m": _max(e_m),
        "rms_e_m_after": _rms(t[after], e_m[after]) if has_after else None,
        "max_e_m_after": _max(e_m[after]) if has_after else None,
        "max_norm_e_m": _max_norm(e_m),
        "max_norm_e_m_after": _max_norm(e_m[after]) if has_after else None,
        "e_m_unit": motion_unit(meta),
        "rms_lam_err": _rms(t, lam_err),
        "max_lam_err": _max(lam_err),
        "rms_lam_err_after": rms_lam_err_after,
        "max_lam_err_after": _max(lam_err[after]) if has_after else None,
        "max_norm_lam_err": _max_norm(lam_err),
        "max_norm_lam_err_after": _max_norm(lam_err[after]) if has_after else None,
        "rms_lam_d_after": rms_lam_d_after,
        "force_error_share": (
            rms_lam_err_after / rms_lam_d_after if rms_lam_d_after else None
        ),
        "force_extension": _force_extension(meta),
        "peak_tau": _max(tau),
        "peak_tau_per_joint": np.max(np.abs(tau), axis=0).tolist() if tau.size else [],
        "theta_hat_final": theta[-1].tolist() if theta.shape[1] else [],
        "max_phi": _max(np.asarray(log.phi, dtype=float)),
        "wall_time": None if wall is None else float(wall),
        "realtime_factor": (
            duration / float(wall) if wall and duration > 0 else None
        ),
        "diverged": meta.get("diverged"),
        "backend": meta.get("backend"),
    }
    contact = getattr(log, "extra", {}).get("contact")
    if contact is not None:
        summary["contact"] = contact_events(t, np.asarray(contact, dtype=float))
    return summary


def _force_extension(meta: dict) -> str | None:
    """The run's ``controller.force_extension`` from its scenario table (None when absent)."""
    table = meta.get("scenario")
    controller = table.get("controller") if isinstance(table, dict) else None
    if not isinstance(controller, dict):
        return None
    return str(controller.get("force_extension", "none"))


def force_error_note(summary: dict) -> str | None:
    """One paragraph when the force error after the transient exceeds
    :data:`FORCE_ERROR_SHARE` of the desired force, else ``None``.

    It gives the share, and, for a run of the paper's law without a force extension, why (the
    law corrects the force proportionally: Lemma 3 bounds λ̃, it does not remove it) and the
    extensions with their measured effect (:data:`EXTENSION_EFFECT`).
    """
    share = summary.get("force_error_share")
    if share is None or share <= FORCE_ERROR_SHARE:
        return None
    when = f"after {summary['transient']:g} s"
    note = (
        f"The force misses its target: RMS ‖λ̃‖ {when} is {summary['rms_lam_err_after']:.3g} N, "
        f"{100 * share:.0f} % of the desired force's RMS {summary['rms_lam_d_after']:.3g} N "
        f"(more than the {100 * FORCE_ERROR_SHARE:.0f} % flagged here)."
    )
    ext = summary.get("force_extension")
    if ext in (None, "none"):
        e = EXTENSION_EFFECT
        note += (
            " The paper's law corrects the force proportionally, so a model error along the "
            "constraint normal stays in λ̃ (bounded, as Lemma 3 says, not removed). "
            "A force extension removes most of it: controller.force_extension = \"integral\" "
            f"or \"normal_adaptive\" (on {e['example']}: RMS λ̃ {e['none']:.3g} N → "
            f"{e['integral']:.2g} N and {e['normal_adaptive']:.2g} N; "
            "docs/force-extensions.md)."
        )
    else:
        note += (
            f" The run uses controller.force_extension = \"{ext}\"; "
            "docs/force-extensions.md says which extension suits which error."
        )
    return note


#: How many lift-off and impact times a summary lists.
EVENT_TIMES = 20


def contact_events(t: np.ndarray, contact: np.ndarray) -> dict:
    """Lift-offs and impacts of a log's ``contact`` array (N, m) (the MuJoCo engine's).

    The tool is in contact when it touches every normal's surface (all m columns 1). Counted
    from the first contact on (a run starting just touching makes contact in its first
    step): a lift-off is contact → no contact, an impact no contact → contact.
    """
    touching = contact.reshape(len(t), -1).min(axis=1) > 0.5
    if not touching.any():
        return {"first_contact": None, "lift_offs": 0, "impacts": 0, "lift_off_times": [],
                "impact_times": [], "time_without_contact": float(t[-1] - t[0])}  # fmt: skip
    first = int(np.argmax(touching))
    change = np.diff(touching[first:].astype(int))
    lifts = t[first + 1 :][change < 0]
    hits = t[first + 1 :][change > 0]
    dt = np.diff(t[first:])
    return {
        "first_contact": float(t[first]),
        "lift_offs": int(lifts.size),
        "impacts": int(hits.size),
        "lift_off_times": lifts[:EVENT_TIMES].tolist(),
        "impact_times": hits[:EVENT_TIMES].tolist(),
        "time_without_contact": float(dt[~touching[first:-1]].sum()),
    }


def write_summary(summary: dict, path: str | Path) -> Path:
    """Write a summary as JSON atomically (temporary file in the same folder, then rename)."""
    return write_text(path, json.dumps(summary, indent=2, allow_nan=True) + "\n")


def format_summary(summary: dict) -> str:
    """A few key metrics on a few lines (for the terminal), each with its unit.

    The errors are given as the RMS over time of the norm and the largest norm of the same
    vector (‖e_m‖, ‖λ̃‖), so the two numbers compare.
    """

    def num(key: str, unit: str) -> str:
        value = summary.get(key)
        return "n/a" if value is None else f"{value:.4g} {unit}".rstrip()

    after = "_after" if summary.get("rms_e_m_after") is not None else ""
    when = f"after {summary['transient']:g} s" if after else "whole run"
    unit = summary.get("e_m_unit") or "rad or m"
    peaks = summary["peak_tau_per_joint"]
    torque = "N·m" if unit == "rad" else "N·m or N"
    lines = [
        f"motion error ‖e_m‖ ({when}): RMS {num('rms_e_m' + after, unit)}, "
        f"max {num('max_norm_e_m' + after, unit)}",
        f"force error ‖λ̃‖ ({when}): RMS {num('rms_lam_err' + after, 'N')}, "
        f"max {num('max_norm_lam_err' + after, 'N')}",
        f"peak |τ| per joint ({torque}): {', '.join(f'{x:.3g}' for x in peaks)}",
        f"max |φ_true| (constraint residual): {summary['max_phi']:.2e}",
    ]
    c = summary.get("contact")
    if c is not None:
        first = c.get("first_contact")
        lines.append(
            "contact: never touched the surface"
            if first is None
            else f"contact: first at {first:.3g} s, then {c['lift_offs']} lift-offs, "
            f"{c['impacts']} impacts, {c['time_without_contact']:.3g} s without contact"
        )
    if summary.get("wall_time") is not None:
        rtf = summary.get("realtime_factor")
        lines.append(
            f"{summary['duration']:g} s simulated in {summary['wall_time']:.2f} s"
            + (f" (real-time factor {rtf:.2f})" if rtf else "")
        )
    note = force_error_note(summary)
    if note is not None:
        lines.append(note)
    backend = summary.get("backend")
    if isinstance(backend, dict) and backend.get("name"):
        reason = backend.get("reason")
        lines.append(f"backend: {backend['name']}" + (f" ({reason})" if reason else ""))
    return "\n".join(lines)
