"""The compiled core's kernels (cpp/) against the Python reference at random states.

Each kernel is called on both sides at the same state: M, g, C q̇ + g, frame placements and
Jacobians of the serialised model; φ, A, ∂φ/∂t, Ȧ, drift, J, v, J̇, v̇ and ψ of the plane kind;
the law's τ, signals and ẋ_c; the plant's q̈, λ, external forces and projection. The figure
held is 1e-12 relative to each quantity's size (round-off of a different summation order).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from holoforce.compiled import core_module, core_signal, core_struct
from holoforce.constraints import load_constraint
from holoforce.constraints.compiled import core_constraint
from holoforce.control.compiled import LAW_PARTS, core_law, law_record, regressor_record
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


def check_state(got: dict, st) -> None:
    """The core's constrained state against Constraint.state's: A, Ȧ, drift, J, v, J̇, v̇."""
    close(got["A"], st.A)
    close(got["A_dot"], st.values.A_dot)
    close(got["drift"], st.values.drift)
    close(got["J"], st.J)
    close(got["v"], st.v)
    close(got["J_dot"], st.J_dot)
    close(got["v_dot"], st.v_dot)


def check_plant(p, plant, t, q, dq, tau) -> None:
    """The core's plant against the Python one at (t, q, q̇, τ): the KKT solve's q̈, λ, φ, the
    external forces, and the projection onto φ_true = 0."""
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


@pytest.mark.parametrize("one_pass", [False, True])
@pytest.mark.parametrize("armature", [False, True])
def test_model_probe_matches_pinocchio(panda, one_pass, armature):
    """M, g, C q̇ + g, a frame's placement, J and J̇ of the model passed as a string: from the
    separate algorithms, and (``one_pass``) from the plant's one pass over the joints
    (Kinematics::configure_dynamics), with and without rotor armature on the diagonal of M."""
    robot, _ = panda
    rng = np.random.default_rng(1)
    model = robot.model.copy()
    if armature:
        model.armature = rng.uniform(0.1, 0.5, model.nv)
    data = model.createData()
    fid = robot.frame_id("panda_hand")
    text = model.saveToString()
    for _ in range(5):
        q = pin.randomConfiguration(model)
        dq = rng.standard_normal(model.nv)
        got = core.probe(text, q, dq, fid, one_pass=one_pass)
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
        check_state(got, st)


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


@pytest.mark.parametrize("which", ["paper", "panda"])
def test_psi_newton_counts_its_evaluations(which, paper, panda):
    """newton_evaluations counts ψ's φ evaluations (the C++ floor lists a step's by it) as
    Python's psi_from_state counts them (last_psi_evaluations): Newton's, and one more at q_m
    when Newton's last step was certified without one (the states cover both cases)."""
    c = paper.constraint.nominal if which == "paper" else panda[1].nominal
    cc = core_constraint(core, c)
    rng = np.random.default_rng(5)
    certified = []
    for t in (0.0, 0.4, 1.3):
        for spread in (1e-3, 0.05):
            q, _ = near_manifold(c, rng, t, spread)
            before = cc.newton_evaluations
            cc.psi_from_state(q, t)
            c.psi_from_state(q, t)
            assert cc.newton_evaluations - before == c.last_psi_evaluations >= 1
            certified.append(c._newton(q.copy(), t, c.partition.q2, "psi", q)[1] is None)
    assert any(certified)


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


