"""The true plant: KKT dynamics, Pinocchio's multiplier, the paper's closed forms, projection."""

import logging
import re
import warnings

import numpy as np
import pinocchio as pin
import pytest

from holoforce.constraints.loader import load_constraint
from holoforce.exceptions import SimulationError, UnknownFrameError
from holoforce.robot import Robot
from holoforce.simulation import (
    JointFriction,
    TangentialFriction,
    TruePlant,
    Unstructured,
    sinusoidal_disturbance,
)

L1 = 0.95
G = 9.81


@pytest.fixture(scope="module")
def paper():
    robot = Robot.load("paper_two_link")
    return load_constraint("paper_vertical_line", robot)


@pytest.fixture(scope="module")
def panda():
    robot = Robot.load("panda")
    return load_constraint("panda_tilted_moving_plane", robot)


def _paper_plant(uc, **kw):
    true = uc.true
    return TruePlant(
        true.robot,
        true,
        friction=JointFriction(2, 0.2, 0.5, 0.1, 0.1),
        tangential_friction=TangentialFriction("ee", 0.2, 0.1),
        disturbance=sinusoidal_disturbance(2, 0.2, 200.0),
        **kw,
    )


# --- the closed forms of docs/example.md (#integration), numpy only -----------------------------


def _omega(q1, t):
    """Ω(q1, t) and its derivatives Ω_1, Ω_t, Ω_11, Ω_1t, Ω_tt (true wall, l1 = 0.95)."""
    a = 1 + 0.01 * np.sin(3 * t) - L1 * np.cos(q1)
    a1, at = L1 * np.sin(q1), 0.03 * np.cos(3 * t)
    a11, a1t, att = L1 * np.cos(q1), 0.0, -0.09 * np.sin(3 * t)
    r = 1 / np.sqrt(1 - a * a)
    om = np.arccos(a) - q1
    om1 = -a1 * r - 1
    omt = -at * r

    def second(ax, ay, axy):
        return -axy * r - ax * a * ay * r**3

    return om, om1, omt, second(a1, a1, a11), second(a1, at, a1t), second(at, at, att)


def _paper_terms(q, dq, t):
    """M, C q̇, F (gravity, joint friction, Stribeck, tangential, d0) and A of the true arm."""
    th1, th2, th3, th4 = 3 * L1**2 + 1, L1, 1.0, 3 * L1
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    M = np.array([[th1 + 2 * th2 * c2, th3 + th2 * c2], [th3 + th2 * c2, th3]])
    C = np.array([[-th2 * dq[1] * s2, -th2 * (dq[0] + dq[1]) * s2], [th2 * dq[0] * s2, 0.0]])
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    g = np.array([th4 * G * c1 + th3 * G * c12, th3 * G * c12])
    fric = 0.2 * dq + 0.5 * np.sign(dq) + 0.1 * np.sign(dq) * np.exp(-np.abs(dq) / 0.1)
    s1, s12 = np.sin(q[0]), np.sin(q[0] + q[1])
    Jq = np.array([[-L1 * s1 - s12, -s12], [L1 * c1 + c12, c12]])
    ydot = (Jq @ dq)[1]
    tang = Jq.T @ np.array([0.0, 0.2 * np.sign(ydot) + 0.1 * ydot])
    d0 = 0.2 * np.sin(200 * t) * np.ones(2)
    return M, C @ dq, g + fric + tang + d0, Jq[:1]


def test_paper_plant_equals_the_reduced_closed_forms(paper):
    """On the true manifold the KKT solution is the docs/example.md#integration reduced-coordinate
    one, to 1e-8."""
    plant = _paper_plant(paper)
    rng = np.random.default_rng(0)
    for _ in range(25):
        t = rng.uniform(0, 10)
        q1 = rng.uniform(0.3, 1.2)
        dq1 = rng.normal()
        tau = rng.normal(scale=20, size=2)
        om, om1, omt, om11, om1t, omtt = _omega(q1, t)
        q = np.array([q1, om])
        J = np.array([1.0, om1])
        dq = J * dq1 + np.array([0.0, omt])
        a_c = np.array([0.0, om11 * dq1**2 + 2 * om1t * dq1 + omtt])
        M, Cdq, F, A = _paper_terms(q, dq, t)
        ddq1 = J @ (tau - Cdq - F - M @ a_c) / (J @ M @ J)
        ddq = J * ddq1 + a_c
        lam = A @ (M @ ddq + Cdq + F - tau) / (A @ A.T)[0]
        sol = plant.solve(t, q, dq, tau)
        assert abs(sol.phi[0]) < 1e-12
        np.testing.assert_allclose(sol.ddq, ddq, rtol=0, atol=1e-8)
        np.testing.assert_allclose(sol.lam, lam, rtol=0, atol=1e-8)


