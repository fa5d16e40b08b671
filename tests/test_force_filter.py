"""The nonlinear force filter (5) and Lemma 3's static gain."""

import numpy as np
import pytest

from holoforce.control import filter_gain, force_filter_rate, force_filter_static_gain


def test_rate_matches_eq_5():
    rng = np.random.default_rng(0)
    for m in (1, 2, 3):
        A = rng.normal(size=(m, m))
        Lf = A @ A.T + np.eye(m)
        gamma = rng.uniform(0.5, 3)
        e_f, lt = rng.normal(size=m), rng.normal(size=m)
        rate = force_filter_rate(e_f, lt, filter_gain(Lf, gamma))
        np.testing.assert_allclose(rate, lt - (1 + gamma**2) * Lf @ e_f, rtol=1e-13)


def test_filter_response_to_a_step():
    """ė = λ̃ − a e with constant λ̃: e(t) = λ̃/a (1 − exp(−a t)), a = (1+γ²)Λf."""
    gain = filter_gain(np.array([[10.0]]), 2.0)  # a = 50
    e, h, lt = np.zeros(1), 1e-4, np.array([3.0])
    f = lambda e: force_filter_rate(e, lt, gain)  # noqa: E731
    for _ in range(1000):  # RK4 to t = 0.1
        k1 = f(e)
        k2 = f(e + h / 2 * k1)
        k3 = f(e + h / 2 * k2)
        k4 = f(e + h * k3)
        e = e + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert e[0] == pytest.approx(3.0 / 50 * (1 - np.exp(-5.0)), rel=1e-10)


def test_static_gain_of_the_force_loop():
    """λ̃ = −kf e_f + z with (5): at steady state λ̃ = ((1+γ²)Λf + kf)⁻¹(1+γ²)Λf z; 50/70 for §4."""
    G = force_filter_static_gain(np.array([[10.0]]), 2.0, 20.0)
    assert G[0, 0] == pytest.approx(50 / 70)
    # integrate the loop ė = (−kf e + z) − a e to steady state and compare, m = 2
    Lf = np.array([[4.0, 1.0], [1.0, 3.0]])
    gamma, kf, z = 1.5, 7.0, np.array([1.0, -2.0])
    gain = filter_gain(Lf, gamma)
    e = np.zeros(2)
    for _ in range(20000):
        e = e + 1e-3 * force_filter_rate(e, -kf * e + z, gain)
    np.testing.assert_allclose(-kf * e + z, force_filter_static_gain(Lf, gamma, kf) @ z, rtol=1e-9)
