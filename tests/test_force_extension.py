"""The force extensions (holoforce.control.force_extension): the integral with its anti-windup,
the normal regressor, the composite term and its Lyapunov sign, the integral loop's poles, the
normal-direction estimator (its Lyapunov inequality and its convergence)."""

from __future__ import annotations

import numpy as np
import pytest

from holoforce.control.force_extension import (
    FORCE_EXTENSIONS,
    INTEGRAL_EPSILON,
    CompositeAdaptation,
    ForceIntegral,
    NormalAdaptation,
    normal_regressor,
)
from holoforce.control.projection import Projection
from holoforce.exceptions import GainError


def test_extensions_are_none_integral_composite_normal_adaptive():
    assert FORCE_EXTENSIONS == ("none", "integral", "composite", "normal_adaptive")


def test_integral_rate_is_ki_times_the_force_error_inside_the_limit():
    integral = ForceIntegral(15.0, 20.0, 2)
    lam_tilde = np.array([0.3, -1.2])
    np.testing.assert_array_equal(integral.initial_state(), [0.0, 0.0])
    np.testing.assert_allclose(integral.rate(np.array([5.0, -19.0]), lam_tilde), 15.0 * lam_tilde)
    assert integral.bound == pytest.approx((1.0 + INTEGRAL_EPSILON) * 20.0)


def test_integral_anti_windup_keeps_eta_below_its_bound():
    """A force error that never changes sign: the integral stops below 1.1 L (no windup) and
    leaves the limit at once when the error turns."""
    integral = ForceIntegral(50.0, 10.0, 1)
    eta, h = np.zeros(1), 1e-4
    peak = 0.0
    for _ in range(20000):  # 2 s of λ̃ = 5 N: unclamped η would reach 500 N
        eta = eta + h * integral.rate(eta, np.array([5.0]))
        peak = max(peak, abs(eta[0]))
    assert 10.0 < peak < integral.bound
    back = integral.rate(eta, np.array([-5.0]))
    np.testing.assert_allclose(back, [-250.0])  # inward: the full rate, no release delay


def test_integral_gains_are_checked():
    with pytest.raises(GainError, match="ki_f"):
        ForceIntegral(0.0, 10.0, 1)
    with pytest.raises(GainError, match="integral_limit"):
        ForceIntegral(1.0, -1.0, 1)


def test_normal_regressor_solves_the_dependent_rows():
    rng = np.random.default_rng(3)
    Y, A = rng.normal(size=(7, 12)), rng.normal(size=(2, 7))
    q2 = np.array([3, 5])
    Y_n = normal_regressor(Y, A, q2)
    np.testing.assert_allclose(A[:, q2].T @ Y_n, Y[q2], atol=1e-12)  # A2*ᵀ Y_n = E2ᵀ Y


def test_composite_rate_and_its_lyapunov_sign():
    """ρ_c = −kc Γ Y_nᵀz/N; with z = −Y_n θ̃ (a purely parametric normal error) the term
    −θ̃ᵀΓ⁻¹ρ_c it adds to V̇ is −kc‖Y_n θ̃‖²/N ≤ 0."""
    rng = np.random.default_rng(4)
    Gamma = np.diag(rng.uniform(0.1, 1.0, 6))
    composite = CompositeAdaptation(3.0, Gamma)
    for _ in range(10):
        Y_n, theta_err = rng.normal(size=(1, 6)), rng.normal(size=6)
        z = -Y_n @ theta_err
        N = 1.0 + float(np.sum(Y_n**2))
        rho_c = composite.rate(Y_n, z)
        np.testing.assert_allclose(rho_c, -3.0 * Gamma @ Y_n.T @ z / N, rtol=1e-13)
        added = -theta_err @ np.linalg.solve(Gamma, rho_c)
        assert added == pytest.approx(-3.0 * float(np.sum((Y_n @ theta_err) ** 2)) / N)
        assert added <= 0.0
    with pytest.raises(GainError, match="kc"):
        CompositeAdaptation(-1.0, Gamma)


@pytest.mark.parametrize("ki", [1.0, 20.0, 1e3])
def test_integral_force_loop_is_stable_with_zero_static_gain(ki):
    """The loop of the module docstring, d/dt[e_f; η] = [[−(a+kf), −1], [−ki kf, −ki]] [e_f; η]
    + [1; ki] z, integrated with ForceIntegral's rate: λ̃ → 0 for a constant z."""
    a, kf, z = 50.0, 20.0, 7.0
    loop = np.array([[-(a + kf), -1.0], [-ki * kf, -ki]])
    assert np.all(np.linalg.eigvals(loop).real < 0)
    integral = ForceIntegral(ki, 1e3, 1)
    e_f, eta = np.zeros(1), np.zeros(1)
    slow = min(abs(np.linalg.eigvals(loop).real))
    h = 0.2 / max(abs(np.linalg.eigvals(loop)))
    for _ in range(int(12.0 / (slow * h))):
        lam_tilde = z - kf * e_f - eta
        e_f, eta = e_f + h * (lam_tilde - a * e_f), eta + h * integral.rate(eta, lam_tilde)
    assert abs((z - kf * e_f - eta)[0]) < 1e-4 * z


