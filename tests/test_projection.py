"""Pomet–Praly projection (11) and Remark 2's simplified projection."""

import numpy as np
import pytest

from holoforce.control import Projection, pomet_praly, simplified_projection
from holoforce.exceptions import ControlError, GainError


def printed_11(theta, rho, M, eps):
    """Eq. (11) exactly as printed, one component at a time."""
    out = np.empty_like(rho)
    for i in range(len(rho)):
        ell = (theta[i] ** 2 - M[i] ** 2) / (eps**2 + 2 * eps * M[i])
        if ell <= 0:  # noqa: SIM114 (the printed cases, one by one)
            out[i] = rho[i]
        elif theta[i] * rho[i] <= 0:
            out[i] = rho[i]
        else:
            out[i] = (1 - ell) * rho[i]
    return out


def test_pomet_praly_matches_the_printed_cases():
    rng = np.random.default_rng(0)
    for _ in range(200):
        r = rng.integers(1, 9)
        M = rng.uniform(0.1, 5, r)
        eps = rng.uniform(0.05, 1)
        theta = M * rng.uniform(-1.3, 1.3, r)
        rho = rng.normal(size=r)
        expected = printed_11(theta, rho, M, eps)
        got = Projection("pomet_praly", M, eps)(theta, rho)
        # the class multiplies by a precomputed 1/(ε² + 2εM): round-off in 1 − ℓ near ℓ = 1
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-14)
        # the function is the same implementation, bit for bit
        np.testing.assert_array_equal(pomet_praly(theta, rho, M, eps), got)


def test_simplified_projection_as_printed():
    M = np.array([1.0, 2.0, 3.0])
    theta = np.array([1.0, -2.5, 0.5])
    rho = np.array([0.3, -0.2, 0.7])
    np.testing.assert_array_equal(simplified_projection(theta, rho, M), [0.3, 0.0, 0.7])
    # frozen for good: even a rate pointing back inside is dropped once |θ̂_i| > M_i
    np.testing.assert_array_equal(Projection("simplified", M, 0.5)(theta, -rho), [-0.3, 0, -0.7])


def test_property_a_estimates_stay_below_M_plus_eps():
    """Integrate θ̂̇ = Proj(θ̂, ρ(t)) with a large ρ that keeps pushing outward."""
    M = np.array([1.0, 0.5, 2.0])
    eps = 0.3
    proj = Projection("pomet_praly", M, eps)
    theta = np.array([0.9, -0.4, 0.0])
    rng = np.random.default_rng(1)
    h = 1e-3
    peak = np.zeros(3)
    for k in range(20000):
        rho = 50 * np.sign(theta + 1e-9) + 20 * rng.normal(size=3) * (k % 2)
        theta = theta + h * proj(theta, rho)
        peak = np.maximum(peak, np.abs(theta))
    # ℓ = 1 at |θ̂_i| = M_i + ε is a fixed point that the (monotone) Euler steps approach
    assert np.all(peak <= M + eps + 1e-12)
    assert np.all(peak > M + 0.9 * eps)  # it was pushed well beyond M_i


def test_property_c_never_increases_the_lyapunov_term():
    """−θ̃ᵀΓ⁻¹Proj(θ̂, ρ) ≤ −θ̃ᵀΓ⁻¹ρ for |θ_i| ≤ M_i (Γ diagonal, element-wise)."""
    rng = np.random.default_rng(2)
    for _ in range(500):
        r = 5
        M = rng.uniform(0.5, 3, r)
        eps = rng.uniform(0.1, 1)
        gamma = rng.uniform(0.1, 2, r)
        theta_true = M * rng.uniform(-1, 1, r)
        theta_hat = (M + eps) * rng.uniform(-1, 1, r)
        rho = rng.normal(size=r)
        th = theta_true - theta_hat
        lhs = -th @ (pomet_praly(theta_hat, rho, M, eps) / gamma)
        assert lhs <= -th @ (rho / gamma) + 1e-12


def test_projection_is_continuous_across_ell_zero():
    M, eps = np.array([1.0]), 0.5
    rho = np.array([2.0])
    below = pomet_praly(np.array([1.0 - 1e-9]), rho, M, eps)
    above = pomet_praly(np.array([1.0 + 1e-9]), rho, M, eps)
    assert abs(below[0] - above[0]) < 1e-8


def test_bad_projection_arguments():
    with pytest.raises(ControlError, match="pomet_praly"):
        Projection("clip", np.ones(2), 0.5)
    with pytest.raises(GainError, match="M_i"):
        Projection("pomet_praly", np.array([1.0, 0.0]), 0.5)
    with pytest.raises(GainError, match="epsilon"):
        Projection("pomet_praly", np.ones(2), 0.0)
    assert np.allclose(Projection("pomet_praly", np.ones(2), 0.5).bound, 1.5)


def test_the_exported_constants_are_those_of_eq_11():
    """M_i² and 1/(ε² + 2εM_i): ℓ(θ̂_i) = (θ̂_i² − M_i²) · inverse_denominator_i."""
    M, eps = np.array([0.5, 2.0, 7.0]), 0.3
    p = Projection("pomet_praly", M, eps)
    np.testing.assert_array_equal(p.M_squared, M * M)
    np.testing.assert_allclose(p.inverse_denominator * (eps**2 + 2 * eps * M), 1.0, rtol=1e-15)
    theta, rho = np.array([0.6, 0.0, -7.2]), np.array([1.0, 1.0, -2.0])
    ell = (theta**2 - p.M_squared) * p.inverse_denominator
    expected = np.where((ell > 0) & (theta * rho > 0), (1 - ell) * rho, rho)
    np.testing.assert_allclose(p(theta, rho), expected, rtol=1e-15)


def test_projection_refuses_estimates_of_another_size():
    proj = Projection("pomet_praly", np.ones(3), 0.5)
    cases = ((np.ones(2), np.ones(2)), (np.ones(4), np.ones(4)), (np.ones(3), np.ones(2)))
    for theta, rho in cases:
        with pytest.raises(ControlError, match="bounds' size 3"):
            proj(theta, rho)