def test_names_are_converted_once(paper):
    """The enumerated fields (the controller kind, the projection, the force extension, the
    integrator, ...) are stored as the core's enums: each valid name reads back the same, an
    unknown one is a ValueError naming the valid ones (not another kind's branch)."""
    from holoforce.control.compiled import law_record

    record = law_record(paper.controller)
    for cls, values, field, names in (
        (core.LawOptions, record["options"], "projection", ("pomet_praly", "simplified", "none")),
        (core.LawOptions, record["options"], "force_extension",
         ("none", "integral", "composite", "normal_adaptive")),
        (core.RunOptions, dataclasses.asdict(paper.options), "integrator",
         ("rk4", "rk2", "semi_implicit_euler")),
    ):  # fmt: skip
        assert cls.choices()[field] == list(names)
        for name in names:
            assert getattr(cls.from_dict({**values, field: name}), field) == name
        with pytest.raises(ValueError, match=f"unknown .*'plane_x'.*'{names[-1]}'"):
            cls.from_dict({**values, field: "plane_x"})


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
        {"controller.options.regressor": "explicit"},
        {"controller.options.regressor": "explicit", "controller.force_extension": "composite"},
        {"controller.options.regressor": "explicit",
         "controller.force_extension": "normal_adaptive"},
        {"controller.options.y2_norm": "bound", "controller.options.y2_bound": 3.0},
        {"controller.kind": "no_adaptation"},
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

    robot, _ = panda
    standard = StandardParameterization(robot, friction="joint")
    base = BaseParameterization(standard)
    rng = np.random.default_rng(8)
    for param, columns in ((standard, []), (base, [int(i) for i in base.independent])):
        regressor = standard_regressor(robot, "joint", 0.0, columns)
        for _ in range(3):
            q, dq, u, du = (rng.standard_normal(7) for _ in range(4))
            close(regressor(q, dq, u, du), param.regressor(q, dq, u, du))


@pytest.mark.parametrize(
    ("friction", "armature", "band"),
    [("joint", False, 0.0), ("joint", True, 1e-3), ("shared", True, 0.05), ("none", False, 0.0)],
)
def test_recursive_regressor_products(panda, friction, armature, band):
    """The core's recursion (cpp/regressor_products.cpp) against the Python one and the
    explicit Y: Y θ and Yᵀ W (0, 1 and 2 columns), standard and base columns."""
    from holoforce.robot.parameters import BaseParameterization, StandardParameterization
    from holoforce.robot.regressor_product import RegressorProducts

    robot, _ = panda
    standard = StandardParameterization(robot, friction=friction, armature=armature,
                                        coulomb_band=band)  # fmt: skip
    base = BaseParameterization(standard)
    rng = np.random.default_rng(21)
    for param, columns in ((standard, []), (base, [int(i) for i in base.independent])):
        regressor = core.Regressor(core.StandardRegressorParams.from_dict(
            {"friction": friction, "armature": armature, "coulomb_band": band,
             "columns": columns}), robot.model.saveToString())  # fmt: skip
        assert regressor.recursive
        python = RegressorProducts(param)
        for k in (0, 1, 2):
            q, dq, u, du = param.sample_state(rng)
            dq[0] = 4e-4  # inside the Coulomb band
            theta, W = rng.normal(size=param.size), rng.normal(size=(7, k))
            y, yt_w = regressor.products(q, dq, u, du, theta, W)
            ref_y, ref_w = python(q, dq, u, du, theta, W)
            close(y, ref_y)
            close(yt_w.reshape(ref_w.shape), ref_w)
            Y = param.regressor(q, dq, u, du)
            close(y, Y @ theta)
            close(yt_w.reshape(ref_w.shape), Y.T @ W)


def test_a_joint_the_recursion_does_not_take_forms_y():
    """A spherical joint: the core's regressor has no recursion (the law forms Y), and asking
    for its products says so."""
    model = pin.Model()
    ball = model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    model.appendBodyToJoint(ball, pin.Inertia.Random(), pin.SE3.Identity())
    hinge = model.addJoint(ball, pin.JointModelRY(), pin.SE3.Random(), "hinge")
    model.appendBodyToJoint(hinge, pin.Inertia.Random(), pin.SE3.Identity())
    params = core.StandardRegressorParams.from_dict(
        {"friction": "none", "armature": False, "coulomb_band": 0.0, "columns": []}
    )
    regressor = core.Regressor(params, model.saveToString())
    assert not regressor.recursive
    z = np.zeros(model.nv)
    with pytest.raises(ValueError, match="no recursive products"):
        regressor.products(pin.neutral(model), z, z, z, np.zeros(20), np.zeros((model.nv, 1)))


def standard_regressor(robot, friction: str, band: float, columns: list[int]):
    """The core's Pinocchio regressor of ``robot`` (its StandardRegressorParams' fields)."""
    params = core.StandardRegressorParams.from_dict(
        {"friction": friction, "armature": False, "coulomb_band": band, "columns": columns}
    )
    return core.Regressor(params, robot.model.saveToString())