def _normal_estimator(rng, r=6, kc=3.0):
    Gamma = np.diag(rng.uniform(0.1, 1.0, r))
    M = rng.uniform(1.0, 3.0, r)
    return NormalAdaptation(kc, Gamma, Projection("pomet_praly", M, 0.2)), Gamma, M


def test_normal_feedforward_and_rate():
    """η = −Y_n (θ̂_n − θ̂); inside the bounds θ̂̇_n = −kc Γ Y_nᵀ z_n / N (the composite's
    normalised gradient)."""
    rng = np.random.default_rng(5)
    est, Gamma, M = _normal_estimator(rng)
    Y_n = rng.normal(size=(1, 6))
    theta_hat, theta_n = 0.3 * M * rng.uniform(-1, 1, 6), 0.3 * M * rng.uniform(-1, 1, 6)
    np.testing.assert_allclose(est.force(Y_n, theta_n, theta_hat), -Y_n @ (theta_n - theta_hat))
    z_n = np.array([1.7])
    N = 1.0 + float(np.sum(Y_n**2))
    np.testing.assert_allclose(
        est.rate(theta_n, Y_n, z_n), -3.0 * Gamma @ Y_n.T @ z_n / N, rtol=1e-13
    )
    assert est.kc == 3.0
    with pytest.raises(GainError, match="kc"):
        NormalAdaptation(0.0, Gamma, est.projection)


def test_normal_estimator_lyapunov_inequality_with_the_projection():
    """V_n = ½ θ̃_nᵀ(kcΓ)⁻¹θ̃_n along θ̂̇_n with z_n = −Y_n θ̃_n + r:
    V̇_n ≤ −‖Y_nθ̃_n‖²/N + (Y_nθ̃_n)ᵀr/N, at random states, also where the projection acts
    (|θ̂_n,i| up to M_i + ε, the true |θ_i| ≤ M_i as property (c) needs)."""
    rng = np.random.default_rng(6)
    est, Gamma, M = _normal_estimator(rng)
    acted = 0
    for _ in range(200):
        Y_n = rng.normal(size=(2, 6)) * rng.uniform(0.1, 10.0)
        theta = M * rng.uniform(-1, 1, 6)
        theta_n = (M + 0.2) * rng.uniform(-0.999, 0.999, 6)
        r = rng.normal(size=2) * rng.uniform(0.0, 2.0)
        err = theta - theta_n
        z_n = -Y_n @ err + r
        N = 1.0 + float(np.sum(Y_n**2))
        rate = est.rate(theta_n, Y_n, z_n)
        free = -3.0 * Gamma @ Y_n.T @ z_n / N
        acted += not np.allclose(rate, free)
        V_dot = -err @ np.linalg.solve(3.0 * Gamma, rate)  # θ̃̇_n = −θ̂̇_n
        bound = (-float(np.sum((Y_n @ err) ** 2)) + float((Y_n @ err) @ r)) / N
        assert V_dot <= bound + 1e-12
    assert acted > 20  # the projection was active in many of the samples


def test_normal_estimator_learns_a_parametric_normal_error():
    """z_n = −Y_n(t) θ̃_n with an exciting Y_n(t): the proven L2 bound holds along the
    integration (with r = 0, V̇_n ≤ −‖Y_nθ̃_n‖²/N, so ∫‖Y_nθ̃_n‖²/N dt ≤ V_n(0)), and z_n falls
    to a few per cent of its start."""
    rng = np.random.default_rng(7)
    est, Gamma, M = _normal_estimator(rng, r=4, kc=20.0)
    theta = 0.8 * M * rng.uniform(-1, 1, 4)
    theta_n, h = np.zeros(4), 1e-3
    V0 = 0.5 * float(theta @ np.linalg.solve(20.0 * Gamma, theta))
    integral, late = 0.0, []
    for k in range(20000):
        t = k * h
        Y_n = 3.0 * np.array([[np.sin(t), np.cos(t), np.sin(2 * t), np.cos(2 * t)]])
        z_n = -Y_n @ (theta - theta_n)
        integral += h * float(z_n @ z_n) / (1.0 + float(np.sum(Y_n**2)))
        if t >= 15.0:
            late.append(float(z_n @ z_n))
        theta_n = theta_n + h * est.rate(theta_n, Y_n, z_n)
    first = abs(3.0 * (theta[1] + theta[3]))  # |z_n(0)|: Y_n(0) = 3 [0, 1, 0, 1]
    assert integral <= V0
    assert np.sqrt(np.mean(late)) < 0.05 * first
