"""Where a run's force error comes from: the normal-direction error split by its sources.

The dependent-joint rows E2ᵀ of the plant M q̈ + C q̇ + F = τ + Aᵀλ read, exactly,

    A2ᵀ λ = E2ᵀ (M q̈ + C q̇ + g + F_ext − τ),      A2 = A E2,   F_ext = friction + disturbance.

The law's τ has E2ᵀ τ = E2ᵀ τ_ff − A2*ᵀ f, where f is the normal force it commands (λd + kf e_f
for the paper's law, + η with the integral extension or the normal_adaptive one's feedforward
η = −Y_n(θ̂_n − θ̂), λd + ki ∫λ̃ for the computed-torque baseline) and τ_ff = τ + A*ᵀ f its
feedforward (E2ᵀτ_ff = E2ᵀ Y θ̂ for the paper's law: the motion feedback E1(K s + v_a) has no
E2 rows). So the normal error the force feedback must cover, z = f − λ (= λ̃ + kf e_f of (21)
for the paper's law), splits exactly into

    z = −A2⁻ᵀE2ᵀ[(M q̈ + C q̇ + g)_true − (M q̈ + C q̇ + g)_nominal]     rigid-body model error
        −A2⁻ᵀE2ᵀ F_ext                                                friction, disturbance
        −A2⁻ᵀE2ᵀ[(M q̈ + C q̇ + g)_nominal − τ_ff]                      estimate vs nominal
        + (I − A2⁻ᵀ A2*ᵀ) f                                           constraint error (A vs A*)

evaluated at the logged (t, q, q̇, τ) with q̈ and λ from the true plant (known in simulation
only): the rebuilt :class:`~holoforce.simulation.Simulation` (``rebuild.simulation_of``).
The "estimate" term is what the controller's feedforward Y θ̂ already cancels (or adds) along
the normal; with an adaptation that learns the normal error (the composite extension) it
tends to minus the first two. Noise on the measured λ does not enter z; it enters λ̃ through
the filter, and :func:`force_error_sources` reports its size beside the split.

The force loop turns z into λ̃: λ̃ = (D + a)(D + a + kf)⁻¹ z for the paper's law
(a = (1 + γ²)Λf, static gain a/(a + kf)), with the integral extension a loop of static
gain 0 (:mod:`holoforce.control.force_extension`), and with the normal_adaptive one the paper's
loop fed by z − η, what the learned feedforward η leaves of z. :func:`force_loop_prediction`
runs that linear loop on the measured z.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..exceptions import LogError
from .plots import log_meta

#: The sources of :func:`normal_error_split`, in the report's order, with their plain words.
SOURCES = {
    "rigid_body": "rigid-body model error (true M, C, g vs the nominal robot's)",
    "friction": "joint and surface friction, disturbance",
    "estimate": "the controller's feedforward Y θ̂ vs the nominal model",
    "constraint": "constraint error (force applied along A* instead of A)",
}

#: The extensions' logged parts of the commanded normal force f: the integral's η, the
#: normal_adaptive extension's feedforward −Y_n(θ̂_n − θ̂).
NORMAL_FORCES = ("force_integral", "normal_feedforward")

#: Most samples the split evaluates (the log is strided to this many).
MAX_SAMPLES = 1000


def _gains(meta: Mapping) -> dict:
    describe = (meta.get("controller") or {}).get("describe") or {}
    return dict(describe.get("gains") or {})


def _kind(meta: Mapping) -> str:
    return str((meta.get("controller") or {}).get("kind", "paper"))


def force_extension_of(meta: Mapping) -> str:
    """The run's ``controller.force_extension`` ("none" for logs made before the option)."""
    describe = (meta.get("controller") or {}).get("describe") or {}
    return str((describe.get("options") or {}).get("force_extension", "none"))


def commanded_force(log) -> np.ndarray:
    """f(t), the normal force the law commands along A* (N × m); see the module docstring."""
    meta = log_meta(log)
    g = _gains(meta)
    lam_d = np.asarray(log.lam_d, dtype=float)
    extra = getattr(log, "extra", {}) or {}
    if _kind(meta) == "computed_torque":
        z = np.asarray(extra.get("lam_int", np.zeros_like(lam_d)), dtype=float)
        return lam_d + float(g.get("ki", g.get("kf", 0.0))) * z
    e_f = np.asarray(log.e_f, dtype=float)
    f = lam_d + float(g.get("kf", 0.0)) * e_f if e_f.shape[1] else lam_d.copy()
    for name in NORMAL_FORCES:
        if name in extra:
            f = f + np.asarray(extra[name], dtype=float)
    return f


