"""The compiled core's kernels (cpp/core.cpp) against the Python reference at random states.

Each kernel is called on both sides at the same state: M, g, C q̇ + g, frame placements and
Jacobians of the serialised model; φ, A, ∂φ/∂t, Ȧ, drift, J, v, J̇, v̇ and ψ of the plane kind;
the law's τ, signals and ẋ_c; the plant's q̈, λ, external forces and projection. The figure
held is 1e-12 relative to each quantity's size (round-off of a different summation order).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from holoforce.compiled import core_module, core_signal
from holoforce.constraints import load_constraint
from holoforce.constraints.compiled import core_constraint
from holoforce.control.compiled import core_law
from holoforce.robot import Configuration, Robot
from holoforce.signals import signal_from_spec
from holoforce.simulation import build_simulation
from holoforce.simulation.compiled import core_plant

core, REASON = core_module()
pytestmark = pytest.mark.skipif(core is None, reason=f"compiled core unavailable: {REASON}")

RTOL = 1e-12


def close(a, b, rtol: float = RTOL) -> None:
    """|a − b| ≤ rtol · max(1, max|b|) entry-wise (the size-relative figure of the module)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, (a.shape, b.shape)
    scale = max(1.0, float(np.max(np.abs(b))) if b.size else 1.0)
    assert np.max(np.abs(a - b), initial=0.0) <= rtol * scale, np.max(np.abs(a - b))


@pytest.fixture(scope="module")
def paper():
    return build_simulation("paper_two_link", overrides={"simulation.duration": 0.01})


@pytest.fixture(scope="module")
def panda():
    """The Panda (fingers locked) and its tilted moving plane with an offset contact point."""
    robot = Robot.load("panda")
    uc = load_constraint(
        "panda_tilted_moving_plane", robot, overrides={"frame": "panda_hand",
                                                       "local_point": [0.0, 0.0, 0.1034]},
    )  # fmt: skip
    return robot, uc


def near_manifold(c, rng, t: float, spread: float = 0.05):
    """A state near φ(·, t) = 0: ψ from a random q1 near reference_q, then a small offset."""
    part = c.partition
    q1 = c.reference_q[part.q1] + spread * rng.standard_normal(c.n - c.m)
    q = c.on_manifold(q1, t, q2_guess=c.reference_q[part.q2])
    return q + 1e-3 * rng.standard_normal(c.n), rng.standard_normal(c.n)


def test_model_probe_matches_pinocchio(panda):
    """M, g, C q̇ + g, a frame's placement, J and J̇ of the model passed as a string."""
    robot, _ = panda
    rng = np.random.default_rng(1)
    model, data = robot.model, robot.model.createData()
    fid = robot.frame_id("panda_hand")
    text = model.saveToString()
    for _ in range(5):
        q = pin.randomConfiguration(model)
        dq = rng.standard_normal(model.nv)
        got = core.probe(text, q, dq, fid)
        assert got["nq"] == model.nq == 7  # the locked fingers stay locked
        M = pin.crba(model, data, q).copy()
        M[np.tril_indices(model.nv, -1)] = M.T[np.tril_indices(model.nv, -1)]
        close(got["M"], M)
        close(got["g"], pin.computeGeneralizedGravity(model, data, q))
        close(got["nle"], pin.nonLinearEffects(model, data, q, dq))
        config = Configuration(robot, q, dq)
        close(got["translation"], config.frame_position(fid))
        close(got["rotation"], config.frame_rotation(fid))
        close(got["J"], config.frame_jacobian(fid))
        close(got["J_dot"], config.frame_jacobian_dot(fid))


def test_perturbed_model_comes_along(paper):
    """The true robot (l1 = 0.95) serialised: its placement differs from the nominal one's."""
    true_robot = paper.plant.robot
    q, dq = np.array([0.3, 0.9]), np.array([0.1, -0.2])
    fid = true_robot.frame_id("ee")
    got = core.probe(true_robot.model.saveToString(), q, dq, fid)
    close(got["translation"], Configuration(true_robot, q, dq).frame_position(fid))
    nominal = core.probe(paper.robot.model.saveToString(), q, dq, fid)
    assert abs(got["translation"][0] - nominal["translation"][0]) > 1e-3


def test_signal_terms_match_python():
    spec = {"kind": "sinusoid", "offset": [0.1, 0.2], "amplitude": [0.5, 2.0], "omega": 3.0}
    sig = signal_from_spec(spec, 2)
    compiled = core_signal(core, sig, 2)
    for t in (0.0, 0.37, 5.1):
        for a, b in zip(compiled(t), sig(t), strict=True):
            close(a, b)