#: Joint velocities for the Coulomb columns: exactly 0 (both signs), round-off (a joint at
#: rest), inside the band ε = 1e-3, at its edge and outside.
BAND_VELOCITIES = [0.0, -0.0, 1e-20, -1e-20, 4e-4, -9e-4, 1e-3, -1e-3, 3e-3, -1.2, 2.5]


@pytest.mark.parametrize("band", [0.0, 1e-3])
@pytest.mark.parametrize("friction", ["joint", "shared"])
def test_coulomb_band_regressors(panda, band, friction):
    """sign(q̇ᵢ) (ε = 0) and sat(q̇ᵢ/ε) (ε > 0) in the standard, base and paper regressors:
    the Coulomb columns to the bit, the whole Y to round-off."""
    from holoforce.models import PaperTwoLinkParameterization
    from holoforce.robot.parameters import BaseParameterization, StandardParameterization

    robot, _ = panda
    standard = StandardParameterization(robot, friction=friction, coulomb_band=band)
    base = BaseParameterization(standard)
    rng = np.random.default_rng(18)
    fc = [i for i, name in enumerate(standard.names) if name.endswith("fc")]
    for param, columns in ((standard, []), (base, [int(i) for i in base.independent])):
        regressor = standard_regressor(robot, friction, band, columns)
        coulomb = [columns.index(i) for i in fc] if columns else fc
        for k in range(3):
            q, dq, u, du = (rng.standard_normal(7) for _ in range(4))
            dq[:] = BAND_VELOCITIES[2 * k : 2 * k + 7]
            got, ref = regressor(q, dq, u, du), param.regressor(q, dq, u, du)
            close(got, ref)
            np.testing.assert_array_equal(got[:, coulomb], ref[:, coulomb])
    paper = PaperTwoLinkParameterization(kappa=0.8, coulomb_band=band)
    paper_regressor = core.Regressor(core.PaperRegressorParams.from_dict(
        {"kappa": paper.kappa, "g": paper.g, "coulomb_band": band}), None)  # fmt: skip
    for k in range(0, len(BAND_VELOCITIES) - 1):
        q, u, du = (rng.standard_normal(2) for _ in range(3))
        dq = np.array(BAND_VELOCITIES[k : k + 2])
        got, ref = paper_regressor(q, dq, u, du), paper.regressor(q, dq, u, du)
        close(got, ref)
        np.testing.assert_array_equal(got[:, 5], ref[:, 5])


def test_the_examples_law_carries_its_coulomb_band():
    sim = build_simulation("ur5_sphere", overrides={"simulation.duration": 0.01})
    ctrl = sim.controller
    assert ctrl.parameterization.standard.coulomb_band == 1e-3  # examples/ur5_sphere.toml
    law = core_law(core, ctrl)
    assert law.regressor_params.coulomb_band == 1e-3
    q, dq, u, du = (np.full(6, 1e-20), np.full(6, -1e-20), np.ones(6), np.ones(6))
    close(law.regressor(q, dq, u, du), ctrl.parameterization.regressor(q, dq, u, du))


