"""The auxiliary robust law (13)."""

import numpy as np
import pytest

from holoforce.control import robust_term, y2_norm_squared


@pytest.mark.parametrize("m", [1, 2, 3, 4])
def test_y2_norm_is_the_spectral_norm_of_Yt_E2(m):
    rng = np.random.default_rng(m)
    n, r = 7, 12
    for _ in range(20):
        Y = rng.normal(size=(n, r))
        q2 = np.sort(rng.choice(n, m, replace=False))
        E2 = np.eye(n)[:, q2]
        Y2 = Y.T @ E2  # r×m
        assert y2_norm_squared(Y, q2) == pytest.approx(np.linalg.norm(Y2, 2) ** 2, rel=1e-12)


def test_robust_term_matches_eq_13():
    rng = np.random.default_rng(5)
    for n1 in (1, 3, 6):
        A = rng.normal(size=(n1, n1))
        Pm = A @ A.T + n1 * np.eye(n1)
        e_m, s = rng.normal(size=n1), rng.normal(size=n1)
        k_theta, delta, km, y2 = 5.0, 0.3, 2.0, 7.5
        expected = (
            2 * Pm @ e_m + 0.25 * k_theta * delta**2 * y2 * s + km * np.linalg.norm(e_m) ** 2 * s
        )
        np.testing.assert_allclose(
            robust_term(e_m, s, Pm, k_theta, delta, km, y2), expected, rtol=1e-13
        )


def test_robust_term_cancels_the_cross_term_and_dominates():
    """sᵀv_a − 2e_mᵀPm s = (¼kθδ²‖Y2‖² + km‖e_m‖²)‖s‖² ≥ 0: what V̇ (17) needs."""
    rng = np.random.default_rng(6)
    n1 = 4
    Pm = np.diag(rng.uniform(1, 3, n1))
    for _ in range(50):
        e_m, s = rng.normal(size=n1), rng.normal(size=n1)
        y2 = rng.uniform(0, 100)
        v = robust_term(e_m, s, Pm, 5.0, 0.1, 5.0, y2)
        lhs = s @ v - 2 * e_m @ Pm @ s
        assert lhs == pytest.approx((0.25 * 5 * 0.01 * y2 + 5 * e_m @ e_m) * (s @ s), rel=1e-10)