def normal_error_split(log, simulation=None, max_samples: int = MAX_SAMPLES) -> dict[str, Any]:
    """z = f − λ and its four sources at (up to) ``max_samples`` logged times.

    Returns ``{"t", "z", "rigid_body", "friction", "estimate", "constraint", "residual"}``
    (arrays N × m); ``residual`` = z − the sum of the sources, round-off when the log's λ is
    the plant's (a check of the identity, not a source).

    Raises:
        LogError: the log has no scenario to rebuild the plant from.
    """
    from .rebuild import simulation_of

    sim = simulation if simulation is not None else simulation_of(log)
    plant, nominal_robot = sim.plant, sim.robot
    nominal_c = sim.constraint.nominal
    q2 = np.asarray(nominal_c.partition.q2)
    t_all = np.asarray(log.t, dtype=float)
    stride = max(1, int(np.ceil(len(t_all) / max_samples)))
    idx = np.arange(0, len(t_all), stride)
    q_all, dq_all = np.asarray(log.q, dtype=float), np.asarray(log.dq, dtype=float)
    tau_all, lam_all = np.asarray(log.tau, dtype=float), np.asarray(log.lam, dtype=float)
    f_all = commanded_force(log)
    parts = {k: [] for k in ("z", *SOURCES, "residual")}
    for k in idx:
        t, q, dq, tau, f = float(t_all[k]), q_all[k], dq_all[k], tau_all[k], f_all[k]
        sol = plant.solve(t, q, dq, tau)
        A = plant.constraint.jacobian(q, t)
        A_nom = nominal_c.jacobian(q, t)
        A2_T_inv = np.linalg.inv(A[:, q2].T)
        true_rigid = plant.mass_matrix(q) @ sol.ddq + sol.bias
        nominal_rigid = nominal_robot.mass_matrix(q) @ sol.ddq + nominal_robot.bias(q, dq)
        feedforward = tau + A_nom.T @ f
        sources = {
            "rigid_body": -A2_T_inv @ (true_rigid - nominal_rigid)[q2],
            "friction": -A2_T_inv @ sol.external[q2],
            "estimate": -A2_T_inv @ (nominal_rigid - feedforward)[q2],
            "constraint": f - A2_T_inv @ (A_nom[:, q2].T @ f),
        }
        z = f - lam_all[k]
        parts["z"].append(z)
        for name, value in sources.items():
            parts[name].append(value)
        parts["residual"].append(z - sum(sources.values()))
    out: dict[str, Any] = {"t": t_all[idx]}
    out.update({k: np.array(v).reshape(len(idx), -1) for k, v in parts.items()})
    return out


def force_loop_prediction(log, z: np.ndarray, t: np.ndarray) -> np.ndarray | None:
    """λ̃ that the linear force loop makes of ``z`` (N × m), from the run's gains.

    * paper's law (and "composite"): ė_f = λ̃ − a e_f, λ̃ = z − kf e_f;
    * "integral": also η̇ = ki_f λ̃, λ̃ = z − kf e_f − η (the anti-windup clamp left out);
    * "normal_adaptive": the paper's loop on z − η, η the logged feedforward (at the times t).

    ``None`` when the run has no force filter (no kf, Λf, γ in its gains).
    """
    meta = log_meta(log)
    g = _gains(meta)
    if not {"kf", "Lambda_f", "gamma"} <= set(g) or _kind(meta) == "computed_torque":
        return None
    m = z.shape[1]
    kf = float(g["kf"])
    a = (1.0 + float(g["gamma"]) ** 2) * np.atleast_2d(np.asarray(g["Lambda_f"], dtype=float))
    eye = np.eye(m)
    if force_extension_of(meta) == "integral":
        ki = float(g.get("ki_f") or kf)
        A = np.block([[-(a + kf * eye), -eye], [-ki * kf * eye, -ki * eye]])
        B = np.vstack([eye, ki * eye])
        C = np.hstack([-kf * eye, -eye])
    else:
        A, B, C = -(a + kf * eye), eye, -kf * eye
    if force_extension_of(meta) == "normal_adaptive":
        extra = getattr(log, "extra", {}) or {}
        eta = np.asarray(extra["normal_feedforward"], dtype=float)
        z = z - eta[np.searchsorted(np.asarray(log.t, dtype=float), t)]
    if len(t) < 2:
        return z.copy()
    from scipy import signal as sps  # here: a slow import (its array-API layer), for this only

    _, y, _ = sps.lsim(sps.StateSpace(A, B, C, eye), z, t - t[0])
    return np.asarray(y, dtype=float).reshape(len(t), m)


