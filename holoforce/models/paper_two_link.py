"""The six-parameter regressor of the paper's two-link arm (docs/example.md#model, #regressor).

With ``c1 = cos q1``, ``c2 = cos q2``, ``s2 = sin q2``, ``c12 = cos(q1 + q2)`` and the nominal
model factor κ (4/5 in the paper), ``Y θ = M* u̇ + C* u + F*``:

    Y[:,1] = κ [u̇1; 0]
    Y[:,2] = κ [2c2 u̇1 + c2 u̇2 − s2 q̇2 u1 − s2 (q̇1+q̇2) u2;  c2 u̇1 + s2 q̇1 u1]
    Y[:,3] = κ [u̇2 + g c12;  u̇1 + u̇2 + g c12]
    Y[:,4] = κ [g c1; 0]
    Y[:,5] =   [q̇1; q̇2]
    Y[:,6] =   [sign q̇1; sign q̇2]       (sat(q̇ᵢ/ε) = clip(q̇ᵢ/ε, −1, 1) with a Coulomb band ε > 0)

with θ1 = (m1+m2) l1² + m2, θ2 = m2 l1, θ3 = m2, θ4 = (m1+m2) l1 (l2 = 1), θ5 the viscous and
θ6 the Coulomb friction coefficient. With κ = 1 and zero friction, Y θ is the physical arm of
``urdf/paper_two_link.urdf``: M(q) u̇ + C(q, q̇) u + g(q).
"""

from __future__ import annotations

import math

import numpy as np

from ..exceptions import NonFiniteError
from ..robot.parameters import (
    Parameterization,
    check_coulomb_band,
    check_state,
    coulomb_column,
)
from ..robot.validation import as_vector

#: Parameter names, in the paper's order.
PAPER_THETA_NAMES = ("theta1", "theta2", "theta3", "theta4", "theta5", "theta6")


def paper_theta(
    l1: float = 1.0,
    m1: float = 2.0,
    m2: float = 1.0,
    viscous: float = 0.2,
    coulomb: float = 0.5,
) -> np.ndarray:
    """θ1..θ6 of the paper's arm (l2 = 1): ``[(m1+m2)l1² + m2, m2 l1, m2, (m1+m2)l1, F_v, F_c]``.

    The defaults give the nominal ``[4, 1, 1, 3, 0.2, 0.5]``; ``l1=0.95`` gives the paper's true
    inertial values ``[3.7075, 0.95, 1, 2.85]``.
    """
    theta = np.array(
        [(m1 + m2) * l1**2 + m2, m2 * l1, m2, (m1 + m2) * l1, viscous, coulomb], dtype=float
    )
    if not np.isfinite(theta).all():
        raise NonFiniteError(f"paper_theta got a non-finite argument: {theta}")
    return theta


class PaperTwoLinkParameterization(Parameterization):
    """The paper's regressor Y(q, q̇, u, u̇) (2×6) of docs/example.md#regressor, with the nominal
    factor κ.

    Args:
        kappa: the factor κ of the nominal model M* = κ M_phys (0.8 in the paper,
            docs/example.md#model).
        g: gravity (m/s²).
        theta: the parameter vector :meth:`parameters` returns (default :func:`paper_theta`,
            the nominal arm with l1 = 1 and the paper's friction θ5 = 0.2, θ6 = 0.5).
        coulomb_band: ε (rad/s, ≥ 0) of the Coulomb column: 0 (default, the paper's) gives
            sign(q̇ᵢ), ε > 0 the boundary layer sat(q̇ᵢ/ε) = clip(q̇ᵢ/ε, −1, 1)
            (:func:`~holoforce.robot.parameters.coulomb_columns`).
    """

    nq = 2
    nv = 2
    names = PAPER_THETA_NAMES

    def __init__(
        self, kappa: float = 0.8, g: float = 9.81, theta=None, coulomb_band: float = 0.0
    ) -> None:
        kappa, g = float(kappa), float(g)
        if not (math.isfinite(kappa) and math.isfinite(g)):
            raise NonFiniteError(f"kappa and g must be finite, got kappa={kappa}, g={g}")
        self.kappa = kappa
        self.g = g
        self.coulomb_band = check_coulomb_band(coulomb_band)
        self._theta = paper_theta() if theta is None else as_vector(theta, 6, "theta").copy()

    def regressor(self, q, dq, u, du) -> np.ndarray:
        """Y(q, q̇, u, u̇) (2×6) of docs/example.md#regressor; ``sign(0) = 0``."""
        q, dq, u, du = check_state(2, 2, q, dq, u, du)
        return self.regressor_unchecked(q, dq, u, du)

    def regressor_unchecked(self, q, dq, u, du) -> np.ndarray:
        """:meth:`regressor` without checks: float64 vectors of size 2 only."""
        q1, q2 = q.tolist()
        dq1, dq2 = dq.tolist()
        u1, u2 = u.tolist()
        du1, du2 = du.tolist()
        k, g, band = self.kappa, self.g, self.coulomb_band
        c2, s2 = math.cos(q2), math.sin(q2)
        gc1, gc12 = g * math.cos(q1), g * math.cos(q1 + q2)
        return np.array(
            [
                [
                    k * du1,
                    k * (2.0 * c2 * du1 + c2 * du2 - s2 * dq2 * u1 - s2 * (dq1 + dq2) * u2),
                    k * (du2 + gc12),
                    k * gc1,
                    dq1,
                    coulomb_column(dq1, band),
                ],
                [
                    0.0,
                    k * (c2 * du1 + s2 * dq1 * u1),
                    k * (du1 + du2 + gc12),
                    0.0,
                    dq2,
                    coulomb_column(dq2, band),
                ],
            ]
        )

    def parameters(self) -> np.ndarray:
        """θ given at construction (a copy)."""
        return self._theta.copy()