@pytest.mark.parametrize("name", ["panda_plane", "ur5_sphere"])
def test_surface_coulomb_band(name):
    """Plant::tangential_torque with the boundary layer ϑ3 w / max(‖w‖, ε) (ε = 1e-3 m/s, the
    examples') and without it (ε = 0): ‖w‖ deep inside the band, inside, at its edge, outside;
    a constant normal (the plane) and N = A J_p⁺ (the sphere). The external forces and the
    KKT solve to round-off; inside the band the two laws differ, outside they are one."""
    sim = build_simulation(name, overrides={"simulation.duration": 0.01})
    plant = sim.plant
    tf = plant.tangential_friction
    assert tf.coulomb_band == 1e-3  # examples/<name>.toml
    assert core_plant(core, plant).tangential_friction.coulomb_band == 1e-3
    rng = np.random.default_rng(23)
    for t in (0.0, 0.4):
        for size in (1e-7, 4e-4, 1e-3, 2.5e-3, 0.3):  # ‖w‖ (m/s)
            q, dq = near_manifold(plant.constraint, rng, t, spread=0.02)
            A = plant.constraint.jacobian(q, t)
            w, _ = tf.sliding_velocity(Configuration(plant.robot, q, dq), A)
            dq *= size / np.linalg.norm(w)  # w is linear in q̇
            config = Configuration(plant.robot, q, dq)
            tau = rng.standard_normal(plant.n)
            torques = {}
            for band in (1e-3, 0.0):
                tf.coulomb_band = band
                p = core_plant(core, plant)
                assert p.tangential_friction.coulomb_band == band
                torques[band] = tf.torque(config, A)
                close(p.external_forces(q, dq, t), plant.external_forces(config, A, t))
                check_plant(p, plant, t, q, dq, tau)
            tf.coulomb_band = 1e-3
            if size != 1e-3:  # at the edge, round-off in ‖w‖ decides which law is taken
                same = np.array_equal(torques[1e-3], torques[0.0])
                assert same == (size > 1e-3), size  # the band acts inside it only


@pytest.mark.parametrize("name", ["panda_plane", "panda_slot_line"])
def test_stick_slip_plant(name):
    """The Panda examples' plants (m = 1, 2) with stuck joints (stiction.solve_sticking: the
    stuck joints eliminated): a few, six, all seven in the band; held (τ ~ 1) and slipping
    (τ ~ 30); the free joint 7 that does not move the tool point, and no free joint, release."""
    sim = build_simulation(name, overrides={"simulation.duration": 0.01})
    plant = sim.plant
    p = core_plant(core, plant)
    rng = np.random.default_rng(9)
    two_alpha = 2.0 * plant.stiction_alpha
    for t in (0.0, 0.5):
        for moving in ([0, 1, 2], [0], [6], [], [3, 4]):  # the joints outside the band
            q, _ = near_manifold(plant.constraint, rng, t, spread=0.02)
            dq = rng.uniform(-0.009, 0.009, plant.n)  # inside the band |q̇| < 0.01
            dq[moving] = rng.choice([-1.0, 1.0], len(moving)) * rng.uniform(0.2, 1.5, len(moving))
            assert plant.friction.sticking(dq).size == plant.n - len(moving)
            for size in (1.0, 30.0):
                tau = size * rng.standard_normal(plant.n)
                check_plant(p, plant, t, q, dq, tau)
                if len(moving) <= 1 and moving != [0]:  # fewer free joints than normals
                    held = plant.solve(t, q, dq, tau).ddq == -two_alpha * dq
                    assert np.count_nonzero(~held) > len(moving)  # released


def test_plant_kernels(paper):
    """q̈, λ, φ of the KKT solve, the external forces and the projection onto φ_true = 0."""
    plant = paper.plant
    p = core_plant(core, plant)
    rng = np.random.default_rng(6)
    for t in (0.0, 0.77, 4.0):
        q, dq = near_manifold(plant.constraint, rng, t)
        tau = 5.0 * rng.standard_normal(plant.n)
        check_plant(p, plant, t, q, dq, tau)


def at_residual(plant, rng, t: float, phi: np.ndarray):
    """A state whose φ_true is φ (to O(‖φ‖²)): a projected state near the manifold, then
    q + A⁺(φ − φ(q))."""
    c = plant.constraint
    q, dq = plant.project(*near_manifold(c, rng, t, spread=0.02), t)
    A = c.jacobian(q, t)
    return q + A.T @ np.linalg.solve(A @ A.T, phi - np.atleast_1d(c.value(q, t))), dq


@pytest.mark.parametrize("name", ["ur5_sphere", "panda_slot_line"])
def test_projection_of_a_small_residual(name):
    """Plant::project at ‖φ‖∞ ≤ 1e-10 (the one-step case, m = 1 and m = 2): one step always,
    below and above projection_tol, and exactly at φ = 0."""
    sim = build_simulation(name, overrides={"simulation.duration": 0.01})
    plant = sim.plant
    p = core_plant(core, plant)
    rng = np.random.default_rng(19)
    tol = plant.projection_tol
    for t in (0.0, 0.3):
        for size in (0.0, 0.3 * tol, 0.999 * tol, 1.001 * tol, 5e-11):
            q, dq = at_residual(plant, rng, t, np.full(plant.m, size))
            q_p, dq_p = p.project(q, dq, t)
            ref_q, ref_dq = plant.project(q, dq, t)
            close(q_p, ref_q)
            close(dq_p, ref_dq)
            if size:
                assert np.max(np.abs(ref_q - q)) > 0.0  # moved, also below the tolerance


