"""The largest composite gain kc that the Lyapunov argument allows, at a scenario's start.

With the composite extension, V̇ of Lemma 1 gains kc θ̃ᵀY_nᵀz/N ≤ −(kc/2)‖Y_nθ̃‖²/N +
(kc/2)‖r‖²/N, N = 1 + ‖Y_n‖² (rfc/0015-force-extensions.md). By (21) and (20),
r = A2⁻ᵀE2ᵀ(M̄E1ṡ + C̄E1 s + …) holds R_s s with, at rest (q̇ = 0, so C̄ = 0, and e_m = 0),

    R_s = −A2⁻ᵀE2ᵀ M̄ E1 M_r⁻¹ (K + ¼ kθ δ² ‖Y2‖²),     M_r = Jᵀ M̄ J (true M̄, J, A).

Splitting ‖r‖² over its four parts (s and v_a, θ̃, e_f, w) by ‖Σ aᵢ‖² ≤ 4 Σ‖aᵢ‖², the ‖s‖²
term of V̇ stays negative only if β1 > 2 kc ‖R_s‖²/N, i.e. kc < β1 N / (2‖R_s‖²), with
β1 = λmin(K) − k̄ of (14)/(19). The bound over the whole operating set is the infimum over
states, so its value at one state is an upper bound on what the argument allows. k̄ comes from
``holoforce design SCENARIO`` (its estimate of (14)'s right-hand side)::

    PYTHONPATH=. python benchmarks/composite_kc_bound.py examples/panda_plane.toml \\
        --k-bar 33.63 --K 20 38.63
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from holoforce.simulation import build_simulation


def start_terms(sim):
    """(q0, J, A, M̄, q1, q2) of the true plant at the start configuration."""
    q = np.asarray(sim.q0, dtype=float)
    part = sim.constraint.nominal.partition
    q1, q2 = np.asarray(part.q1), np.asarray(part.q2)
    A = sim.plant.constraint.jacobian(q, 0.0)
    J = np.zeros((len(q), len(q1)))
    J[q1] = np.eye(len(q1))
    J[q2] = -np.linalg.solve(A[:, q2], A[:, q1])  # the true constraint's J
    return q, J, A, sim.plant.mass_matrix(q), q1, q2


def rest_gain(sim, K: float) -> tuple[float, float, float]:
    """(‖R_s‖₂, N, λmin(M_r)) at the start configuration q0, at rest."""
    q, J, A, M, q1, q2 = start_terms(sim)
    M_r = J.T @ M @ J
    zero = np.zeros(len(q))
    ctl = sim.controller
    Y = ctl._regressor(q, zero, zero, zero)
    Y_n = np.linalg.solve(ctl.constraint.jacobian(q, 0.0)[:, q2].T, Y[q2])  # A2*⁻ᵀE2ᵀY
    g = ctl.gains
    k_v = K + 0.25 * g.k_theta * g.delta**2 * float(np.linalg.norm(Y[q2].T, 2)) ** 2
    R_s = -np.linalg.solve(A[:, q2].T, M[q2][:, q1]) @ np.linalg.inv(M_r) * k_v
    return float(np.linalg.norm(R_s, 2)), 1.0 + float(np.sum(Y_n**2)), np.linalg.eigvalsh(M_r)[0]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("--k-bar", type=float, required=True, help="k̄ of (14)")
    parser.add_argument("--K", type=float, nargs="+", required=True, help="λmin(K) values")
    args = parser.parse_args(argv)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = build_simulation(args.scenario, overrides={"simulation.duration": 0.01})
    for K in args.K:
        norm, N, lam_r = rest_gain(sim, K)
        beta1 = K - args.k_bar
        bound = beta1 * N / (2.0 * norm**2) if beta1 > 0 else None
        verdict = "no kc > 0 (β1 ≤ 0: (14) fails)" if bound is None else f"kc < {bound:.3g}"
        print(
            f"K = {K:g}: β1 = {beta1:.4g}, λmin(M_r) = {lam_r:.4g}, ‖R_s‖ = {norm:.4g}, "
            f"N = {N:.4g}: {verdict}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
