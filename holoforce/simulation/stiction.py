"""Karnopp stick-slip joint friction, solved with the constraint (``model = "stick_slip"``).

The paper's dry friction F_c sign(q̇) is discontinuous at q̇ = 0. A light joint whose other
torques stay below F_c should stand still; under a fixed-step integrator the sign law instead
flips within each step, and RK4 settles on a discrete cycle where the step-start velocity is
a constant −h F_c/I-sized value while the stage velocities average to zero: the logged q̇ is
not the mean velocity over the step and ∫q̇ drifts away from q.

Karnopp's model removes the discontinuity from the right-hand side. In the band
|q̇_i| < v_th a joint with dry friction is *stuck*: its acceleration is given,

    q̈_i = −2α q̇_i        (its residual velocity decays with the plant's Baumgarte α),

and the stiction torque f_i that holds it is what the joint's row of M q̈ = b + Aᵀλ + f
leaves over. The stuck joints s are eliminated: the free joints f solve the reduced KKT system
M_ff q̈_f = b_f − M_fs q̈_s + A_fᵀλ, A_f q̈_f = γ − A_s q̈_s (rfc/0013, "Stick-slip friction").
If |f_i| exceeds the break-away torque F_c,i + F_s,i, the joint slips: it is freed and
friction supplies (F_c,i + F_s,i) sign(f_i) (the most it can). Outside the band the law is
the sign law. When the joints left free cannot move the contact along a normal (A_f M_ff⁻¹ A_fᵀ
singular within ``RELEASE``), the stuck joint with the largest column of A is released, with
no dry friction (it moves with the constraint). v_th must exceed the velocity one step of dry
friction can give the lightest joint (h F_c / I), or the discrete cycle can stay outside the
band.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg.lapack

_dposv = scipy.linalg.lapack.dposv

#: τ of the release test λ_min(S_r) ≤ τ λ_max(A M⁻¹ Aᵀ): S_r = A_f M_ff⁻¹ A_fᵀ is the
#: constraint's mobility with the stuck joints welded, A M⁻¹ Aᵀ its mobility with every joint
#: free (S_r ≼ A M⁻¹ Aᵀ, so the ratio lies in [0, 1] whatever the units of A). Below τ the free
#: joints cannot move the contact along a normal: λ would be ≥ 1/τ times its free-arm size.
RELEASE = 1e-10


def _cholesky_solve(M: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """M⁻¹ rhs by Cholesky (LAPACK dposv, which reads M's upper triangle)."""
    _, X, info = _dposv(M, rhs)
    if info != 0:
        raise np.linalg.LinAlgError("Matrix is not positive definite")
    return X


def _extreme_eigenvalues(S: np.ndarray) -> tuple[float, float]:
    """(λ_min, λ_max) of a small symmetric S (m×m, m ≥ 1; its lower triangle).

    The entry for m = 1; for m = 2 λ_max = (a + d)/2 + √(((a − d)/2)² + c²) and
    λ_min = det / λ_max (no cancellation in λ_min); a symmetric eigen-solver beyond.
    """
    m = S.shape[0]
    if m == 1:
        s = float(S[0, 0])
        return s, s
    if m == 2:
        a, c, d = float(S[0, 0]), float(S[1, 0]), float(S[1, 1])
        half = 0.5 * (a - d)
        big = 0.5 * (a + d) + math.sqrt(half * half + c * c)
        return ((a * d - c * c) / big if big > 0.0 else 0.0), big
    w = np.linalg.eigvalsh(S)
    return float(w[0]), float(w[-1])


def solve_sticking(
    M: np.ndarray,
    b: np.ndarray,
    A: np.ndarray,
    gamma: np.ndarray,
    dq: np.ndarray,
    stuck: np.ndarray,
    breakaway: np.ndarray,
    alpha: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(q̈, λ) of M q̈ = b + Aᵀλ + Σ e_i f_i with A q̈ = γ and q̈_i = −2α q̇_i for the stuck i.

    With s the joints held (stuck, not slipped nor released) and f the others, q̈_s = −2α q̇_s
    is given and the free joints solve, by the Cholesky factor of M_ff,

        X = M_ff⁻¹ [r_f − M_fs q̈_s, A_fᵀ],   S_r = A_f X_A  (m×m),
        λ = S_r⁻¹ (γ − A_s q̈_s − A_f X_r),   q̈_f = X_r + X_A λ,

    with r = b + the slipped joints' friction; the stiction torques are the stuck rows'
    remainder f_s = (M q̈ − r − Aᵀλ)_s. S_r is the Schur complement of the stuck block of the
    adjoined system R M⁻¹ Rᵀ, R = [A; E_s]: the same solution, from the constraint's own m×m
    system (R M⁻¹ Rᵀ's conditioning mixes in M's and the units of A). A joint with
    |f_i| > F_c,i + F_s,i slips (freed, with friction (F_c,i + F_s,i) sign f_i); if no joint
    is free or λ_min(S_r) ≤ RELEASE · λ_max(A M⁻¹ Aᵀ), the held joint with the largest
    ‖A e_i‖ is released.

    Args:
        M: the true mass matrix (n×n, symmetric positive definite).
        b: τ − C q̇ − g − (friction without the stuck joints' dry part) (n,).
        A, gamma: the constraint rows and their right-hand side (A q̈ = γ).
        dq: q̇ (n,).
        stuck: the joints in the Karnopp band (indices).
        breakaway: F_c + F_s per joint (n,).
        alpha: the rate of q̈_i = −2α q̇_i for a stuck joint (1/s).
    """
    n, m = M.shape[0], A.shape[0]
    held = [int(i) for i in stuck]
    applied = np.zeros(n)
    scale = _extreme_eigenvalues(A @ _cholesky_solve(M, A.T))[1] if m else 0.0
    while True:
        free = [i for i in range(n) if i not in held]
        r = b + applied
        ddq = np.zeros(n)
        ddq[held] = -2.0 * alpha * dq[held]
        A_f, A_s = A[:, free], A[:, held]
        S_r = np.zeros((m, m))
        if free:
            rhs = np.empty((len(free), 1 + m))
            rhs[:, 0] = r[free] - M[np.ix_(free, held)] @ ddq[held]
            rhs[:, 1:] = A_f.T
            X = _cholesky_solve(M[np.ix_(free, free)], rhs)  # M_ff⁻¹ [r_f − M_fs q̈_s, A_fᵀ]
            S_r = A_f @ X[:, 1:]
        if m and held and not (free and _extreme_eigenvalues(S_r)[0] > RELEASE * scale):
            # The held joints leave the constraint no joint to move: the one that moves the
            # contact most along the normals is released (it slides with the constraint).
            held.remove(max(held, key=lambda i: float(np.linalg.norm(A[:, i]))))
            continue
        lam = np.zeros(m)
        if m:
            e = gamma - A_s @ ddq[held] - A_f @ X[:, 0]
            lam = e / S_r[0, 0] if m == 1 else _cholesky_solve(S_r, e)
        if free:
            ddq[free] = X[:, 0] + X[:, 1:] @ lam
        f = M[held] @ ddq - r[held] - A_s.T @ lam
        over = [k for k, i in enumerate(held) if abs(f[k]) > breakaway[i]]
        if not over:
            return ddq, lam
        for k in over:  # slips: friction gives its most, along the stiction force
            i = held[k]
            applied[i] += breakaway[i] * np.sign(f[k])
        held = [i for k, i in enumerate(held) if k not in over]