@pytest.mark.parametrize("which", ["paper", "panda"])
def test_kkt_multiplier_equals_pinocchio_forward_dynamics(which, paper, panda):
    uc = paper if which == "paper" else panda
    true = uc.true
    robot = true.robot
    n = robot.nv
    friction = JointFriction(n, 0.2, 0.5, 0.1, 0.1)
    kw = dict(friction=friction, tangential_friction=TangentialFriction(true.frame, 0.2, 0.1,
              local_point=true.local_point), disturbance=sinusoidal_disturbance(n))
    kkt = TruePlant(robot, true, **kw)
    pinoc = TruePlant(robot, true, solver="pinocchio", **kw)
    rng = np.random.default_rng(1)
    for _ in range(10):
        q = true.reference_q + rng.normal(scale=0.2, size=n)
        dq = rng.normal(size=n)
        tau = rng.normal(scale=5, size=n)
        t = rng.uniform(0, 5)
        a, b = kkt.solve(t, q, dq, tau), pinoc.solve(t, q, dq, tau)
        np.testing.assert_allclose(a.lam, b.lam, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(a.ddq, b.ddq, rtol=1e-9, atol=1e-9)
        # and it is the multiplier of eq. (3): M q̈ + C q̇ + F = τ + Aᵀλ, A q̈ = γ
        M = robot.mass_matrix(q)
        A = true.jacobian(q, t)
        np.testing.assert_allclose(M @ a.ddq + a.bias + a.external, tau + A.T @ a.lam, atol=1e-9)
        phi_ddot = A @ a.ddq + true.drift(q, dq, t)
        np.testing.assert_allclose(
            phi_ddot, -2 * kkt.alpha * a.phi_dot - kkt.beta**2 * a.phi, atol=1e-8
        )


def test_lambda_pushes_along_the_gradient(paper):
    """With τ = 0 on the fixed nominal wall, the arm falls; λ holds it: the sign of +Aᵀλ."""
    nominal = paper.nominal
    plant = TruePlant(nominal.robot, nominal, baumgarte_alpha=0, baumgarte_beta=0)
    q = np.array([0.6, nominal.psi(np.array([0.6]), 0.0)[0]])
    sol = plant.solve(0.0, q, np.zeros(2), np.zeros(2))
    A = nominal.jacobian(q, 0.0)
    M = nominal.robot.mass_matrix(q)
    g = nominal.robot.gravity(q)
    # λ is exactly the multiplier that makes A q̈ = 0 with M q̈ = −g + Aᵀλ.
    Minv = np.linalg.inv(M)
    lam = (A @ Minv @ g) / (A @ Minv @ A.T)
    np.testing.assert_allclose(sol.lam, lam.ravel(), atol=1e-12)
    np.testing.assert_allclose(A @ sol.ddq, [0.0], atol=1e-12)


def test_unstructured_scalings(paper):
    true = paper.true
    robot = true.robot
    a, b, c = 0.3, -0.2, 0.1
    plant = TruePlant(robot, true, unstructured=Unstructured(a, b, c))
    q, dq, tau = np.array([0.6, 0.8]), np.array([0.4, -0.7]), np.array([3.0, 1.0])
    sol = plant.solve(0.2, q, dq, tau)
    M = (1 + a) * robot.mass_matrix(q)
    g = robot.gravity(q)
    Cdq = robot.bias(q, dq) - g
    bias = (1 + b) * Cdq + (1 + c) * g
    np.testing.assert_allclose(sol.bias, bias, atol=1e-12)
    A = true.jacobian(q, 0.2)
    np.testing.assert_allclose(M @ sol.ddq + bias, tau + A.T @ sol.lam, atol=1e-10)


def test_M_C_F_are_the_terms_the_plant_solves_with(paper):
    """mass, coriolis, forces (the DynamicsModel design samples): M q̈ + C q̇ + F = τ + Aᵀλ."""
    true = paper.true
    a, b, c = 0.3, -0.2, 0.1
    plant = _paper_plant(paper, unstructured=Unstructured(a, b, c))
    rng = np.random.default_rng(4)
    for _ in range(5):
        q, dq, tau, t = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2), 0.3
        sol = plant.solve(t, q, dq, tau)
        C, F = plant.coriolis(q, dq), plant.forces(q, dq, t)
        np.testing.assert_allclose(C, (1 + b) * true.robot.coriolis_matrix(q, dq), atol=1e-14)
        np.testing.assert_allclose(F - (1 + c) * true.robot.gravity(q), sol.external, atol=1e-13)
        np.testing.assert_allclose(C @ dq + F, sol.bias + sol.external, atol=1e-12)
        lhs = plant.mass(q) @ sol.ddq + C @ dq + F
        np.testing.assert_allclose(lhs, tau + true.jacobian(q, t).T @ sol.lam, atol=1e-9)


