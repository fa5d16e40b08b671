"""Parameter projection of the update law, docs/theory.md#eq-10, eqs. (10)–(11) and Remark 2.

The update law (10) is θ̂̇ = Proj(θ̂, ρ) with ρ = Γ Yᵀ J* s. The Pomet–Praly projection (11)
acts element-wise (so Γ must be diagonal):

    θ̂̇_i = ρ_i                if ℓ(θ̂_i) ≤ 0,
           ρ_i                if ℓ(θ̂_i) ≥ 0 and θ̂_i ρ_i ≤ 0,
           (1 − ℓ(θ̂_i)) ρ_i    otherwise,                                      (11)
    ℓ(θ̂_i) = (θ̂_i² − M_i²) / (ε² + 2 ε M_i),   ε > 0.

It keeps |θ̂_i(t)| < M_i + ε when |θ̂_i(t0)| < M_i, is Lipschitz, and satisfies
−θ̃ᵀΓ⁻¹Proj(θ̂, ρ) ≤ −θ̃ᵀΓ⁻¹ρ whenever |θ_i| ≤ M_i.

Remark 2's simplified projection, as printed: θ̂̇_i = ρ_i if |θ̂_i| ≤ M_i and 0 otherwise. A
component that crosses M_i stays frozen for good (docs/reconstruction.md#item-9).
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ControlError, GainError, format_choices

#: Projection variants: the paper's (11), Remark 2's, or none (plain gradient law).
PROJECTIONS = ("pomet_praly", "simplified", "none")


class Projection:
    """One of :data:`PROJECTIONS` with its bounds M_i and ε, precomputed for the hot path.

    Args:
        kind: ``"pomet_praly"`` (eq. (11), default), ``"simplified"`` (Remark 2) or ``"none"``.
        M: parameter bounds M_i > 0 (r,).
        eps: ε > 0 of (11) (unused by the other kinds).
    """

    def __init__(self, kind: str, M: np.ndarray, eps: float) -> None:
        if kind not in PROJECTIONS:
            raise ControlError(f"unknown projection {kind!r}; valid: {format_choices(PROJECTIONS)}")
        M = np.asarray(M, dtype=float)
        if M.ndim != 1 or not np.all(M > 0) or not np.isfinite(M).all():
            raise GainError(f"parameter bounds M_i must be finite and > 0, got {M}")
        if not (eps > 0 and np.isfinite(eps)):
            raise GainError(f"projection epsilon must be finite and > 0, got {eps}")
        self.kind = kind
        self.M = M
        self.eps = float(eps)
        self._M2 = M * M
        self._inv_den = 1.0 / (self.eps**2 + 2.0 * self.eps * M)
        self._small = len(M) <= 16
        self._M2_list = self._M2.tolist()
        self._inv_list = self._inv_den.tolist()

    def __call__(self, theta_hat: np.ndarray, rho: np.ndarray) -> np.ndarray:
        """θ̂̇ = Proj(θ̂, ρ)."""
        if self.kind == "pomet_praly":
            if self._small:  # the same float operations as below, without NumPy's overhead
                return self._pomet_praly_small(theta_hat, rho)
            sq = theta_hat * theta_hat
            if (sq <= self._M2).all():  # every ℓ(θ̂_i) ≤ 0: the first case of (11)
                return rho
            ell = (sq - self._M2) * self._inv_den
            active = (ell > 0.0) & (theta_hat * rho > 0.0)
            return np.where(active, (1.0 - ell) * rho, rho)
        if self.kind == "simplified":
            return np.where(np.abs(theta_hat) <= self.M, rho, 0.0)
        return rho

    def _pomet_praly_small(self, theta_hat: np.ndarray, rho: np.ndarray) -> np.ndarray:
        """(11) element by element in Python floats (few parameters: fewer calls than NumPy)."""
        out = None
        M2 = self._M2_list
        values = theta_hat.tolist()
        if len(values) != len(M2) or rho.shape != theta_hat.shape:
            raise ControlError(
                f"Proj(θ̂, ρ) needs θ̂ and ρ of the bounds' size {len(M2)}, got "
                f"{theta_hat.shape} and {rho.shape}"
            )
        for i, th in enumerate(values):
            sq = th * th
            if sq <= M2[i]:
                continue
            ell = (sq - M2[i]) * self._inv_list[i]
            if ell > 0.0:
                r = rho.item(i)
                if th * r > 0.0:
                    if out is None:
                        out = rho.copy()
                    out[i] = (1.0 - ell) * r
        return rho if out is None else out

    @property
    def M_squared(self) -> np.ndarray:
        """M_i² (r,), the threshold of ℓ(θ̂_i) ≤ 0 in (11)."""
        return self._M2

    @property
    def inverse_denominator(self) -> np.ndarray:
        """1 / (ε² + 2 ε M_i) (r,), the scale of ℓ(θ̂_i) = (θ̂_i² − M_i²) / (ε² + 2 ε M_i)."""
        return self._inv_den

    @property
    def bound(self) -> np.ndarray:
        """The guaranteed bound on |θ̂_i|: M_i + ε for (11), M_i (up to one step) for Remark 2."""
        return self.M + (self.eps if self.kind == "pomet_praly" else 0.0)

    def __repr__(self) -> str:
        return f"Projection({self.kind!r}, r={len(self.M)}, eps={self.eps:g})"


def pomet_praly(theta_hat: np.ndarray, rho: np.ndarray, M: np.ndarray, eps: float) -> np.ndarray:
    """Proj(θ̂, ρ) of eq. (11), element-wise, for bounds M (r,) and ε > 0.

    A one-off evaluation of :class:`Projection` (controllers build one and keep it).
    """
    return Projection("pomet_praly", M, eps)(theta_hat, rho)


def simplified_projection(theta_hat: np.ndarray, rho: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Remark 2: θ̂̇_i = ρ_i if |θ̂_i| ≤ M_i, else 0 (a one-off :class:`Projection`)."""
    return Projection("simplified", M, 1.0)(theta_hat, rho)  # ε is unused by Remark 2