# --- the line, sphere and point kinds; the other signal kinds -----------------------------------

#: The tool point of the Panda's hand (the examples' contact point) and its ready pose.
TOOL = [0.0, 0.0, 0.1034]
READY = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]


def kind_constraint(kind: str, moving: bool, offset: bool):
    """A line, sphere or point on the Panda through its contact point at the ready pose.

    The motions exercise every signal kind the core evaluates: a sinusoid (line), a sum of a
    sinusoid and a polynomial (sphere), a spline (point)."""
    from holoforce.constraints import LineConstraint, PointConstraint, SphereConstraint
    from holoforce.signals import Polynomial, Sinusoid, Spline

    robot = Robot.load("panda")
    local = TOOL if offset else None
    probe = LineConstraint(
        robot,
        "panda_hand",
        [0, 0, 0],
        [1, 0, 0],
        local_point=local,
        partition=["panda_joint2", "panda_joint4"],
        reference_q=READY,
    )
    p0 = probe.contact_point(np.array(READY))
    common = {"local_point": local, "reference_q": READY}
    if kind == "line":
        motion = Sinusoid([0.0, 0.01, 0.0], [0.02, 0.01, 0.03], [1.5, 2.0, 0.7]) if moving else None
        return LineConstraint(
            robot,
            "panda_hand",
            p0,
            [0.0, 0.966, 0.259],
            motion=motion,
            partition=["panda_joint2", "panda_joint4"],
            **common,
        )
    if kind == "sphere":
        motion = (Sinusoid(0.0, [0.01, 0.02, 0.015], [1.0, 0.5, 2.0])
                  + Polynomial([[0.0, 0.0, 0.0], [0.01, -0.02, 0.005], [0.0, 0.003, -0.002]])
                  ) if moving else None  # fmt: skip
        return SphereConstraint(
            robot,
            "panda_hand",
            p0 - np.array([0.0, 0.0, 0.25]),
            0.25,
            motion=motion,
            partition=["panda_joint4"],
            **common,
        )
    motion = Spline([0.0, 1.0, 2.5, 4.0], [[0, 0, 0], [0.01, 0.0, -0.01], [0.02, 0.01, 0.0],
                                           [0.0, 0.02, 0.01]]) if moving else None  # fmt: skip
    return PointConstraint(
        robot,
        "panda_hand",
        p0,
        motion=motion,
        partition=["panda_joint1", "panda_joint2", "panda_joint6"],
        **common,
    )


def true_of(c):
    """The "true" constraint of a kind: shifted (a line also tilted), a moving one's motion
    added to."""
    from holoforce.signals import Sinusoid

    extra = None if c.motion is None else Sinusoid(0.0, [0.003, 0.0, 0.002], 1.1)
    if c.kind == "line":
        return c.perturbed(offset=[0.0, 0.0, 0.005], tilt=np.radians(1.0), axis=[1, 0, 0],
                           motion=extra)  # fmt: skip
    if c.kind == "sphere":
        return c.perturbed(offset=[0.005, 0.0, -0.005], radius=0.005, motion=extra)
    return c.perturbed(offset=[0.002, -0.003, 0.001], motion=extra)


KIND_CASES = [(kind, moving, offset, true) for kind in ("line", "sphere", "point")
              for moving in (False, True) for offset in (False, True)
              for true in (False, True)]  # fmt: skip


def case_id(case) -> str:
    kind, moving, offset, true = case
    return "-".join((kind, "moving" if moving else "static", "offset" if offset else "origin",
                     "true" if true else "nominal"))  # fmt: skip


