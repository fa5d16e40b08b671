"""The framework's generic path against the independent closed form, at random states (1e-9).

Generic path = Pinocchio dynamics of the URDF arm (``urdf/paper_two_link.urdf``, perturbed to
l1 = 0.95 for the plant), the constraint API (``constraints/paper_vertical_line.toml``: a
plane constraint on frame ``ee``), the plant's friction/disturbance terms and the generic law
(``RobustAdaptiveController`` and its baselines), all built from the scenario by
``build_simulation``. The closed form (``paper_closed_form``) is docs/theory.md and docs/example.md
in numpy.

States: q1 ∈ [0.3, 1.3] rad (the paper's motion is q1d ∈ [0.29, 1.29]), t ∈ [0, 10] s,
q̇1 ∈ [−3, 3] rad/s; "on the wall" states have q2 = Ω(q1, t), q̇ = J q̇1 + v; "measured"
states add up to ±0.05 rad to q2 and a random q̇2 (the law must work off its nominal wall).
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import paper_closed_form as cf
import pytest
from framework_runs import paper_scenario

from holoforce import Configuration
from holoforce.control import make_controller
from holoforce.models import PaperTwoLinkParameterization
from holoforce.simulation import build_simulation

TOL = 1e-9
N_STATES = 25


def close(a, b, scale=1.0):
    """|a − b| ≤ 1e-9 · max(1, scale): relative to the size of the quantity."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, (a.shape, b.shape)
    bound = TOL * max(1.0, scale, float(np.max(np.abs(b))) if b.size else 0.0)
    err = float(np.max(np.abs(a - b))) if a.size else 0.0
    assert err <= bound, f"max |a − b| = {err:.3g} > {bound:.3g}\na = {a}\nb = {b}"


