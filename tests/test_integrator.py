"""Fixed-step integrators: order of accuracy on a problem with a known solution."""

import numpy as np
import pytest

from holoforce.exceptions import SimulationError
from holoforce.simulation.integrator import RK2, RK4, SemiImplicitEuler, make_integrator

OMEGA = 2.0


def oscillator(t, x):
    """q̈ = −ω² q + cos t, plus a scalar state ẋ = −x (a controller-like state)."""
    return np.array([x[1], -OMEGA**2 * x[0] + np.cos(t), -x[2]]), None


def exact(t):
    # q(0) = 1, q̇(0) = 0: particular cos t / (ω² − 1) plus the homogeneous part
    c = 1.0 / (OMEGA**2 - 1)
    q = (1 - c) * np.cos(OMEGA * t) + c * np.cos(t)
    dq = -(1 - c) * OMEGA * np.sin(OMEGA * t) - c * np.sin(t)
    return np.array([q, dq, np.exp(-t)])


def integrate(integrator, h, T=2.0):
    x, t = exact(0.0), 0.0
    for _ in range(round(T / h)):
        x = integrator.step(oscillator, t, x, h, oscillator(t, x)[0])
        t += h
    return np.abs(x - exact(T)).max()


@pytest.mark.parametrize(
    "integrator, order", [(RK4(), 4), (RK2(), 2), (SemiImplicitEuler(1), 1)]
)
def test_observed_order(integrator, order):
    errors = [integrate(integrator, h) for h in (0.02, 0.01, 0.005)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    for r in ratios:
        assert 2 ** (order - 0.3) < r < 2 ** (order + 0.3)
    assert integrator.order == order


def test_semi_implicit_euler_uses_the_new_velocity():
    x = np.array([0.0, 1.0, 0.0])
    out = SemiImplicitEuler(1).step(oscillator, 0.0, x, 0.1, oscillator(0.0, x)[0])
    # q̇ ← 1 + 0.1·(0 + 1) = 1.1; q ← 0 + 0.1·1.1
    np.testing.assert_allclose(out[:2], [0.11, 1.1])


def test_rk4_calls_the_rhs_three_more_times():
    calls = []

    def f(t, x):
        calls.append(t)
        return -x, None

    RK4().step(f, 0.0, np.ones(1), 0.1, -np.ones(1))
    assert calls == pytest.approx([0.05, 0.05, 0.1])


def test_make_integrator():
    assert isinstance(make_integrator("rk4", 2), RK4)
    assert make_integrator("semi_implicit_euler", 3).n == 3
    with pytest.raises(SimulationError, match="unknown integrator 'rk45'"):
        make_integrator("rk45", 2)