@pytest.mark.parametrize("case", KIND_CASES, ids=case_id)
def test_kind_kernels(case):
    """φ, A, ∂φ/∂t, Ȧ, drift, J, v, J̇, v̇ and ψ of each kind at random states."""
    kind, moving, offset, true = case
    c = kind_constraint(kind, moving, offset)
    if true:
        c = true_of(c)
    assert c.has_offset is offset and (c.motion is not None) is moving
    cc = core_constraint(core, c)
    rng = np.random.default_rng(10)
    for t in (0.0, 0.31, 2.7):
        q, dq = near_manifold(c, rng, t, spread=0.03)
        for a, b in zip(cc.residual(q, t), c.residual(q, t), strict=True):
            close(a, b)
        got, st = cc.state(q, dq, t), c.state(q, dq, t)
        close(got["phi"], st.phi)
        close(got["phi_t"], st.values.phi_t)
        check_state(got, st)
        q_m, at_q, at_q_m = cc.psi_from_state(q, t)
        ref_q_m, ref_at_q, ref_at_q_m = c.psi_from_state(q, t)
        close(q_m, ref_q_m)
        for key, k in (("phi", 0), ("A", 1), ("phi_t", 2)):
            close(at_q[key], ref_at_q[k])
            close(at_q_m[key], ref_at_q_m[k])


def test_sphere_centre_is_the_same_error():
    """The contact point at the sphere's centre: ConstraintError with the same message."""
    c = kind_constraint("sphere", False, False)
    q = np.array(READY)
    from holoforce.constraints import SphereConstraint

    at_centre = SphereConstraint(c.robot, "panda_hand", c.contact_point(q), 0.25,
                                 partition=["panda_joint4"], reference_q=READY)  # fmt: skip
    with pytest.raises(Exception) as py_err:
        at_centre.residual(q, 0.0)
    with pytest.raises(core.CoreError) as core_err:
        core_constraint(core, at_centre).residual(q, 0.0)
    assert core_err.value.args == (type(py_err.value).__name__, str(py_err.value))


@pytest.mark.parametrize(
    "spec",
    [
        {"kind": "polynomial", "coefficients": [[0.1, -0.2], [0.5, 0.3], [-0.25, 0.0],
                                                [0.05, 0.01]]},
        {"kind": "polynomial", "coefficients": [0.3]},  # degree 0: no derivative terms
        {"kind": "spline", "times": [0.0, 0.7, 1.5, 3.0], "values": [[0, 1], [0.2, 0.5],
                                                                      [0.1, 0.9], [0.4, 0.0]]},
    ],
)  # fmt: skip
def test_polynomial_and_spline_signals(spec):
    """x, ẋ, ẍ at times inside, at the breakpoints of and outside (extrapolated) the span."""
    from holoforce.signals import Sinusoid

    sig = signal_from_spec(spec)
    for s in (sig, sig + Sinusoid(np.full(sig.size, 0.1), 0.2, 1.3)):
        compiled = core_signal(core, s, s.size)
        for t in (-0.5, 0.0, 0.35, 0.7, 1.5, 2.2, 3.0, 4.1):
            for a, b in zip(compiled(t), s(t), strict=True):
                close(a, b)


@pytest.fixture(scope="module")
def wipe():
    """panda_wipe_plane with a task-space q1d built for 0.05 s (its t_end is 0.09 s)."""
    return build_simulation(
        "panda_wipe_plane",
        overrides={"simulation.duration": 0.05, "simulation.backend": "python"},
    )


def test_task_space_q1d_signal(wipe):
    """The task-space q1d (Horner on its pieces) and its out-of-range TrajectoryError."""
    from holoforce.exceptions import TrajectoryError

    q1d = wipe.controller.q1d
    pieces = q1d.cubic_pieces()
    assert pieces.end == q1d.t_end
    compiled = core_signal(core, q1d, q1d.size)
    for t in np.concatenate([np.linspace(0.0, q1d.t_end, 23), q1d.times]):
        for a, b in zip(compiled(float(t)), q1d(float(t)), strict=True):
            close(a, b)
    for t in (-1e-3, q1d.t_end + 1e-6):
        with pytest.raises(TrajectoryError) as py_err:
            q1d(t)
        with pytest.raises(core.CoreError) as core_err:
            compiled(t)
        assert core_err.value.args == ("TrajectoryError", str(py_err.value))
        assert str(py_err.value) == pieces.out_of_range(t)


