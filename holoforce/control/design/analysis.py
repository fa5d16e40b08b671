"""LMI (22) of Lemma 2 as analysis: the matrix P, the conditions (14)–(16), certified γ.

    P − γ² Q ⪰ 0,                                                                    (22)
    P = blockdiag{ K − k̄ I,  ΛmᵀPm + PmΛm − d̄3 I,  Λf − ¼ kf I,  Λf − ρ4 I },

which makes V̇ ≤ −γ² eᵀQe + (1/kθ)‖θ̃‖² + d² (23) for e = [s; e_m; e_f; γ e_f].
:func:`check_conditions` evaluates (14)–(16) with eigenvalues, :func:`certify` and
:func:`certified_gamma` give the largest γ that given gains certify (√5 for the paper's gains).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from ...exceptions import GainError
from ..gains import Gains, check_spd

#: The gains LMI (22) is solved for (:class:`~holoforce.control.gains.Gains` field names).
DESIGNED = ("K", "Pm", "Lambda_f")

#: Names of the four blocks of P in (22), in order.
BLOCK_NAMES = (
    "K − k̄ I",
    "ΛmᵀPm + PmΛm − d̄3 I",
    "Λf − ¼ kf I",
    "Λf − ρ4 I",
)

#: Smallest eigenvalue accepted for K, Pm, Λf (they must be > 0, not only ⪰ 0).
PD_FLOOR = 1e-6

# --- the matrix P of (22) and the conditions (14)–(16) ---------------------------------------


def _mat(x: Any, size: int, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0:
        return float(arr) * np.eye(size)
    if arr.ndim == 1:
        arr = np.diag(arr)
    if arr.shape != (size, size):
        raise GainError(f"{name} must be {size}×{size}, got shape {arr.shape}")
    return arr


def lmi_blocks(
    K: np.ndarray,
    Pm: np.ndarray,
    Lambda_f: np.ndarray,
    Lambda_m: np.ndarray,
    kf: float,
    rho4: float,
    k_bar: float,
    d3_bar: float,
) -> list[np.ndarray]:
    """The four diagonal blocks of P in (22) (numeric)."""
    n1, m = K.shape[0], Lambda_f.shape[0]
    return [
        K - k_bar * np.eye(n1),
        Lambda_m.T @ Pm + Pm @ Lambda_m - d3_bar * np.eye(n1),
        Lambda_f - 0.25 * kf * np.eye(m),
        Lambda_f - rho4 * np.eye(m),
    ]


def _block_slices(n1: int, m: int) -> list[slice]:
    edges = np.cumsum([0, n1, n1, m, m])
    return [slice(int(a), int(b)) for a, b in itertools.pairwise(edges)]


def criterion_weight(Q: Any, n1: int, m: int) -> np.ndarray:
    """Q of criterion (6) as a (2(n−m)+2m)² PSD matrix (``None`` = I, scalar = q·I)."""
    size = 2 * n1 + 2 * m
    Qm = np.eye(size) if Q is None else _mat(Q, size, "Q")
    check_spd(Qm, "Q", semidefinite=True)
    return 0.5 * (Qm + Qm.T)


def _gain_matrices(gains: Gains, n1: int, m: int):
    return (
        _mat(gains.K, n1, "K"),
        _mat(gains.Pm, n1, "Pm"),
        _mat(gains.Lambda_f, m, "Lambda_f"),
        _mat(gains.Lambda_m, n1, "Lambda_m"),
    )


def _sizes_of(gains: Gains, n1: int | None, m: int | None) -> tuple[int, int]:
    if gains.sizes is not None:
        return gains.sizes[0], gains.sizes[1]
    given = gains.given_sizes()
    n1_g, m_g = given.get("n1"), given.get("m")
    if gains.Q is not None and np.ndim(gains.Q):
        e = np.shape(gains.Q)[0]
        if n1_g is not None and m_g is None:
            m_g = (e - 2 * n1_g) // 2
        elif m_g is not None and n1_g is None:
            n1_g = (e - 2 * m_g) // 2
    return int(n1 or n1_g or 1), int(m or m_g or 1)


def lmi_matrix(
    gains: Gains, k_bar: float, d3_bar: float, n1: int | None = None, m: int | None = None
) -> np.ndarray:
    """P of (22) for given gains and bounds (scalar gains: sizes default to 1)."""
    n1, m = _sizes_of(gains, n1, m)
    K, Pm, Lf, Lm = _gain_matrices(gains, n1, m)
    return scipy.linalg.block_diag(*lmi_blocks(K, Pm, Lf, Lm, gains.kf, gains.rho4, k_bar, d3_bar))


@dataclass(frozen=True)
class Condition:
    """One of the gain conditions (14)–(16): ``lhs > rhs``."""

    name: str
    expression: str
    lhs: float
    rhs: float

    @property
    def holds(self) -> bool:
        return self.lhs > self.rhs

    def __str__(self) -> str:
        mark = "ok" if self.holds else "VIOLATED"
        return f"{self.name}: {self.expression}: {self.lhs:.6g} > {self.rhs:.6g}  [{mark}]"


def check_conditions(
    gains: Gains, k_bar: float, d3_bar: float, n1: int | None = None, m: int | None = None
) -> list[Condition]:
    """The conditions (14)–(16) of Lemma 1, evaluated with eigenvalues.

    (14) λmin(K) > k̄,  (15) λmin(ΛmᵀPm + PmΛm) > d̄3,  (16) λmin(Λf) > max(¼ kf, ρ4).
    """
    n1, m = _sizes_of(gains, n1, m)
    K, Pm, Lf, Lm = _gain_matrices(gains, n1, m)
    lmin = lambda A: float(np.linalg.eigvalsh(0.5 * (A + A.T))[0])  # noqa: E731
    return [
        Condition("(14)", "λmin(K) > k̄", lmin(K), float(k_bar)),
        Condition("(15)", "λmin(ΛmᵀPm + PmΛm) > d̄3", lmin(Lm.T @ Pm + Pm @ Lm), float(d3_bar)),
        Condition("(16)", "λmin(Λf) > max(kf/4, ρ4)", lmin(Lf), max(0.25 * gains.kf, gains.rho4)),
    ]


@dataclass(frozen=True)
class Certification:
    """The largest γ that gains certify through (22), and the block(s) of P that limit it."""

    gamma: float
    binding_block: str | None
    P: np.ndarray = field(repr=False)


def certify(
    gains: Gains,
    k_bar: float = 0.0,
    d3_bar: float = 0.0,
    Q: Any = None,
    n1: int | None = None,
    m: int | None = None,
) -> Certification:
    """sup{γ ≥ 0 : P − γ²Q ⪰ 0} for the gains' P (22), with the binding block.

    P does not depend on γ, so this is a generalised eigenvalue problem: with P ≻ 0,
    γ² = 1 / λmax(P^{-½} Q P^{-½}) (∞ when Q = 0). If P has a negative eigenvalue no γ is
    certified (0 is returned). ``Q`` defaults to the gains' Q, then to I.
    """
    n1, m = _sizes_of(gains, n1, m)
    P = lmi_matrix(gains, k_bar, d3_bar, n1, m)
    Qm = criterion_weight(gains.Q if Q is None else Q, n1, m)
    w, V = np.linalg.eigh(P)
    scale = max(1.0, float(np.max(np.abs(P))))
    slices = _block_slices(n1, m)

    def block_of(vec: np.ndarray) -> str:
        weights = [float(vec[s] @ vec[s]) for s in slices]
        return BLOCK_NAMES[int(np.argmax(weights))]

    if w[0] < -1e-12 * scale:
        return Certification(0.0, block_of(V[:, 0]), P)
    keep = w > 1e-12 * scale
    if not keep.all():  # P singular: γ = 0 unless Q vanishes on P's null space
        null = V[:, ~keep]
        if np.linalg.norm(null.T @ Qm @ null) > 1e-12 * max(1.0, float(np.max(np.abs(Qm)))):
            return Certification(0.0, block_of(V[:, 0]), P)
    # Q ⪰ 0 vanishing on null(P) lives on range(P): work there with P^{-1/2}.
    Vr = V[:, keep] / np.sqrt(w[keep])
    mu = np.linalg.eigvalsh(Vr.T @ Qm @ Vr)
    if mu[-1] <= 1e-14:
        return Certification(float("inf"), None, P)
    g2 = 1.0 / mu[-1]
    R = P - g2 * Qm
    tol = 1e-9 * scale
    ties = [
        BLOCK_NAMES[j]
        for j, sl in enumerate(slices)
        if float(np.linalg.eigvalsh(R[sl, sl])[0]) <= tol
    ]
    if not ties:  # Q couples the blocks: the block of the null vector
        _, Vv = np.linalg.eigh(R)
        ties = [block_of(Vv[:, 0])]
    return Certification(float(np.sqrt(g2)), ", ".join(ties), P)


def certified_gamma(
    gains: Gains,
    k_bar: float = 0.0,
    d3_bar: float = 0.0,
    Q: Any = None,
    n1: int | None = None,
    m: int | None = None,
) -> float:
    """The largest γ with P − γ²Q ⪰ 0 (22) for the given gains (see :func:`certify`).

    For the paper's gains (K, Pm, Λf) = (20, 5, 10), kf = 20, ρ4 = 5, Q = I4 this is √5 for any
    k̄ ≤ 15, d̄3 ≤ 95 (block 3, Λf − kf/4, binds; docs/example.md#lmi).
    """
    return certify(gains, k_bar, d3_bar, Q, n1, m).gamma


# --- the design -------------------------------------------------------------------------------