@pytest.mark.parametrize("which", ["paper_nominal", "paper_true", "panda_nominal", "panda_true"])
def test_constraint_kernels(which, paper, panda):
    """φ, A, ∂φ/∂t (residual), Ȧ, drift (evaluate), J, v, J̇, v̇ (state) at random states."""
    if which.startswith("paper"):
        c = paper.constraint.nominal if which.endswith("nominal") else paper.constraint.true
    else:
        c = panda[1].nominal if which.endswith("nominal") else panda[1].true
    cc = core_constraint(core, c)
    rng = np.random.default_rng(2)
    for t in (0.0, 0.31, 2.7):
        q, dq = near_manifold(c, rng, t)
        phi, A, phi_t = cc.residual(q, t)
        ref = c.residual(q, t)
        for a, b in zip((phi, A, phi_t), ref, strict=True):
            close(a, b)
        got = cc.state(q, dq, t)
        st = c.state(q, dq, t)
        close(got["phi"], st.phi)
        close(got["A"], st.A)
        close(got["A_dot"], st.values.A_dot)
        close(got["drift"], st.values.drift)
        close(got["J"], st.J)
        close(got["v"], st.v)
        close(got["J_dot"], st.J_dot)
        close(got["v_dot"], st.v_dot)


@pytest.mark.parametrize("which", ["paper", "panda"])
def test_psi_newton(which, paper, panda):
    """ψ by Newton from a measured q (psi_from_state): q_m and the evaluations at q and q_m."""
    c = paper.constraint.nominal if which == "paper" else panda[1].nominal
    cc = core_constraint(core, c)
    rng = np.random.default_rng(3)
    for t in (0.0, 1.3):
        q, _ = near_manifold(c, rng, t)
        q_m, at_q, at_q_m = cc.psi_from_state(q, t)
        ref_q_m, ref_at_q, ref_at_q_m = c.psi_from_state(q, t)
        close(q_m, ref_q_m)
        assert abs(c.residual(q_m, t)[0]).max() <= c.newton_tol
        for key, k in (("phi", 0), ("A", 1), ("phi_t", 2)):
            close(at_q[key], ref_at_q[k])
            close(at_q_m[key], ref_at_q_m[k])


def test_psi_failure_is_a_projection_error(paper):
    """Out of reach: the same exception kind on both sides."""
    c = paper.constraint.nominal
    cc = core_constraint(core, c)
    q = np.array([0.0, 0.0])  # the arm stretched along x: ‖p‖ = 2 > the wall's reach? no root
    q = np.array([np.pi, 0.0])  # pointing away from the wall x = 1: no q2 reaches it
    with pytest.raises(Exception) as py_err:
        c.psi_from_state(q, 0.0)
    with pytest.raises(core.CoreError) as core_err:
        cc.psi_from_state(q, 0.0)
    assert core_err.value.args[0] == type(py_err.value).__name__


def test_law_kernels(paper):
    """τ (9), the logged signals and ẋ_c = [Proj(θ̂, ρ); ė_f] at random states."""
    ctrl = paper.controller
    law = core_law(core, ctrl)
    c = ctrl.constraint
    rng = np.random.default_rng(4)
    x0 = ctrl.initial_state()
    for t in (0.0, 0.42, 3.3):
        q, dq = near_manifold(c, rng, t)
        x = x0 + np.concatenate([0.5 * rng.standard_normal(ctrl.r), rng.standard_normal(ctrl.m)])
        x[3] = 8.0  # θ̂4 beyond M4: the projection (11) is active there
        lam = np.array([5.0 + rng.standard_normal()])
        got = law.compute(t, q, dq, x)
        out = ctrl.compute(t, q, dq, x)
        close(got["tau"], out.tau)
        for name in ("e_m", "s", "q1d", "dq1d", "lam_d", "e_f", "theta_hat", "v_a"):
            close(got[name], out.signals[name])
        close(got["rho"], out.cache["rho"])
        close(law.derivative(t, q, dq, x, lam), ctrl.derivative(out, lam))


@pytest.mark.parametrize("options", [{"jacobian_at": "measured"}, {"projection": "simplified"},
                                     {"y2_norm": "bound", "y2_bound": 3.0}])  # fmt: skip
def test_law_options(options):
    sim = build_simulation(
        "paper_two_link",
        overrides={"simulation.duration": 0.01, **{f"controller.options.{k}": v
                                                   for k, v in options.items()}},
    )  # fmt: skip
    ctrl = sim.controller
    law = core_law(core, ctrl)
    rng = np.random.default_rng(5)
    q, dq = near_manifold(ctrl.constraint, rng, 0.2)
    x = ctrl.initial_state() + 0.3
    close(law.compute(0.2, q, dq, x)["tau"], ctrl.compute(0.2, q, dq, x).tau)
    lam = np.array([4.0])
    close(law.derivative(0.2, q, dq, x, lam), ctrl.derivative(ctrl.compute(0.2, q, dq, x), lam))