@pytest.mark.parametrize("name", ["panda_slot_line", "ur5_sphere", "panda_wipe_plane"])
def test_example_law_and_plant_kernels(name):
    """The law (task-space q1d; m = 2 for the line) and the plant (surface friction with the
    normals N = A J_p⁺ of a line or sphere, stick–slip) of each task-space example."""
    sim = build_simulation(name, overrides={"simulation.duration": 0.05})
    ctrl, plant = sim.controller, sim.plant
    law, p = core_law(core, ctrl), core_plant(core, plant)
    rng = np.random.default_rng(11)
    x0 = ctrl.initial_state()
    for t in (0.0, 0.02, 0.05):
        q, dq = near_manifold(plant.constraint, rng, t, spread=0.02)
        x = x0 + np.concatenate([0.1 * rng.standard_normal(ctrl.r), rng.standard_normal(ctrl.m)])
        got, out = law.compute(t, q, dq, x), ctrl.compute(t, q, dq, x)
        close(got["tau"], out.tau)
        for key in ("e_m", "s", "q1d", "dq1d", "lam_d", "e_f", "theta_hat", "v_a"):
            close(got[key], out.signals[key])
        lam = rng.standard_normal(ctrl.m)
        close(law.derivative(t, q, dq, x, lam), ctrl.derivative(out, lam))
        tau = 5.0 * rng.standard_normal(plant.n)
        check_plant(p, plant, t, q, dq, tau)


@pytest.mark.parametrize(
    ("overrides", "shared"),
    [
        ({}, True),  # the default: Y at the measured q (its placements from ψ*'s first φ)
        ({"controller.options.jacobian_at": "measured"}, False),  # no ψ*: the recursion's own
        ({"controller.options.regressor": "explicit"}, False),  # Y formed: no recursion
    ],
)
def test_kinematics_once_per_state(overrides, shared):
    """The recursion reads the joint placements that ψ*'s first evaluation (at the measured q)
    computed on the regressor's model, when it runs at that q: the same τ, signals and ẋ_c as
    Python either way."""
    sim = build_simulation("panda_plane", overrides={"simulation.duration": 0.01, **overrides})
    ctrl = sim.controller
    law = core_law(core, ctrl)
    assert law.share_placements is shared
    rng = np.random.default_rng(21)
    for t in (0.0, 0.37):
        q, dq = near_manifold(ctrl.constraint, rng, t, spread=0.02)
        x = ctrl.initial_state() + 0.1 * rng.standard_normal(ctrl.state_size)
        got, out = law.compute(t, q, dq, x), ctrl.compute(t, q, dq, x)
        close(got["tau"], out.tau)
        close(got["rho"], out.cache["rho"])
        lam = np.array([3.0])
        close(law.derivative(t, q, dq, x, lam), ctrl.derivative(out, lam))


def test_a_regressor_on_another_model_does_not_share_its_placements():
    """A standard regressor built on another model than the constraint's (here the heavier
    plant's) computes its own kinematics: the constraint's placements are not its own."""
    sim = build_simulation("panda_plane", overrides={"simulation.duration": 0.01})
    ctrl = sim.controller
    record = law_record(ctrl)
    parts = {part: core_struct(getattr(core, cls), record[part])
             for part, (cls, _) in LAW_PARTS.items()}  # fmt: skip
    cls, values, _ = regressor_record(core, ctrl.parameterization)
    other = core.Regressor(core_struct(getattr(core, cls), values),
                           sim.plant.robot.model.saveToString())  # fmt: skip
    law = core.Law(core_constraint(core, ctrl.constraint),
                   ctrl.constraint.robot.model.saveToString(), parts["controller"],
                   parts["gains"], parts["options"], other, core_signal(core, ctrl.q1d, ctrl.n1),
                   core_signal(core, ctrl.lambda_d, ctrl.m), None)  # fmt: skip
    assert other.recursive and law.share_placements is False
    assert core_law(core, ctrl).share_placements is True
