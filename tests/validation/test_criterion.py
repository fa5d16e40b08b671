"""holoforce.outputs.criterion: the L2 criterion (6)/(24) on signals with known integrals, the
true θ by least squares, and V along a run against the closed form."""

from __future__ import annotations

import math
import warnings

import numpy as np
import paper_closed_form as cf
import pytest
from framework_runs import paper_scenario

from holoforce.exceptions import (
    DimensionError,
    GainError,
    LogError,
    NonFiniteError,
    ParameterizationError,
)
from holoforce.outputs.criterion import (
    criterion_error,
    l2_criterion,
    l2_criterion_of_run,
    reduced_inertia_along,
    simulation_of,
    true_parameters,
)
from holoforce.simulation import build_simulation


def synthetic(n=4001, T=2.0):
    """s = sin t, e_m = cos t, e_f = 0.1 t, θ̂ = θ − [t, 0], λ̃ = 2, M_r = 3 (all analytic)."""
    t = np.linspace(0.0, T, n)
    s = np.sin(t)[:, None]
    e_m = np.cos(t)[:, None]
    e_f = 0.1 * t[:, None]
    theta = np.array([1.0, 2.0])
    theta_hat = theta[None, :] - np.column_stack([t, np.zeros(n)])
    lam_tilde = np.full((n, 1), 2.0)
    M_r = np.full(n, 3.0)
    return t, s, e_m, e_f, theta_hat, theta, lam_tilde, M_r


def test_criterion_integrals_match_their_closed_forms():
    t, s, e_m, e_f, th_hat, th, lt, M_r = synthetic()
    gamma, k_theta, rho4, Pm, G = 2.0, 5.0, 5.0, 5.0, 0.5
    c = l2_criterion(t, s, e_m, e_f, th_hat, th, lt, M_r, Pm=Pm, Gamma=G * np.eye(2),
                     gamma=gamma, k_theta=k_theta, rho4=rho4)  # fmt: skip
    T = t[-1]
    # γ² ∫ (sin² + cos² + (1 + γ²) (0.1 t)²) = γ² (T + (1 + γ²) 0.01 T³/3)
    lhs = gamma**2 * (T + (1 + gamma**2) * 0.01 * T**3 / 3)
    assert c.lhs[-1] == pytest.approx(lhs, rel=1e-6)
    assert c.theta_term[-1] == pytest.approx(T**3 / 3 / k_theta, rel=1e-6)
    assert c.force_term[-1] == pytest.approx(4.0 * T / (4 * rho4 * gamma**2), rel=1e-12)
    V = 0.5 * 3.0 * np.sin(t) ** 2 + Pm * np.cos(t) ** 2 + 0.5 * (0.1 * t) ** 2 + 0.5 * t**2 / G
    np.testing.assert_allclose(c.V, V, rtol=1e-12)
    assert c.V[0] == pytest.approx(Pm)
    np.testing.assert_allclose(c.margin, c.rhs - c.lhs)
    final = c.V[0] + c.theta_term[-1] + c.force_term[-1] - c.lhs[-1]
    assert c.summary()["margin"] == pytest.approx(final)
    # V̇ exactly: 3 sin cos − 2 Pm sin cos + 0.01 t + t / G
    V_dot = (3.0 - 2 * Pm) * np.sin(t) * np.cos(t) + 0.01 * t + t / G
    rate = (
        gamma**2 * (1 + (1 + gamma**2) * 0.01 * t**2) - t**2 / k_theta
        - 4.0 / (4 * rho4 * gamma**2)
    )  # fmt: skip
    np.testing.assert_allclose(c.residual[1:-1], (V_dot + rate)[1:-1], atol=1e-5)


def test_criterion_margin_tracks_every_horizon_and_d1_adds_its_energy():
    t, s, e_m, e_f, th_hat, th, lt, M_r = synthetic()
    kw = dict(Pm=5.0, Gamma=0.5 * np.eye(2), gamma=2.0, k_theta=5.0, rho4=5.0)
    c0 = l2_criterion(t, 10 * s, e_m, e_f, th_hat, th, lt, M_r, **kw)
    assert c0.min_margin == pytest.approx(np.min(c0.margin))
    assert c0.holds == (c0.min_margin >= 0)
    c1 = l2_criterion(t, 10 * s, e_m, e_f, th_hat, th, lt, M_r, d1=0.7, **kw)
    np.testing.assert_allclose(c1.margin - c0.margin, 0.49 * t, atol=1e-12)
    assert c1.d1_needed == c0.d1_needed  # a property of the run, not of the d1 assumed


def test_criterion_error_vector_is_s_em_ef_gamma_ef():
    e = criterion_error([[1.0]], [[2.0]], [[3.0]], 2.0)
    np.testing.assert_array_equal(e, [[1.0, 2.0, 3.0, 6.0]])


