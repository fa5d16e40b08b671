"""Tiny dense linear algebra for the m×m block A2 (m ≤ 3 in practice), without LAPACK overhead.

NumPy's ``solve`` and ``svd`` cost several microseconds per call on 2×2 matrices, more than the
whole constraint step should; closed forms for m ≤ 3 keep the per-step cost at the level of
Pinocchio's kinematics. Larger m falls back to NumPy.
"""

from __future__ import annotations

import math

import numpy as np


def inverse_small(A2: np.ndarray) -> np.ndarray | None:
    """A2⁻¹ for m ≤ 3 by cofactors, NumPy beyond; ``None`` when A2 is exactly singular."""
    m = A2.shape[0]
    if m == 1:
        a = float(A2[0, 0])
        return None if a == 0.0 else np.array([[1.0 / a]])
    if m == 2:
        a, b, c, d = A2.ravel().tolist()
        det = a * d - b * c
        if det == 0.0:
            return None
        return np.array([[d, -b], [-c, a]]) / det
    if m == 3:
        a, b, c, d, e, f, g, h, i = A2.ravel().tolist()
        c00, c01, c02 = e * i - f * h, f * g - d * i, d * h - e * g
        det = a * c00 + b * c01 + c * c02
        if det == 0.0:
            return None
        adj = np.array(
            [
                [c00, c * h - b * i, b * f - c * e],
                [c01, a * i - c * g, c * d - a * f],
                [c02, b * g - a * h, a * e - b * d],
            ]
        )
        return adj / det
    try:
        return np.linalg.inv(A2)
    except np.linalg.LinAlgError:
        return None


def sigma_max(A: np.ndarray) -> float:
    """Largest singular value of an m×k matrix (closed form for m ≤ 2)."""
    m = A.shape[0]
    if m == 1:
        return math.sqrt(float(A[0] @ A[0]))
    if m == 2:  # the larger eigenvalue of the 2×2 Gram matrix A Aᵀ
        (g00, g01), (_, g11) = np.dot(A, A.T).tolist()
        half = 0.5 * (g00 - g11)
        return math.sqrt(0.5 * (g00 + g11) + math.sqrt(half * half + g01 * g01))
    return float(np.linalg.norm(A, 2))


def sigma_min_square(A2: np.ndarray) -> float:
    """Smallest singular value of a square m×m matrix (closed form for m ≤ 2)."""
    m = A2.shape[0]
    if m == 1:
        return abs(float(A2[0, 0]))
    if m == 2:  # σmin = |det| / σmax, with σmax² = (T + √(T² − 4 det²)) / 2, T = ‖A2‖²_F
        a, b, c, d = A2.ravel().tolist()
        det = abs(a * d - b * c)
        T = a * a + b * b + c * c + d * d
        smax = math.sqrt(0.5 * (T + math.sqrt(max(T * T - 4.0 * det * det, 0.0))))
        return det / smax if smax > 0 else 0.0
    return float(np.linalg.svd(A2, compute_uv=False)[-1])


def condition(A: np.ndarray, A2: np.ndarray) -> float:
    """σmax(A) / σmin(A2): how well the dependent joints absorb the constraint (∞ if singular).

    It bounds the gain of q2 = −A2⁻¹(A1 q1 + ∂φ/∂t) and is invariant to scaling φ.
    """
    smin = sigma_min_square(A2)
    if not smin > 0.0:
        return math.inf
    return sigma_max(A) / smin