def force_error_sources(log, simulation=None, transient: float | None = None) -> dict[str, Any]:
    """The numbers of the report's "where the force error comes from" (JSON-able).

    * ``rms_z``, ``rms_lam_err`` after the transient (N);
    * per source: its RMS after the transient and its share of z, ⟨c, z⟩/⟨z, z⟩ (the shares
      sum to 1 up to the identity's residual);
    * ``static_gain``: a/(a + kf) per eigenvalue of Λf (0 with the integral extension): the
      part of a constant z the loop leaves in λ̃;
    * ``predicted_rms``: RMS of :func:`force_loop_prediction` after the transient (the loop's
      reading of the measured z), against the measured ``rms_lam_err``;
    * ``noise_rms``: RMS of measured − true λ (0 without force noise);
    * ``identity_residual``: max |z − Σ sources| (round-off).
    """
    meta = log_meta(log)
    split = normal_error_split(log, simulation)
    t = split["t"]
    if transient is None:
        transient = float(meta.get("transient", 1.0))
    after = t >= t[0] + transient
    if after.sum() < 2:
        raise LogError(f"the run is too short for a force analysis after {transient:g} s")
    z = split["z"]

    def rms(x):
        return float(np.sqrt(np.mean(np.sum(x[after] ** 2, axis=1))))

    zz = float(np.sum(z[after] * z[after]))
    sources = {
        name: {
            "words": words,
            "rms": rms(split[name]),
            "share": float(np.sum(split[name][after] * z[after]) / zz) if zz > 0 else None,
        }
        for name, words in SOURCES.items()
    }
    lam_err = (np.asarray(log.lam_d, dtype=float) - np.asarray(log.lam, dtype=float))
    stride_idx = np.searchsorted(np.asarray(log.t, dtype=float), t)
    lam_err = lam_err[stride_idx]
    predicted = force_loop_prediction(log, z, t)
    g = _gains(meta)
    ext = force_extension_of(meta)
    static = None
    if predicted is not None:
        eig = np.linalg.eigvalsh(np.atleast_2d(np.asarray(g["Lambda_f"], dtype=float)))
        a = (1.0 + float(g["gamma"]) ** 2) * eig
        static = [0.0] * len(a) if ext == "integral" else (a / (a + float(g["kf"]))).tolist()
    extra = getattr(log, "extra", {}) or {}
    noise = None
    if "lam_meas" in extra:
        dn = np.asarray(extra["lam_meas"], dtype=float) - np.asarray(log.lam, dtype=float)
        noise = float(np.sqrt(np.mean(np.sum(dn**2, axis=1))))
    return {
        "transient": transient,
        "force_extension": ext,
        "samples": len(t),
        "rms_z": rms(z),
        "rms_lam_err": rms(lam_err),
        "sources": sources,
        "static_gain": static,
        "predicted_rms": rms(predicted) if predicted is not None else None,
        "noise_rms": noise,
        "identity_residual": float(np.max(np.abs(split["residual"]))),
    }


def dominant_source(numbers: Mapping[str, Any]) -> str | None:
    """The source with the largest share of z (``None`` without shares)."""
    shares = {k: v["share"] for k, v in numbers["sources"].items() if v["share"] is not None}
    return max(shares, key=lambda k: abs(shares[k])) if shares else None


def plain_reading(numbers: Mapping[str, Any]) -> list[str]:
    """The split in plain words: what the force feedback compensates and what it leaves."""
    T = numbers["transient"]
    lines = [
        f"After {T:g} s the force feedback must cover a normal-direction error z = f − λ of "
        f"RMS {numbers['rms_z']:.3g} N (f: the normal force the law commands). Its sources:",
        "",
    ]
    for _name, s in numbers["sources"].items():
        share = "n/a" if s["share"] is None else f"{100 * s['share']:.0f} %"
        lines.append(f"- {s['words']}: RMS {s['rms']:.3g} N, {share} of z;")
    lines.append("")
    gain = numbers["static_gain"]
    ext = numbers["force_extension"]
    if gain is not None and ext == "integral":
        lines.append(
            "The integral extension's force loop has static gain 0: a constant z is rejected "
            "exactly, what remains is its change over time. The loop predicts RMS λ̃ = "
            f"{numbers['predicted_rms']:.3g} N from this z; measured "
            f"{numbers['rms_lam_err']:.3g} N."
        )
    elif gain is not None:
        g = ", ".join(f"{x:.3g}" for x in gain)
        lines.append(
            f"The paper's force loop is a proportional correction: it leaves the fraction "
            f"(1+γ²)Λf/((1+γ²)Λf+kf) = {g} of a slowly varying z in λ̃ (Lemma 3 bounds λ̃, it does "
            f"not make it vanish). It predicts RMS λ̃ = {numbers['predicted_rms']:.3g} N from this "
            f"z; measured {numbers['rms_lam_err']:.3g} N."
        )
        if ext == "composite":
            lines.append(
                "With the composite extension the adaptation learns the parametric part of z: "
                "the \"feedforward vs nominal\" source then cancels the model-error sources."
            )
        if ext == "normal_adaptive":
            lines.append(
                "With the normal_adaptive extension the commanded force also holds the learned "
                "feedforward η = −Y_n(θ̂_n − θ̂), which cancels the parametric part of z; the "
                "prediction above is the loop's on z − η, what that feedforward leaves."
            )
    if numbers.get("noise_rms"):
        lines.append(
            f"Force-sensor noise (RMS {numbers['noise_rms']:.3g} N) does not enter z; it reaches "
            "λ̃ through the filter (5) and, with the integral extension, through η."
        )
    top = dominant_source(numbers)
    if top is not None:
        lines.append(f"Largest source: {SOURCES[top]}.")
    return lines