def test_criterion_rejects_bad_input():
    t, s, e_m, e_f, th_hat, th, lt, M_r = synthetic(n=11)
    kw = dict(Pm=5.0, Gamma=0.5 * np.eye(2), gamma=2.0, k_theta=5.0, rho4=5.0)
    with pytest.raises(DimensionError, match="theta"):
        l2_criterion(t, s, e_m, e_f, th_hat, th[:1], lt, M_r, **kw)
    with pytest.raises(DimensionError, match="e_m"):
        l2_criterion(t, s, e_m[:5], e_f, th_hat, th, lt, M_r, **kw)
    with pytest.raises(LogError, match="increasing"):
        l2_criterion(t[::-1], s, e_m, e_f, th_hat, th, lt, M_r, **kw)
    with pytest.raises(NonFiniteError, match="NaN"):
        l2_criterion(t, s * np.nan, e_m, e_f, th_hat, th, lt, M_r, **kw)
    with pytest.raises(GainError, match="gamma"):
        l2_criterion(t, s, e_m, e_f, th_hat, th, lt, M_r, **{**kw, "gamma": 0.0})
    with pytest.raises(GainError, match="d1"):
        l2_criterion(t, s, e_m, e_f, th_hat, th, lt, M_r, d1=-1.0, **kw)
    with pytest.raises(DimensionError, match="Q"):
        l2_criterion(t, s, e_m, e_f, th_hat, th, lt, M_r, Q=np.eye(3), **kw)


@pytest.fixture(scope="module")
def paper_sim():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build_simulation(paper_scenario())


def test_true_parameters_are_the_printed_ones_and_the_ideal_ones(paper_sim):
    """docs/example.md#model: printed θ = [3.7075, 0.95, 1, 2.85, 0.2, 0.5]; ideal = (5/4)θ for
    θ1..θ4."""
    sim = paper_sim
    printed, r1 = true_parameters(sim.parameterization, sim.plant.robot, sim.plant.friction)
    ideal, r2 = true_parameters(
        sim.parameterization, sim.plant.robot, sim.plant.friction, convention="ideal"
    )
    np.testing.assert_allclose(printed, cf.theta(0.95), atol=1e-10)
    np.testing.assert_allclose(ideal[:4], 1.25 * cf.theta(0.95)[:4], atol=1e-10)
    np.testing.assert_allclose(ideal[4:], [0.2, 0.5], atol=1e-10)
    assert r1 < 1e-12 and r2 < 1e-12
    M = np.asarray(sim.controller.gains.M)
    assert np.all(np.abs(printed) <= M)  # property (c) of the projection needs |θ_i| ≤ M_i
    assert not np.all(np.abs(ideal) <= M)  # the ideal θ1 = 4.634 > M1 = 4.3075
    with pytest.raises(ParameterizationError, match="convention"):
        true_parameters(sim.parameterization, sim.plant.robot, convention="exact")


def test_criterion_of_a_short_run_matches_the_closed_form_lyapunov_function():
    """V(t) along 0.5 s of the paper's run against V of the closed form (true M_r, printed θ)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scn = paper_scenario({"simulation.duration": 0.5, "simulation.step": 2e-3})
        sim = build_simulation(scn)
    log = sim.run()
    c = l2_criterion_of_run(log, sim)
    p, law = cf.PlantParams(), cf.LawParams()
    th = cf.theta(0.95)
    for k in range(0, len(log.t), 25):
        V = cf.lyapunov(log.s[k, 0], log.e_m[k, 0], log.e_f[k, 0], log.theta_hat[k], th,
                        log.q[k], log.t[k], p, law)  # fmt: skip
        assert c.V[k] == pytest.approx(V, rel=1e-10), k
    M_r = reduced_inertia_along(log, sim.plant)
    J = cf.Wall.true(p).J_at(log.q[0])
    assert M_r[0, 0, 0] == pytest.approx(J @ cf.mass_matrix(log.q[0], 0.95) @ J, rel=1e-12)
    # the same criterion from the log alone (simulation rebuilt from meta["scenario"])
    c2 = l2_criterion_of_run(log)
    np.testing.assert_allclose(c2.margin, c.margin, rtol=1e-12)
    assert simulation_of(log).plant.robot.nv == 2
    assert math.isfinite(c.summary()["ratio"])


def test_criterion_of_run_needs_the_adaptive_law():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = build_simulation(
            paper_scenario({"controller.kind": "computed_torque", "simulation.duration": 0.01})
        )
    with pytest.raises(LogError, match="paper's law"):
        l2_criterion_of_run(sim.run(), sim)


@pytest.mark.parametrize("name", ["paper_two_link", "panda_slot_line", "paper_ellipse"])
def test_reduced_inertia_is_that_of_the_constrained_state_at_every_sample(name):
    """M_r from A alone (the report's path) is JᵀMJ with the J of ``Constraint.state``, for a
    plane (m = 1), a slot line (m = 2, n = 7) and an ellipse, along a short run: to 1e-12
    relative (one kinematics call instead of another: round-off at most)."""
    from holoforce.scenario import load_scenario

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = build_simulation(load_scenario(name, overrides={"simulation.duration": 0.05}))
        log = sim.run()
    M_r = reduced_inertia_along(log, sim.plant)
    c, plant = sim.plant.constraint, sim.plant
    assert M_r.shape == (len(log.t), c.n - c.m, c.n - c.m) and len(log.t) > 10
    for k, (t, q) in enumerate(zip(log.t, log.q, strict=True)):
        J = c.state(q, None, float(t)).J
        expected = J.T @ plant.mass_matrix(q) @ J
        scale = np.abs(expected).max()
        np.testing.assert_allclose(M_r[k], expected, rtol=1e-12, atol=1e-12 * scale)
    bad = log.q.copy()
    bad[3, 0] = np.nan
    log.q = bad
    with pytest.raises(LogError, match="non-finite"):
        reduced_inertia_along(log, plant)