def test_disturbance_enters_F(paper):
    """d(t) is a term of F (left of eq. (3)): the plant under τ with d is the plant under τ − d."""
    true = paper.true
    base = TruePlant(true.robot, true)
    dist = TruePlant(true.robot, true, disturbance=sinusoidal_disturbance(2, 0.2, 200.0))
    q, dq, tau, t = np.array([0.6, 0.8]), np.array([0.4, -0.7]), np.array([3.0, 1.0]), 0.01
    d = 0.2 * np.sin(200 * t) * np.ones(2)
    with_d = dist.solve(t, q, dq, tau)
    np.testing.assert_allclose(with_d.ddq, base.solve(t, q, dq, tau - d).ddq, atol=1e-12)
    np.testing.assert_allclose(with_d.external, d, atol=1e-15)
    assert not np.allclose(with_d.ddq, base.solve(t, q, dq, tau + d).ddq)


def test_projection_puts_the_state_on_the_manifold(panda):
    true = panda.true
    plant = TruePlant(true.robot, true)
    rng = np.random.default_rng(5)
    q = true.reference_q + rng.normal(scale=0.05, size=7)
    dq = rng.normal(size=7)
    q2, dq2 = plant.project(q, dq, 0.7)
    assert abs(true.value(q2, 0.7)[0]) <= 1e-12
    A = true.jacobian(q2, 0.7)
    np.testing.assert_allclose(A @ dq2 + true.time_derivative(q2, 0.7), [0.0], atol=1e-12)
    # the velocity correction is along Aᵀ (the least-norm one)
    corr = dq2 - dq
    assert np.linalg.matrix_rank(np.column_stack([corr, A.T]), tol=1e-9) == 1


def _near_the_manifold(true, plant, phi_target, t, seed):
    """A state whose φ is φ_target (to O(φ²)): a projected random state, then
    q + A⁺(φ_target − φ)."""
    rng = np.random.default_rng(seed)
    q, dq = plant.project(true.reference_q + rng.normal(scale=0.03, size=7), rng.normal(size=7), t)
    A = true.jacobian(q, t)
    phi = np.atleast_1d(true.value(q, t))
    return q + A.T @ np.linalg.solve(A @ A.T, phi_target - phi), dq


@pytest.mark.parametrize("name", ["panda_tilted_moving_plane", "panda_line"])
def test_projection_takes_one_step_below_the_tolerance_and_is_continuous_in_phi(name):
    """‖φ‖∞ ≤ 1e-10: exactly one step q ← q − A⁺φ, also when ‖φ‖∞ ≤ projection_tol (m = 1 and
    m = 2), so two states on either side of the tolerance are moved to the same q (up to
    round-off), not one by −A⁺φ and the other not at all."""
    true = load_constraint(name, Robot.load("panda")).true
    plant = TruePlant(true.robot, true)
    tol, t = plant.projection_tol, 0.4
    direction = np.ones(true.m)  # ‖φ‖∞ = the size
    moved = {}
    for label, size in (("below", tol * (1 - 1e-3)), ("above", tol * (1 + 1e-3)), ("small", 3e-11)):
        q, dq = _near_the_manifold(true, plant, size * direction, t, seed=3)
        phi = np.atleast_1d(true.value(q, t))
        assert (np.max(np.abs(phi)) <= tol) == (label == "below")  # the case it stands for
        A = true.jacobian(q, t)
        q2, dq2 = plant.project(q, dq, t)
        np.testing.assert_allclose(q2, q - A.T @ np.linalg.solve(A @ A.T, phi), rtol=0, atol=1e-16)
        assert np.max(np.abs(q2 - q)) > 0.5 * size / np.max(np.linalg.norm(A, axis=1))
        assert np.max(np.abs(true.value(q2, t))) <= 1e-15  # O(‖φ‖²) and round-off
        r = A @ dq + true.time_derivative(q, t)
        np.testing.assert_allclose(dq2, dq - A.T @ np.linalg.solve(A @ A.T, r), atol=1e-13)
        moved[label] = q2
    # φ 2e-15 apart on either side of the tolerance: q after the projection 1e-16 apart
    assert np.max(np.abs(moved["below"] - moved["above"])) <= 1e-15