@pytest.mark.parametrize("example", ["paper_two_link", "panda_plane"])
@pytest.mark.parametrize(
    "overrides",
    [
        {"controller.options.evaluate_at": "nominal_manifold"},
        {"controller.options.evaluate_at": "nominal_manifold",
         "controller.options.jacobian_at": "measured"},
        {"controller.force_extension": "integral"},
        {"controller.force_extension": "integral", "controller.gains.integral_limit": 0.5},
        {"controller.force_extension": "composite"},
        {"controller.force_extension": "composite", "controller.kind": "no_adaptation"},
        {"controller.force_extension": "normal_adaptive"},
        {"controller.force_extension": "normal_adaptive", "controller.kind": "no_robust"},
        {"controller.kind": "computed_torque"},
        {"controller.kind": "computed_torque",
         "controller.options.evaluate_at": "nominal_manifold"},
        {"controller.kind": "computed_torque", "controller.options.jacobian_at": "measured"},
        {"controller.kind": "computed_torque", "controller.options.jacobian_at": "measured",
         "controller.options.evaluate_at": "nominal_manifold"},
    ],
)  # fmt: skip
def test_law_option_and_extension_kernels(example, overrides):
    """evaluate_at = "nominal_manifold", the force extensions and the computed-torque law (its
    four evaluation points): τ, signals, ρ, ẋ_c (with the projections of θ̂, θ̂_n and the
    integral's anti-windup active)."""
    sim = build_simulation(example, overrides={"simulation.duration": 0.01, **overrides})
    ctrl = sim.controller
    law = core_law(core, ctrl)
    assert law.state_size == ctrl.state_size
    c, r, m = ctrl.constraint, ctrl.r, ctrl.m
    rng = np.random.default_rng(14)
    for t in (0.0, 0.61, 2.7):
        q, dq = near_manifold(c, rng, t, spread=0.05 if ctrl.n == 2 else 0.02)
        x = ctrl.initial_state() + 0.3 * rng.standard_normal(ctrl.state_size)
        if ctrl.kind != "computed_torque":
            x[0] = 1.01 * ctrl.projection.M[0]  # beyond M_0: (11) active for ρ_0 > 0
        if getattr(ctrl, "force_integral", None) is not None:
            x[r + m] = 1.05 * ctrl.force_integral.limit  # η beyond L: the anti-windup acts
        if getattr(ctrl, "normal_adaptation", None) is not None:
            x[r + m] = -1.01 * ctrl.projection.M[0]
        lam = 5.0 + 10.0 * rng.standard_normal(m)
        got = law.compute(t, q, dq, x)
        out = ctrl.compute(t, q, dq, x)
        close(got["tau"], out.tau)
        for name, value in out.signals.items():
            close(got[name], value)
        if out.cache.get("rho") is not None:
            close(got["rho"], out.cache["rho"])
        if "Y_n" in out.cache:
            close(got["Y_n"], out.cache["Y_n"])
        close(law.derivative(t, q, dq, x, lam), ctrl.derivative(out, lam))


def test_standard_and_base_regressors(panda):
    """Pinocchio's two-call regressor with friction columns, and its base columns."""
    from holoforce.robot.parameters import BaseParameterization, StandardParameterization

    robot, uc = panda
    standard = StandardParameterization(robot, friction="joint")
    base = BaseParameterization(standard)
    rng = np.random.default_rng(8)
    for param, columns in ((standard, []), (base, [int(i) for i in base.independent])):
        law = core.Law(core_constraint(core, uc.nominal), robot.model.saveToString())
        law.set_standard(robot.model.saveToString(), "joint", False, columns)
        for _ in range(3):
            q, dq, u, du = (rng.standard_normal(7) for _ in range(4))
            close(law.regressor(q, dq, u, du), param.regressor(q, dq, u, du))


def test_stick_slip_plant():
    """The Panda example's plant with stuck joints (Karnopp rows in the KKT system)."""
    sim = build_simulation("panda_plane", overrides={"simulation.duration": 0.01})
    plant = sim.plant
    p = core_plant(core, plant)
    rng = np.random.default_rng(9)
    for t in (0.0, 0.5):
        q, _ = near_manifold(plant.constraint, rng, t, spread=0.02)
        dq = 0.005 * rng.standard_normal(plant.n)  # inside the band |q̇| < 0.01
        dq[:3] = rng.standard_normal(3)
        assert plant.friction.sticking(dq).size
        tau = rng.standard_normal(plant.n)
        ddq, lam, _ = p.solve(t, q, dq, tau)
        sol = plant.solve(t, q, dq, tau)
        close(ddq, sol.ddq)
        close(lam, sol.lam)


def test_plant_kernels(paper):
    """q̈, λ, φ of the KKT solve, the external forces and the projection onto φ_true = 0."""
    plant = paper.plant
    p = core_plant(core, plant)
    rng = np.random.default_rng(6)
    for t in (0.0, 0.77, 4.0):
        q, dq = near_manifold(plant.constraint, rng, t)
        tau = 5.0 * rng.standard_normal(plant.n)
        ddq, lam, phi = p.solve(t, q, dq, tau)
        sol = plant.solve(t, q, dq, tau)
        close(ddq, sol.ddq)
        close(lam, sol.lam)
        close(phi, sol.phi)
        close(p.external_forces(q, dq, t), sol.external)
        q_p, dq_p = p.project(q, dq, t)
        ref_q, ref_dq = plant.project(q, dq, t)
        close(q_p, ref_q)
        close(dq_p, ref_dq)