def build(overrides=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build_simulation(paper_scenario(overrides))


@pytest.fixture(scope="module")
def sim():
    return build()


def wall_states(rng, wall: cf.Wall, n=N_STATES):
    for _ in range(n):
        q1 = rng.uniform(0.3, 1.3)
        t = rng.uniform(0.0, 10.0)
        dq1 = rng.uniform(-3.0, 3.0)
        yield t, wall.state(q1, dq1, t)


def measured_states(rng, n=N_STATES):
    nominal = cf.Wall(1.0)
    for _ in range(n):
        q1 = rng.uniform(0.3, 1.3)
        t = rng.uniform(0.0, 10.0)
        q = np.array([q1, nominal.psi(q1, t)["Omega"] + rng.uniform(-0.05, 0.05)])
        dq = rng.uniform(-3.0, 3.0, size=2)
        yield t, q, dq


# --- dynamics ----------------------------------------------------------------------------------


@pytest.mark.parametrize("which,l1", [("true", 0.95), ("nominal", 1.0)])
def test_dynamics_match_closed_form(sim, rng, which, l1):
    robot = sim.true_robot if which == "true" else sim.robot
    for _ in range(N_STATES):
        q = rng.uniform(-math.pi, math.pi, size=2)
        dq = rng.uniform(-3.0, 3.0, size=2)
        ddq = rng.uniform(-10.0, 10.0, size=2)
        M = cf.mass_matrix(q, l1)
        C = cf.coriolis_matrix(q, dq, l1)
        g = cf.gravity(q, l1)
        close(robot.mass_matrix(q), M)
        close(robot.coriolis_matrix(q, dq), C)
        close(robot.gravity(q), g)
        close(robot.bias(q, dq), C @ dq + g)
        close(robot.inverse_dynamics(q, dq, ddq), M @ ddq + C @ dq + g)


def test_plant_external_forces_match_closed_form(sim, rng):
    """Friction + Stribeck + wall friction + d0 (the part of F beyond gravity)."""
    p = cf.PlantParams()
    plant = sim.plant
    for t, st in wall_states(rng, cf.Wall.true(p)):
        q, dq = st["q"], st["dq"]
        config = Configuration(sim.true_robot, q, dq)
        A = sim.constraint.true.jacobian(q, t)
        expected = cf.joint_friction(dq, p) + cf.surface_friction(q, dq, p) + cf.disturbance(t, p)
        close(plant.external_forces(config, A, t), expected)


def test_wall_friction_normal_direction_matches_closed_form(rng):
    sim = build({"plant.tangential_friction.direction": "normal"})
    p = cf._replace(cf.PlantParams(), surface_direction="normal")
    for t, st in wall_states(rng, cf.Wall.true(p), n=10):
        q, dq = st["q"], st["dq"]
        config = Configuration(sim.true_robot, q, dq)
        A = sim.constraint.true.jacobian(q, t)
        close(sim.plant.tangential_friction.torque(config, A), cf.surface_friction(q, dq, p))


def test_plant_solution_matches_reduced_dynamics(sim, rng):
    """KKT + Baumgarte on the wall = docs/example.md#integration's reduced-coordinate q̈1 and λ."""
    p = cf.PlantParams()
    for t, st in wall_states(rng, cf.Wall.true(p)):
        tau = rng.uniform(-50.0, 50.0, size=2)
        ref = cf.reduced_dynamics(t, st["q"][0], st["dq"][0], tau, p)
        sol = sim.plant.solve(t, st["q"], st["dq"], tau)
        close(sol.ddq, ref["ddq"], scale=10.0)
        close(sol.lam, [ref["lam"]], scale=10.0)
        close(sol.phi, [0.0])


# --- constraint quantities ---------------------------------------------------------------------


@pytest.mark.parametrize("which", ["true", "nominal"])
def test_constraint_quantities_match_closed_form(sim, rng, which):
    p = cf.PlantParams()
    wall = cf.Wall.true(p) if which == "true" else cf.Wall(1.0)
    c = sim.constraint.true if which == "true" else sim.constraint.nominal
    for t, st in wall_states(rng, wall):
        q, dq = st["q"], st["dq"]
        close(c.value(q, t), [wall.phi(q, t)])
        close(c.value(q, t), [0.0])
        close(c.jacobian(q, t), wall.A(q))
        close(c.time_derivative(q, t), [wall.phi_t(t)])
        close(c.psi(q[:1], t, q2_guess=q[1:] + 0.05), q[1:])  # Newton, same branch
        cs = c.state(q, dq, t)
        close(cs.J, st["J"].reshape(2, 1))
        close(cs.v, st["v"])
        close(cs.J_dot, st["J_dot"].reshape(2, 1))
        close(cs.v_dot, st["v_dot"])
        close(cs.A @ cs.J, [[0.0]])  # A J = 0
    for t, q, dq in measured_states(rng):  # off the wall: J = [1; −A1/A2] at the measured q
        close(c.state(q, dq, t).J, wall.J_at(q).reshape(2, 1))
        close(c.value(q, t), [wall.phi(q, t)])


def test_initial_state_projection_matches_closed_form(sim):
    """docs/example.md#initial-state: q2(0) = Ω(0.524, 0) = 0.868385 and q̇2(0) = v2(0) = −0.030484
    on the true wall."""
    st = cf.Wall.true(cf.PlantParams()).state(0.524, 0.0, 0.0)
    close(sim.q0, st["q"])
    close(sim.dq0, st["dq"])
    assert abs(st["q"][1] - 0.868385) < 5e-7 and abs(st["dq"][1] + 0.030484) < 5e-7


# --- regressor ---------------------------------------------------------------------------------


@pytest.mark.parametrize("kappa", [0.8, 1.0])
def test_paper_regressor_matches_closed_form(rng, kappa):
    par = PaperTwoLinkParameterization(kappa=kappa)
    for _ in range(N_STATES):
        q, dq, u, du = (rng.uniform(-3.0, 3.0, size=2) for _ in range(4))
        close(par.regressor(q, dq, u, du), cf.regressor(q, dq, u, du, kappa))


def test_pinocchio_regressor_matches_closed_form_model(sim, rng):
    """Pinocchio's standard regressor times its θ is M u̇ + C u + g; with κ = 1 and no friction
    the paper's six-parameter Y θ is the same physical arm (and κ Y θ_inertial for κ = 4/5)."""
    for which, l1 in (("nominal", 1.0), ("true", 0.95)):
        robot = sim.robot if which == "nominal" else sim.true_robot
        th = cf.theta(l1, viscous=0.0, coulomb=0.0)
        for _ in range(10):
            q, dq, u, du = (rng.uniform(-3.0, 3.0, size=2) for _ in range(4))
            model = cf.mass_matrix(q, l1) @ du + cf.coriolis_matrix(q, dq, l1) @ u + cf.gravity(
                q, l1
            )
            Ys = robot.regressor(q, dq, u, du) @ robot.parameters()
            close(Ys, model, scale=10.0)
            close(cf.regressor(q, dq, u, du, 1.0) @ th, model, scale=10.0)
            close(cf.regressor(q, dq, u, du, 0.8) @ th, 0.8 * model, scale=10.0)


# --- the control law ---------------------------------------------------------------------------


def controller_for(sim, kind="paper", options=None, gains=None):
    section = sim.scenario.controller
    return make_controller(
        kind,
        robot=sim.robot,
        parameterization=sim.parameterization,
        constraint=sim.constraint.nominal,
        q1d=sim.q1d,
        lambda_d=sim.lambda_d,
        gains=dataclasses.replace(section.gains, **(gains or {})),
        options=dataclasses.replace(section.options, **(options or {})),
    )


LAW_CASES = {
    "default": ({}, {}, {}),
    "delta_reading": ({"five_reading": "delta"}, {}, {"delta": 5.0}),
    "evaluate_on_nominal_wall": ({"evaluate_at": "nominal_manifold"}, {},
                                 {"evaluate_at": "nominal_manifold"}),
    "simplified_projection": ({"projection": "simplified"}, {}, {"projection": "simplified"}),
    "no_projection": ({"projection": "none"}, {}, {"projection": "none"}),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(LAW_CASES))
def test_paper_law_matches_closed_form(sim, rng, case):
    """τ (9), v_a (13), θ̂̇ = Proj(θ̂, ΓYᵀJ*s) (10)–(11) and ė_f (5) at random states."""
    options, gains, law_changes = LAW_CASES[case]
    ctrl = controller_for(sim, options=options, gains=gains)
    law = cf.LawParams(**law_changes)
    for t, q, dq in measured_states(rng):
        # θ̂ around and beyond the bounds M_i (inside M_i + ε) to exercise the projection
        theta_hat = law.M_arr * rng.uniform(-1.3, 1.3, size=6)
        e_f = rng.uniform(-0.5, 0.5)
        lam = rng.uniform(0.0, 10.0)
        out = ctrl.compute(t, q, dq, np.concatenate([theta_hat, [e_f]]))
        ref = cf.control(t, q, dq, theta_hat, e_f, law)
        close(out.tau, ref["tau"], scale=100.0)
        close(out.signals["s"], [ref["s"]])
        close(out.signals["e_m"], [ref["e_m"]])
        close(out.signals["v_a"], [ref["v_a"]], scale=100.0)
        d = ctrl.derivative(out, np.array([lam]))
        close(d[:6], cf.projection(theta_hat, ref["rho"], law), scale=100.0)
        close(d[6:], [cf.filter_rate(e_f, lam, ref["lam_d"], law)], scale=100.0)


@pytest.mark.parametrize("kind", ["no_robust", "no_adaptation"])
def test_baseline_laws_match_closed_form(sim, rng, kind):
    ctrl = controller_for(sim, kind=kind)
    law = cf.LawParams(use_robust=kind != "no_robust", adapt=kind != "no_adaptation")
    for t, q, dq in measured_states(rng, n=10):
        theta_hat = law.M_arr * rng.uniform(-0.9, 0.9, size=6)
        e_f = rng.uniform(-0.5, 0.5)
        out = ctrl.compute(t, q, dq, np.concatenate([theta_hat, [e_f]]))
        ref = cf.control(t, q, dq, theta_hat, e_f, law)
        close(out.tau, ref["tau"], scale=100.0)
        d = ctrl.derivative(out, np.array([5.0]))
        close(d[:6], cf.projection(theta_hat, ref["rho"], law) if law.adapt else np.zeros(6))


def test_computed_torque_baseline_matches_closed_form(sim, rng):
    """τ = M(q)(J* a1 + J̇* q̇1 + v̇*) + C q̇ + g − A*ᵀ(λd + ki z), nominal physical arm (l1 = 1),
    a1 = q̈1d + Kd ė_m + Kp e_m with the defaults Kp = Λm², Kd = 2Λm, ki = kf."""
    ctrl = controller_for(sim, kind="computed_torque")
    law = cf.LawParams()
    Kp, Kd, ki = law.Lambda_m**2, 2 * law.Lambda_m, law.kf
    nominal = cf.Wall(1.0)
    for t, q, dq in measured_states(rng, n=10):
        z = rng.uniform(-0.5, 0.5)
        out = ctrl.compute(t, q, dq, np.array([z]))
        o = nominal.psi(q[0], t)
        Js = np.array([1.0, o["Omega_1"]])
        Js_dot = np.array([0.0, o["Omega_11"] * dq[0]])
        q1d, dq1d, ddq1d = cf.sinusoid(law.q1d, t)
        lam_d = cf.sinusoid(law.lambda_d, t)[0]
        a1 = ddq1d + Kd * (dq1d - dq[0]) + Kp * (q1d - q[0])
        a = Js * a1 + Js_dot * dq[0]
        tau = (
            cf.mass_matrix(q, 1.0) @ a + cf.coriolis_matrix(q, dq, 1.0) @ dq + cf.gravity(q, 1.0)
            - nominal.A(q)[0] * (lam_d + ki * z)
        )  # fmt: skip
        close(out.tau, tau, scale=100.0)