def test_initial_state_is_projected_onto_the_true_wall(paper, caplog):
    """docs/example.md#initial-state: q2(0) = 0.868385, q̇2(0) = v2(0) = −0.030484.

    The projection is reported as an info-level log message, not a warning."""
    plant = _paper_plant(paper)
    with warnings.catch_warnings(), caplog.at_level(logging.INFO, "holoforce.simulation.plant"):
        warnings.simplefilter("error")
        q, dq = plant.initial_state([0.524, 0.913], [0.0, 0.0])
    assert re.search(r"initial state projected .*max change 0\.0446", caplog.text)
    np.testing.assert_allclose(q, [0.524, 0.868385], atol=5e-7)
    np.testing.assert_allclose(dq, [0.0, -0.030484], atol=5e-7)
    om, _, omt, *_ = _omega(0.524, 0.0)
    np.testing.assert_allclose([q[1], dq[1]], [om, omt], atol=1e-10)


def test_initial_state_not_projected_on_request(paper):
    plant = _paper_plant(paper)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        q, _ = plant.initial_state([0.524, 0.913], [0.0, 0.0], project=False)
    np.testing.assert_array_equal(q, [0.524, 0.913])


def test_initial_state_far_from_the_constraint_is_refused(paper):
    plant = _paper_plant(paper)
    with pytest.raises(SimulationError, match=r"away from the true constraint.*bound 0\.1") as err:
        plant.initial_state([0.524, 1.3], [0.0, 0.0])
    # the message names the scenario key to change, and a value that would pass
    assert "plant.initial.max_offset" in str(err.value)
    suggested = float(str(err.value).rsplit("plant.initial.max_offset=", 1)[1])
    plant.initial_state([0.524, 1.3], [0.0, 0.0], max_offset=suggested)
    with pytest.raises(SimulationError, match="cannot be put on the true constraint"):
        plant.initial_state([-2.5, 0.5], [0.0, 0.0])  # no ψ: the wall is out of reach


def test_bad_plant_arguments(paper, panda):
    true = paper.true
    with pytest.raises(SimulationError, match="solver"):
        TruePlant(true.robot, true, solver="lu")
    with pytest.raises(SimulationError, match="baumgarte"):
        TruePlant(true.robot, true, baumgarte_alpha=-1.0)
    with pytest.raises(SimulationError, match="n = 7"):
        TruePlant(true.robot, panda.true)
    with pytest.raises(SimulationError, match="joint friction is for 3"):
        TruePlant(true.robot, true, friction=JointFriction(3, 0.1))
    with pytest.raises(UnknownFrameError):
        TruePlant(true.robot, true, tangential_friction=TangentialFriction("no_frame", 0.1))
    with pytest.raises(SimulationError, match="pinocchio"):
        TruePlant(true.robot, true, solver="pinocchio", unstructured=Unstructured(0.1))
    with pytest.raises(SimulationError, match="> -1"):
        Unstructured(mass=-1.0)


def test_baumgarte_coefficients_are_public_and_read_only(paper):
    """2α, β² and the stiction rows' α: what the compiled plant reads (core_plant)."""
    plant = TruePlant(paper.true.robot, paper.true, baumgarte_alpha=7.5, baumgarte_beta=3.0)
    assert (plant.two_alpha, plant.beta_squared, plant.stiction_alpha) == (15.0, 9.0, 7.5)
    rest = TruePlant(paper.true.robot, paper.true, baumgarte_alpha=0.0, baumgarte_beta=3.0)
    assert (rest.two_alpha, rest.stiction_alpha) == (0.0, 20.0)
    for name in ("two_alpha", "beta_squared", "stiction_alpha"):
        with pytest.raises(AttributeError):
            setattr(plant, name, 1.0)


def test_energy_is_the_pinocchio_one(paper):
    true = paper.true
    plant = TruePlant(true.robot, true)
    q, dq = np.array([0.6, 0.8]), np.array([0.4, -0.7])
    model, data = true.robot.model, true.robot.model.createData()
    want = pin.computeKineticEnergy(model, data, q, dq) + pin.computePotentialEnergy(model, data, q)
    assert plant.energy(q, dq) == pytest.approx(want, rel=1e-12)
