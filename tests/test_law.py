"""The paper's law (holoforce.control.law): transcription, identities, options, bad input,
and closed-loop runs on a minimal exact plant (tests/control_plant.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from control_plant import (
    PANDA_Q0,
    KKTPlant,
    panda_line,
    panda_plane,
    panda_robot,
    paper_robot,
    paper_wall,
    simulate,
)

from holoforce.control import (
    Gains,
    Measurement,
    RobustAdaptiveController,
    make_controller,
    reduced_inertia,
)
from holoforce.exceptions import (
    ControlError,
    DimensionError,
    GainError,
    NonFiniteError,
    TrajectoryError,
)
from holoforce.models.paper_two_link import PaperTwoLinkParameterization, paper_theta
from holoforce.robot.parameters import CustomParameterization, StandardParameterization
from holoforce.signals import Sinusoid

G = 9.81


def paper_refs():
    return Sinusoid(math.pi / 4, 0.5, 1.0), Sinusoid(5.0, 1.0, 1.0)


@pytest.fixture(scope="module")
def paper():
    robot = paper_robot()
    return robot, paper_wall(robot), PaperTwoLinkParameterization(kappa=0.8)


# --- a direct transcription of docs/theory.md#controller, docs/example.md#geometry, docs/example.md


def paper_Y(q, dq, u, du, kappa=0.8):
    """Y of docs/example.md#regressor, written out (rows: joints 1, 2)."""
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    c1, c12 = math.cos(q[0]), math.cos(q[0] + q[1])
    k = kappa
    return np.array(
        [
            [
                k * du[0],
                k * (2 * c2 * du[0] + c2 * du[1] - s2 * dq[1] * u[0] - s2 * (dq[0] + dq[1]) * u[1]),
                k * (du[1] + G * c12),
                k * G * c1,
                dq[0],
                np.sign(dq[0]),
            ],
            [
                0.0,
                k * (c2 * du[0] + s2 * dq[0] * u[0]),
                k * (du[0] + du[1] + G * c12),
                0.0,
                dq[1],
                np.sign(dq[1]),
            ],
        ]
    )


def paper_law(t, q, dq, x, gains, delta):
    """τ, θ̂̇ and ė_f (given λ) of (9), (10)-(11), (13), (5) for §4, by hand."""
    th, e_f = x[:6], x[6:]
    q1, dq1 = q[0], dq[0]
    q1d, dq1d, ddq1d = math.pi / 4 + 0.5 * math.sin(t), 0.5 * math.cos(t), -0.5 * math.sin(t)
    lam_d = 5.0 + math.sin(t)
    Lm, K, Pm, kf = 10.0, 20.0, 5.0, 20.0
    e_m = q1d - q1
    de_m = dq1d - dq1
    q_a = Lm * e_m + dq1d
    dq_a = Lm * de_m + ddq1d
    s = q_a - dq1
    a = 1 - math.cos(q1)
    rs = (1 - a * a) ** -0.5
    J = np.array([1.0, -1 - math.sin(q1) * rs])  # J*(q1), docs/example.md#geometry
    dJ2 = -a * rs**3 * math.sin(q1) ** 2 - rs * math.cos(q1)  # ∂J*2/∂q1, docs/example.md#regressor
    Jd = np.array([0.0, dJ2 * dq1])
    u = J * q_a
    du = Jd * q_a + J * dq_a
    Y = paper_Y(q, dq, u, du)
    A = np.array([-math.sin(q1) - math.sin(q1 + q[1]), -math.sin(q1 + q[1])])  # A*(q)
    y2 = float(Y[1] @ Y[1])
    v_a = 2 * Pm * e_m + 0.25 * 5.0 * delta**2 * y2 * s + 5.0 * e_m**2 * s
    tau = Y @ th - A * (lam_d + kf * e_f[0]) + np.array([K * s + v_a, 0.0])
    rho = 0.5 * (Y.T @ (J * s))
    M = np.asarray(gains.M)
    ell = (th**2 - M**2) / (0.25 + 2 * 0.5 * M)
    dth = np.array(
        [rho[i] if ell[i] <= 0 or th[i] * rho[i] <= 0 else (1 - ell[i]) * rho[i] for i in range(6)]
    )
    return tau, dth, lam_d, e_m, s, v_a


def random_states(n, rng, off=0.05):
    """States near the nominal wall: q2 = Ω*(q1) + noise, Ω* = acos(1 − cos q1) − q1
    (docs/example.md#geometry)."""
    out = []
    for _ in range(n):
        q1 = rng.uniform(0.3, 1.2)
        q2 = math.acos(1 - math.cos(q1)) - q1 + rng.uniform(-off, off)
        out.append((rng.uniform(0, 10), np.array([q1, q2]), rng.normal(size=2)))
    return out


@pytest.mark.parametrize("five_reading", ["rho4", "delta"])
def test_paper_torque_and_rates_match_a_transcription(paper, five_reading):
    robot, wall, param = paper
    gains = Gains.paper(five_reading)
    ctl = RobustAdaptiveController(robot, param, wall, *paper_refs(), gains)
    assert ctl.gains.delta == (0.1 if five_reading == "rho4" else 5.0)
    rng = np.random.default_rng(1)
    for t, q, dq in random_states(20, rng):
        # θ̂ near and beyond the bounds, so that every branch of (11) is used
        x = np.concatenate([np.asarray(gains.M) * rng.uniform(-1.15, 1.15, 6), rng.normal(size=1)])
        out = ctl.compute(t, q, dq, x)
        tau, dth, lam_d, e_m, s, v_a = paper_law(t, q, dq, x, ctl.gains, ctl.gains.delta)
        np.testing.assert_allclose(out.tau, tau, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(out.signals["v_a"], [v_a], rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(out.signals["e_m"], [e_m], atol=1e-14)
        np.testing.assert_allclose(out.signals["s"], [s], atol=1e-12)
        lam = rng.normal(5.0, 1.0, 1)
        xdot = ctl.derivative(out, lam)
        np.testing.assert_allclose(xdot[:6], dth, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(xdot[6], (lam_d - lam[0]) - 5.0 * 10.0 * x[6], rtol=1e-12)


def test_signals_have_the_log_names_and_sizes(paper):
    robot, wall, param = paper
    ctl = RobustAdaptiveController(robot, param, wall, *paper_refs(), Gains.paper())
    out = ctl.compute(0.3, np.array([0.6, 0.8]), np.array([0.1, 0.2]), ctl.initial_state())
    sizes = {"e_m": 1, "s": 1, "q1d": 1, "dq1d": 1, "lam_d": 1, "e_f": 1, "theta_hat": 6, "v_a": 1}
    assert {k: len(v) for k, v in out.signals.items()} == sizes
    assert ctl.state_size == 7 and len(ctl.state_labels()) == 7
    np.testing.assert_allclose(ctl.initial_state(), [4, 1, 1, 3, 0, 0, 0])


# --- generic n, m: identities that hold on the nominal constraint ------------------------------


@pytest.fixture(scope="module")
def panda():
    robot = panda_robot()
    return robot, StandardParameterization(robot, friction="joint")


def panda_refs(constraint, amp=0.1):
    n1 = constraint.n - constraint.m
    q1_0 = PANDA_Q0[constraint.partition.q1]
    phases = np.linspace(0.0, 1.5, n1)
    return Sinusoid(q1_0, amp, 1.0, phases), Sinusoid(5.0, 1.0, 1.0 + np.arange(constraint.m))


@pytest.mark.parametrize("kind", [panda_plane, panda_line], ids=["plane_m1", "line_m2"])
def test_generic_law_identities_on_the_panda(panda, kind):
    """On φ* = 0: J*ᵀ(τ − Yθ̂) = K s + v_a, E2ᵀ(τ − Yθ̂) = −A2ᵀ(λd + kf e_f), and Y uses
    u = J* q_a, u̇ = J̇* q_a + J* q̇_a with J̇* from finite differences of ψ*'s J."""
    robot, param = panda
    c = kind(robot)
    q1d, lam_d = panda_refs(c)
    gains = Gains(Lambda_m=np.diag(np.linspace(3, 8, c.n - c.m)), K=15.0, Pm=2.0, km=1.0)
    ctl = RobustAdaptiveController(robot, param, c, q1d, lam_d, gains, {"regressor": "explicit"})
    recursive = RobustAdaptiveController(robot, param, c, q1d, lam_d, gains,
                                         {"regressor": "recursive"})
    rng = np.random.default_rng(2)
    part = c.partition
    for _ in range(5):
        t = rng.uniform(0, 5)
        q1 = PANDA_Q0[part.q1] + rng.uniform(-0.1, 0.1, c.n - c.m)
        q = c.on_manifold(q1, t)
        J0, v0 = c.velocity_map(q1, t)
        dq1 = rng.normal(size=c.n - c.m)
        dq = J0 @ dq1 + v0
        x = np.concatenate([ctl.gains.theta0 * 1.01, rng.normal(size=c.m)])
        out = ctl.compute(t, q, dq, x)
        sig = out.signals
        Y = out.cache["Y"]
        rest = out.tau - Y @ sig["theta_hat"]
        np.testing.assert_allclose(J0.T @ rest, ctl.gains.K @ sig["s"] + sig["v_a"], atol=1e-8)
        A2 = c.state(q, None, t).A2
        np.testing.assert_allclose(
            rest[part.q2], -A2.T @ (sig["lam_d"] + ctl.gains.kf * sig["e_f"]), atol=1e-9
        )
        # Y's arguments, with J̇* by central differences along the motion on φ* = 0
        h = 1e-6
        Jp, _ = c.velocity_map(q1 + h * dq1, t + h)
        Jm, _ = c.velocity_map(q1 - h * dq1, t - h)
        Jdot = (Jp - Jm) / (2 * h)
        q1d_t, dq1d_t, ddq1d_t = q1d(t)
        Lm = ctl.gains.Lambda_m
        e_m, de_m = q1d_t - q1, dq1d_t - dq1
        q_a, dq_a = Lm @ e_m + dq1d_t, Lm @ de_m + ddq1d_t
        Y_ref = param.regressor(q, dq, J0 @ q_a, Jdot @ q_a + J0 @ dq_a)
        np.testing.assert_allclose(Y, Y_ref, rtol=1e-6, atol=1e-6)
        # the update law's ρ = Γ Yᵀ J* s, checked through the projection-free interior
        xdot = ctl.derivative(out, np.zeros(c.m))
        inside = np.abs(sig["theta_hat"]) < ctl.gains.M
        np.testing.assert_allclose(
            xdot[: ctl.r][inside], (0.5 * Y.T @ (J0 @ sig["s"]))[inside], rtol=1e-10, atol=1e-12
        )
        # the recursive products (Y not formed): the same τ, v_a (‖Y2‖) and ẋ_c to round-off
        fast = recursive.compute(t, q, dq, x)
        assert "Y" not in fast.cache
        for got, ref in ((fast.tau, out.tau), (fast.signals["v_a"], sig["v_a"]),
                         (recursive.derivative(fast, np.zeros(c.m)), xdot)):  # fmt: skip
            assert np.abs(got - ref).max() <= 1e-12 * max(1.0, np.abs(ref).max())


#: (controller kind, options, gains' kc) of the recursive-products agreement test.
PRODUCT_CASES = [
    ("paper", {}, None),
    ("paper", {"y2_norm": "bound", "y2_bound": 3.0}, None),
    ("paper", {"force_extension": "composite"}, 4.0),
    ("paper", {"force_extension": "normal_adaptive"}, 4.0),
    ("paper", {"force_extension": "integral"}, None),
    ("no_robust", {}, None),
    ("no_adaptation", {"force_extension": "normal_adaptive"}, 4.0),
]


@pytest.mark.parametrize("base", [False, True], ids=["standard", "base"])
@pytest.mark.parametrize("kind", [panda_plane, panda_line], ids=["plane_m1", "line_m2"])
@pytest.mark.parametrize(("law", "options", "kc"), PRODUCT_CASES)
def test_recursive_products_are_the_explicit_law(panda, kind, base, law, options, kc):
    """options.regressor = "recursive" (Y not formed) against "explicit": τ, every signal,
    the normal regressor and ẋ_c at 1e-12 of their size, for each law kind and extension."""
    from holoforce.robot.parameters import BaseParameterization

    robot, standard = panda
    param = BaseParameterization(standard) if base else standard
    c = kind(robot)
    q1d, lam_d = panda_refs(c)
    gains = Gains(Lambda_m=3.0, K=15.0, Pm=2.0, km=1.0, kc=kc)
    ctls = [
        make_controller(law, robot=robot, parameterization=param, constraint=c, q1d=q1d,
                        lambda_d=lam_d, gains=gains, options={**options, "regressor": form})
        for form in ("explicit", "recursive")
    ]  # fmt: skip
    assert ctls[1]._products is not None and ctls[0]._products is None
    rng = np.random.default_rng(9)
    part = c.partition
    for _ in range(3):
        t = rng.uniform(0, 5)
        q = c.on_manifold(PANDA_Q0[part.q1] + rng.uniform(-0.1, 0.1, c.n - c.m), t)
        q = q + 1e-3 * rng.normal(size=c.n)
        dq = rng.normal(size=c.n)
        x = ctls[0].initial_state() * (1.0 + 0.1 * rng.normal(size=ctls[0].state_size))
        lam = 5.0 + rng.normal(size=c.m)
        ref, got = (ctl.compute(t, q, dq, x) for ctl in ctls)
        pairs = [(got.tau, ref.tau), (ctls[1].derivative(got, lam), ctls[0].derivative(ref, lam))]
        pairs += [(got.signals[k], v) for k, v in ref.signals.items()]
        if "Y_n" in ref.cache:
            pairs.append((got.cache["Y_n"], ref.cache["Y_n"]))
        for a, b in pairs:
            assert np.abs(a - b).max() <= 1e-12 * max(1.0, np.abs(b).max())


def test_a_closed_form_parameterisation_keeps_its_regressor(paper):
    """The paper's six-parameter Y is formed under either option (the recursion takes
    Pinocchio's standard and base parameterisations only)."""
    robot, wall, param = paper
    ctl = RobustAdaptiveController(robot, param, wall, *paper_refs(), Gains.paper(),
                                   options={"regressor": "recursive"})
    assert ctl.options.regressor == "recursive" and ctl._products is None
    out = ctl.compute(0.3, np.array([0.6, 0.85]), np.array([0.2, -0.1]), ctl.initial_state())
    assert out.cache["Y"].shape == (2, 6)


def test_auto_forms_y_in_python(panda):
    """``regressor = "auto"`` (the default) is the explicit form on the Python path, where the
    two regressor calls cost less than the recursion's Pinocchio calls (the compiled core takes
    the recursion: tests/test_core_kernels.py)."""
    robot, standard = panda
    c = panda_plane(robot)
    ctl = make_controller("paper", robot=robot, parameterization=standard, constraint=c,
                          q1d=panda_refs(c)[0], lambda_d=panda_refs(c)[1],
                          gains=Gains(Lambda_m=3.0, K=15.0, Pm=2.0, km=1.0))
    assert ctl.options.regressor == "auto" and ctl._products is None


def test_evaluation_points_agree_on_the_nominal_constraint_and_differ_off_it(paper):
    robot, wall, param = paper
    ctls = [
        RobustAdaptiveController(robot, param, wall, *paper_refs(), Gains.paper(), opts)
        for opts in (
            {},
            {"jacobian_at": "measured"},
            {"evaluate_at": "nominal_manifold"},
            {"evaluate_at": "nominal_manifold", "jacobian_at": "measured"},
        )
    ]
    x = ctls[0].initial_state()
    q1 = np.array([0.7])
    J, v = wall.velocity_map(q1, 0.2)
    q_on = wall.on_manifold(q1, 0.2)
    dq_on = J @ np.array([0.3]) + v
    taus = [c.compute(0.2, q_on, dq_on, x).tau for c in ctls]
    for tau in taus[1:]:
        np.testing.assert_allclose(tau, taus[0], rtol=1e-10, atol=1e-9)
    q_off = q_on + np.array([0.0, 0.05])
    taus = [c.compute(0.2, q_off, dq_on, x).tau for c in ctls]
    assert all(np.linalg.norm(tau - taus[0]) > 1e-3 for tau in taus[1:])


def test_robust_term_options(paper):
    robot, wall, param = paper
    q, dq = np.array([0.6, 0.85]), np.array([0.2, -0.1])
    base = RobustAdaptiveController(robot, param, wall, *paper_refs(), Gains.paper())
    x = base.initial_state()
    out = base.compute(1.0, q, dq, x)
    s, e_m = out.signals["s"][0], out.signals["e_m"][0]
    y2 = float(out.cache["Y"][1] @ out.cache["Y"][1])
    bound = RobustAdaptiveController(
        robot, param, wall, *paper_refs(), Gains.paper(), {"y2_norm": "bound", "y2_bound": 30.0}
    )
    va_b = bound.compute(1.0, q, dq, x).signals["v_a"][0]
    expected = out.signals["v_a"][0] + 0.25 * 5.0 * 0.1**2 * (30.0**2 - y2) * s
    assert va_b == pytest.approx(expected, rel=1e-12)
    norob = make_controller(
        "no_robust",
        robot=robot,
        parameterization=param,
        constraint=wall,
        q1d=paper_refs()[0],
        lambda_d=paper_refs()[1],
        gains=Gains.paper(),
    )
    out_n = norob.compute(1.0, q, dq, x)
    np.testing.assert_allclose(out.tau - out_n.tau, [out.signals["v_a"][0], 0.0], atol=1e-12)
    assert 2 * 5.0 * e_m != 0.0


def test_projection_options_change_only_the_update(paper):
    robot, wall, param = paper
    gains = Gains.paper()
    x = np.concatenate([np.asarray(gains.M) * 1.02, [0.0]])  # every θ̂_i beyond M_i
    q, dq = np.array([0.6, 0.85]), np.array([0.2, -0.1])
    rates = {}
    for proj in ("pomet_praly", "simplified", "none"):
        ctl = RobustAdaptiveController(
            robot, param, wall, *paper_refs(), gains, {"projection": proj}
        )
        out = ctl.compute(1.0, q, dq, x)
        rates[proj] = ctl.derivative(out, np.array([5.0]))[:6]
        rho = out.cache["rho"]
    np.testing.assert_allclose(rates["none"], rho)
    np.testing.assert_array_equal(rates["simplified"], np.zeros(6))
    outward = x[:6] * rho > 0
    assert outward.any() and (~outward).any()
    np.testing.assert_allclose(rates["pomet_praly"][~outward], rho[~outward])
    assert np.all(np.abs(rates["pomet_praly"][outward]) < np.abs(rho[outward]))


def test_lyapunov_function_value(paper):
    robot, wall, param = paper
    ctl = RobustAdaptiveController(robot, param, wall, *paper_refs(), Gains.paper())
    x = np.concatenate([[3.9, 1.0, 1.02, 2.9, 0.1, 0.2], [0.3]])
    out = ctl.compute(0.5, np.array([0.7, 0.75]), np.array([0.1, 0.0]), x)
    theta = paper_theta(0.95)
    Mr = np.array([[2.5]])
    s, e_m = out.signals["s"][0], out.signals["e_m"][0]
    th = theta - x[:6]
    V = 0.5 * 2.5 * s**2 + 5.0 * e_m**2 + 0.5 * 0.3**2 + 0.5 * (th @ th) / 0.5
    assert ctl.lyapunov(out, theta, Mr) == pytest.approx(V, rel=1e-13)
    with pytest.raises(DimensionError):
        ctl.lyapunov(out, theta, np.eye(2))


def test_step_runs_the_law_at_a_fixed_rate(paper):
    robot, wall, param = paper
    ctl = RobustAdaptiveController(robot, param, wall, *paper_refs(), Gains.paper())
    meas = Measurement(np.array([0.6, 0.85]), np.array([0.2, -0.1]), np.array([4.0]))
    x0 = ctl.state.copy()
    tau = ctl.step(meas, 0.1, 1e-3)
    out = ctl.compute(0.1, meas.q, meas.dq, x0)
    np.testing.assert_allclose(tau, out.tau)
    np.testing.assert_allclose(ctl.state, x0 + 1e-3 * ctl.derivative(out, meas.lam))


# --- bad input ---------------------------------------------------------------------------------


def test_bad_gains_are_refused_with_their_name(paper):
    robot, wall, param = paper
    refs = paper_refs()
    with pytest.raises(GainError, match=r"gain K .*1×1"):
        RobustAdaptiveController(robot, param, wall, *refs, Gains.paper().replace(K=np.eye(2)))
    with pytest.raises(GainError, match="Pm must be positive definite"):
        RobustAdaptiveController(robot, param, wall, *refs, Gains.paper().replace(Pm=-1.0))
    with pytest.raises(GainError, match="Gamma"):
        RobustAdaptiveController(robot, param, wall, *refs, Gains.paper().replace(Gamma=np.eye(5)))
    full = np.eye(6) + 0.1 * (np.ones((6, 6)) - np.eye(6))
    with pytest.raises(GainError, match="diagonal"):
        RobustAdaptiveController(robot, param, wall, *refs, Gains.paper().replace(Gamma=full))
    RobustAdaptiveController(
        robot, param, wall, *refs, Gains.paper().replace(Gamma=full), {"projection": "none"}
    )  # allowed without the projection
    with pytest.raises(GainError, match="one entry per parameter"):
        RobustAdaptiveController(
            robot, param, wall, *refs, Gains.paper().replace(M=[1.0, 2.0], theta0=[0.0, 0.0])
        )
    with pytest.raises(GainError, match=r"\|θ̂_i\(0\)\| < M_i"):
        RobustAdaptiveController(
            robot, param, wall, *refs, Gains.paper().replace(M=[4.0, 1.05, 1.05, 3.15, 0.4, 1.0])
        )


def test_bad_references_and_measurements(paper):
    robot, wall, param = paper
    with pytest.raises(TrajectoryError, match="q1d"):
        RobustAdaptiveController(robot, param, wall, Sinusoid([0.7, 0.1]), 5.0, Gains.paper())
    with pytest.raises(TrajectoryError, match="lambda_d"):
        RobustAdaptiveController(robot, param, wall, paper_refs()[0], [5.0, 1.0], Gains.paper())
    ctl = RobustAdaptiveController(robot, param, wall, *paper_refs(), Gains.paper())
    out = ctl.compute(0.0, np.array([0.6, 0.85]), np.zeros(2), ctl.initial_state())
    with pytest.raises(DimensionError, match="lambda"):
        ctl.derivative(out, np.array([1.0, 2.0]))
    with pytest.raises(DimensionError, match="controller state"):
        ctl.compute(0.0, np.array([0.6, 0.85]), np.zeros(2), np.zeros(3))
    with pytest.raises(DimensionError):
        ctl.compute(0.0, np.array([0.6, 0.85, 0.1]), np.zeros(2), ctl.initial_state())
    with pytest.raises(ControlError, match="jacobian_at"):
        RobustAdaptiveController(
            robot, param, wall, *paper_refs(), Gains.paper(), {"jacobian_at": "elsewhere"}
        )
    with pytest.raises(ControlError, match="unknown controller option"):
        RobustAdaptiveController(robot, param, wall, *paper_refs(), Gains.paper(), {"foo": 1})


def test_the_public_input_checks(paper):
    """check_q_dq, check_x, check_lambda: float64 inputs pass unchanged, others convert or raise."""
    robot, wall, param = paper
    ctl = RobustAdaptiveController(robot, param, wall, *paper_refs(), Gains.paper())
    q, dq, x = np.array([0.6, 0.85]), np.zeros(2), ctl.initial_state()
    assert ctl.check_q_dq(q, dq)[0] is q and ctl.check_x(x) is x
    np.testing.assert_array_equal(ctl.check_q_dq([0.6, 0.85], [0, 0])[0], q)
    np.testing.assert_array_equal(ctl.check_lambda([5.0]), [5.0])
    with pytest.raises(DimensionError):
        ctl.check_q_dq(np.zeros(3), dq)
    with pytest.raises(NonFiniteError):
        ctl.check_q_dq(q, np.array([0.0, np.nan]))
    with pytest.raises(DimensionError, match="controller state"):
        ctl.check_x(np.zeros(3))
    with pytest.raises(DimensionError, match="lambda"):
        ctl.check_lambda([1.0, 2.0])


def test_trajectory_outside_the_feasible_region(paper):
    robot, wall, param = paper
    # x = cos q1 + cos(q1 + q2) = 1 needs cos q1 ≥ 0: q1d = 1.2 + 0.5 sin t leaves at q1d > π/2
    ctl = RobustAdaptiveController(robot, param, wall, Sinusoid(1.2, 0.5, 1.0), 5.0, Gains.paper())
    ctl.check_trajectory(np.linspace(0.0, 0.8, 9))  # q1d ≤ 1.559 < π/2: fine
    with pytest.raises(TrajectoryError, match=r"leaves the feasible region .* t = 0\.9"):
        ctl.check_trajectory(np.linspace(0.0, 2.0, 21))
    good = RobustAdaptiveController(robot, param, wall, *paper_refs(), Gains.paper())
    qd = good.check_trajectory(np.linspace(0, 6.3, 64))
    np.testing.assert_allclose(np.cos(qd[:, 0]) + np.cos(qd.sum(axis=1)), 1.0, atol=1e-10)


def test_wrong_sizes_between_robot_model_and_constraint(paper, panda):
    robot, wall, _ = paper
    probot, pparam = panda
    with pytest.raises(DimensionError, match="nv = 7"):
        RobustAdaptiveController(robot, pparam, wall, *paper_refs(), Gains.paper())
    with pytest.raises(DimensionError, match="n = 2"):
        RobustAdaptiveController(probot, pparam, wall, *paper_refs(), Gains.paper())


# --- closed loop on an exact plant -------------------------------------------------------------


def exact_paper_setup(theta0_scale=1.0, kind="paper"):
    """The two-link arm with an exact nominal model (κ = 1, the four inertial parameters)."""
    robot = paper_robot()
    wall = paper_wall(robot)
    full = PaperTwoLinkParameterization(kappa=1.0)
    theta = paper_theta()[:4]
    param = CustomParameterization(
        lambda q, dq, u, du: full.regressor(q, dq, u, du)[:, :4], theta, nv=2
    )
    gains = Gains.paper().replace(theta0=theta * theta0_scale, M=1.5 * theta + 0.5)
    ctl = make_controller(
        kind,
        robot=robot,
        parameterization=param,
        constraint=wall,
        q1d=paper_refs()[0],
        lambda_d=paper_refs()[1],
        gains=gains,
    )
    return robot, wall, ctl, theta


def window_max(res, name, t0, t1):
    i = (res["t"] >= t0) & (res["t"] <= t1)
    return float(np.max(np.abs(res[name][i])))


@pytest.mark.validation
def test_exact_paper_arm_without_parameter_error_converges():
    """θ̂ = θ, no adaptation needed (Γ = 0): e_m and λ̃ decay exponentially.

    Reached (h = 2 ms, e_m(0) = 0.19 rad, λ̃(0) = 2.5 N): on [3, 4] s max|e_m| = 6e-12 rad,
    max|λ̃| = 6e-8 N (the force loop's floor at this step).
    """
    robot, wall, ctl, _ = exact_paper_setup(kind="no_adaptation")
    plant = KKTPlant(robot, wall)
    q0, dq0 = plant.start([0.6], [0.0])
    res = simulate(ctl, plant, q0, dq0, 4.0, 2e-3)
    res["lam_err"] = res["lam_d"] - res["lam"]
    assert window_max(res, "e_m", 0.0, 0.01) > 0.18
    assert window_max(res, "e_m", 3.0, 4.0) < 1e-6
    assert window_max(res, "lam_err", 3.0, 4.0) < 1e-5


@pytest.mark.validation
def test_exact_paper_arm_with_adaptation_tracks_and_V_obeys_lemma_1():
    """The adaptive law from a 20 % parameter error on an exact model: e_m → 0.

    Along the run, V̇ (central differences along the closed-loop field) equals the exact
    expression (17) (ΔJ2 = ΔA = w = 0 here) and obeys (18) with d² = ‖λ̃‖²/(4ρ4γ²); so V
    decreases wherever −(K − ¼)‖s‖² − 2ΛmPm‖e_m‖² − (Λf − kf/4 + (Λf − ρ4)γ²)‖e_f‖² +
    ‖λ̃‖²/(4ρ4γ²) < 0. Reached: max|e_m| = 6.8e-4 rad on [5, 6] s from 0.19 rad (1.6e-3 on
    [1, 4] s while θ̂ adapts). λ̃ does not vanish (0.076 N on [5, 6] s): θ̃ stays nonzero, and
    E2ᵀYθ̃ reaches the force through (21) — Lemma 3 assumes θ̃ → 0.
    """
    robot, wall, ctl, theta = exact_paper_setup(theta0_scale=0.8)
    plant = KKTPlant(robot, wall)
    q0, dq0 = plant.start([0.6], [0.0])
    g = ctl.gains
    checked = {"n": 0, "decreasing": 0}

    def V_of(t, q, dq, x):
        out = ctl.compute(t, q, dq, x)
        st = wall.state(q, None, t)
        return ctl.lyapunov(out, theta, reduced_inertia(robot.mass_matrix(q), st.J))

    def record(t, q, dq, x, out, lam, ddq):
        if round(t / 2e-3) % 25:
            return {}
        xdot = ctl.derivative(out, lam)
        hh = 1e-6
        Vdot = (
            V_of(t + hh, q + hh * dq, dq + hh * ddq, x + hh * xdot)
            - V_of(t - hh, q - hh * dq, dq - hh * ddq, x - hh * xdot)
        ) / (2 * hh)
        sig = out.signals
        s, e_m, e_f = sig["s"][0], sig["e_m"][0], sig["e_f"][0]
        lt = sig["lam_d"][0] - lam[0]
        rho = out.cache["rho"]
        th_t = theta - sig["theta_hat"]
        V17 = (
            -20 * s * s
            - s * sig["v_a"][0]
            + 2 * 5 * e_m * s
            - 2 * 10 * 5 * e_m**2
            - 5 * 10 * e_f**2
            + e_f * lt
            + th_t @ (rho - xdot[:4]) / 0.5
        )
        bound = (
            -(20 - 0.25) * s * s
            - 100 * e_m**2
            - (10 - 5) * e_f**2
            - (10 - 5) * 4 * e_f**2
            + lt**2 / (4 * 5 * 4)
        )
        scale = 1.0 + abs(V17)
        assert Vdot == pytest.approx(V17, abs=1e-5 * scale)
        assert Vdot <= bound + 1e-5 * scale
        checked["n"] += 1
        if bound < 0:
            assert Vdot < 0
            checked["decreasing"] += 1
        return {}

    res = simulate(ctl, plant, q0, dq0, 6.0, 2e-3, record=record)
    assert checked["n"] > 100 and checked["decreasing"] > 10
    assert window_max(res, "e_m", 5.0, 6.0) < 2e-3
    assert np.all(np.abs(res["theta_hat"]) < np.asarray(g.M) + g.epsilon)


def exact_panda_setup(kind_fn, kind="no_adaptation"):
    robot = panda_robot()
    c = kind_fn(robot)
    param = StandardParameterization(robot, friction="none")
    q1d, lam_d = panda_refs(c)
    # K/λmin(M_r) ≈ 2/0.0063 ≈ 320 1/s on the wrist: stable for RK4 at h = 2 ms
    gains = Gains(Lambda_m=5.0, K=2.0, Pm=1.0, Lambda_f=10.0, Gamma=0.5, km=1.0)
    ctl = make_controller(
        kind,
        robot=robot,
        parameterization=param,
        constraint=c,
        q1d=q1d,
        lambda_d=lam_d,
        gains=gains,
    )
    ctl.check_trajectory(np.linspace(0, 3, 31))
    return robot, c, ctl


@pytest.mark.validation
@pytest.mark.parametrize("kind_fn", [panda_plane, panda_line], ids=["plane_m1", "line_m2"])
def test_exact_panda_converges(kind_fn):
    """The 7-DOF Panda, exact model, θ̂ = θ: e_m and λ̃ → 0.

    Reached (h = 2 ms, e_m(0) = 0.05 rad per joint, K = 2, Λm = 5): on [2.5, 3] s
    max|e_m| = 1.8e-5 (plane), 2.9e-7 (line) and max|λ̃| = 5.9e-6 N, 6.5e-6 N, from
    0.15 rad and 17 N, 35 N in the first 0.5 s.
    """
    robot, c, ctl = exact_panda_setup(kind_fn)
    plant = KKTPlant(robot, c)
    q1_0 = PANDA_Q0[c.partition.q1] - 0.05
    q0, dq0 = plant.start(q1_0, np.zeros(c.n - c.m))
    res = simulate(ctl, plant, q0, dq0, 3.0, 2e-3)
    res["lam_err"] = res["lam_d"] - res["lam"]
    assert window_max(res, "e_m", 0.0, 0.01) > 0.04
    assert window_max(res, "e_m", 2.5, 3.0) < 5e-5
    assert window_max(res, "lam_err", 2.5, 3.0) < 5e-5


def test_five_reading_delta_sets_delta_5_even_over_the_gains(paper):
    robot, wall, param = paper
    g = Gains.paper()  # δ = 0.1 given explicitly, as in examples/paper_two_link.toml
    assert RobustAdaptiveController(robot, param, wall, *paper_refs(), g).gains.delta == 0.1
    flipped = RobustAdaptiveController(
        robot, param, wall, *paper_refs(), g, {"five_reading": "delta"}
    )
    assert flipped.gains.delta == 5.0
    unset = RobustAdaptiveController(robot, param, wall, *paper_refs(), g.replace(delta=None))
    assert unset.gains.delta == 0.1


@pytest.mark.validation
@pytest.mark.parametrize("projection", ["pomet_praly", "simplified"])
def test_paper_uncertainty_keeps_the_estimates_bounded(projection):
    """§4's plant (l1 = 0.95, moving wall, friction, Stribeck, tangential friction, d0) and the
    4/5 nominal model: |θ̂_i| < M_i + ε (11), or ≤ M_i + one step (Remark 2), for all t.

    4 s at h = 1 ms; reached: see the printed peaks (max |θ̂_i| / (M_i + ε) < 1).
    """
    robot = paper_robot()
    wall = paper_wall(robot)
    true_robot = robot.perturbed(link_lengths={"joint2": 0.95})
    true_wall = paper_wall(true_robot, motion={"kind": "sinusoid", "amplitude": 0.01, "omega": 3})
    fid = true_robot.frame_id("ee")

    def extra(t, q, dq):
        f = 0.2 * dq + 0.5 * np.sign(dq) + 0.1 * np.sign(dq) * np.exp(-np.abs(dq) / 0.1)
        Jz = true_robot.frame_jacobian(q, "ee")[2]  # paper y = world z
        ydot = Jz @ dq
        f += Jz * (0.2 * np.sign(ydot) + 0.1 * ydot)
        return f + 0.2 * math.sin(200 * t)

    assert fid >= 0
    gains = Gains.paper()
    ctl = RobustAdaptiveController(
        robot,
        PaperTwoLinkParameterization(0.8),
        wall,
        *paper_refs(),
        gains,
        {"projection": projection},
    )
    plant = KKTPlant(true_robot, true_wall, extra=extra)
    q0, dq0 = plant.start([0.524], [0.0])
    res = simulate(ctl, plant, q0, dq0, 4.0, 1e-3)
    peak = np.abs(res["theta_hat"]).max(axis=0)
    M, eps = np.asarray(gains.M), gains.epsilon
    print("max |θ̂_i| / (M_i + ε):", np.round(peak / (M + eps), 3))
    if projection == "pomet_praly":
        assert np.all(peak < M + eps)
    else:
        step = np.abs(np.diff(res["theta_hat"], axis=0)).max(axis=0)
        assert np.all(peak <= M + step + 1e-12)
    assert window_max(res, "e_m", 3.0, 4.0) < 0.05  # tracking, not divergence


# --- the force extensions (holoforce.control.force_extension) ----------------------------------


def test_force_extension_none_is_the_paper_law_bit_for_bit(paper):
    robot, wall, param = paper
    gains = Gains.paper()
    plain = RobustAdaptiveController(robot, param, wall, *paper_refs(), gains)
    none = RobustAdaptiveController(
        robot, param, wall, *paper_refs(), gains, {"force_extension": "none"}
    )
    rng = np.random.default_rng(7)
    for t, q, dq in random_states(10, rng):
        x = np.concatenate([np.asarray(gains.M) * rng.uniform(-1.1, 1.1, 6), rng.normal(size=1)])
        a, b = plain.compute(t, q, dq, x), none.compute(t, q, dq, x)
        np.testing.assert_array_equal(a.tau, b.tau)
        lam = rng.normal(5.0, 1.0, 1)
        np.testing.assert_array_equal(plain.derivative(a, lam), none.derivative(b, lam))
    assert none.state_size == plain.state_size == 7


def test_integral_extension_adds_eta_to_the_commanded_normal_force(paper):
    robot, wall, param = paper
    gains = Gains.paper().replace(ki_f=12.0, integral_limit=30.0)
    plain = RobustAdaptiveController(robot, param, wall, *paper_refs(), gains)
    ctl = RobustAdaptiveController(
        robot, param, wall, *paper_refs(), gains, {"force_extension": "integral"}
    )
    assert ctl.state_size == 8 and ctl.state_labels()[-1] == "force_integral[0]"
    np.testing.assert_array_equal(ctl.initial_state(), np.append(plain.initial_state(), 0.0))
    rng = np.random.default_rng(8)
    for t, q, dq in random_states(5, rng):
        x = np.concatenate([plain.initial_state() + rng.normal(0, 0.05, 7), [2.5]])
        out, ref = ctl.compute(t, q, dq, x), plain.compute(t, q, dq, x[:7])
        A = np.array([-np.sin(q[0]) - np.sin(q[0] + q[1]), -np.sin(q[0] + q[1])])  # A*(q)
        np.testing.assert_allclose(out.tau, ref.tau - A * 2.5, rtol=1e-12, atol=1e-12)
        assert out.signals["force_integral"].tolist() == [2.5]
        lam = np.array([4.0])
        xdot, ref_dot = ctl.derivative(out, lam), plain.derivative(ref, lam)
        np.testing.assert_array_equal(xdot[:7], ref_dot)
        assert xdot[7] == pytest.approx(12.0 * (out.signals["lam_d"][0] - 4.0))


def test_composite_extension_drives_the_update_with_the_normal_error(paper):
    """ρ + ρ_c with ρ_c = −kc Γ Y_nᵀ z/N, z = λ̃ + kf e_f; zero z gives the paper's update."""
    robot, wall, param = paper
    gains = Gains.paper().replace(kc=4.0)
    opts = {"force_extension": "composite", "projection": "none"}
    ctl = RobustAdaptiveController(robot, param, wall, *paper_refs(), gains, opts)
    plain = RobustAdaptiveController(
        robot, param, wall, *paper_refs(), gains, {"projection": "none"}
    )
    q, dq = np.array([0.6, 0.85]), np.array([0.2, -0.1])
    x = np.concatenate([plain.initial_state()[:6], [0.05]])
    out, ref = ctl.compute(1.0, q, dq, x), plain.compute(1.0, q, dq, x)
    np.testing.assert_array_equal(out.tau, ref.tau)
    lam_d = out.signals["lam_d"][0]
    balanced = np.array([lam_d + 20.0 * 0.05])  # z = λ̃ + kf e_f = 0
    np.testing.assert_allclose(ctl.derivative(out, balanced), plain.derivative(ref, balanced))
    lam = np.array([3.0])
    z = lam_d - 3.0 + 20.0 * 0.05
    Y = out.cache["Y"]
    A2 = -np.sin(q[0] + q[1])
    Y_n = Y[1] / A2
    rho_c = -4.0 * 0.5 * Y_n * z / (1.0 + Y_n @ Y_n)
    np.testing.assert_allclose(
        ctl.derivative(out, lam)[:6], plain.derivative(ref, lam)[:6] + rho_c, rtol=1e-12
    )


def test_normal_adaptive_extension_changes_only_the_normal_rows(paper):
    """τ − τ_paper = −A*ᵀη, η = −Y_n(θ̂_n − θ̂), along A*ᵀ only (the motion rows are the paper's);
    ẋ_c's [θ̂̇; ė_f] is the paper's and θ̂̇_n = Proj(θ̂_n, −kc Γ Y_nᵀ z_n/N), z_n = λ̃ + kf e_f."""
    robot, wall, param = paper
    gains = Gains.paper().replace(kc=4.0)
    ctl = RobustAdaptiveController(
        robot, param, wall, *paper_refs(), gains, {"force_extension": "normal_adaptive"}
    )
    plain = RobustAdaptiveController(robot, param, wall, *paper_refs(), gains)
    r = plain.r
    assert ctl.state_size == 2 * r + 1
    assert ctl.state_labels()[-1].startswith("theta_hat_normal[")
    x0 = ctl.initial_state()
    np.testing.assert_array_equal(x0, np.concatenate([plain.initial_state(), ctl.gains.theta0]))
    assert ctl.describe()["force_extension"] == {"kind": "normal_adaptive", "kc": 4.0}
    rng = np.random.default_rng(9)
    for t, q, dq in random_states(5, rng):
        x = plain.initial_state() + rng.normal(0, 0.05, r + 1)
        theta_n = x[:r] + rng.normal(0, 0.3, r)
        out, ref = ctl.compute(t, q, dq, np.concatenate([x, theta_n])), plain.compute(t, q, dq, x)
        Y_n = out.cache["Y_n"]
        A = out.cache["nominal"].A
        np.testing.assert_allclose(Y_n, out.cache["Y"][[1]] / A[0, 1], rtol=1e-12)  # q2 = joint 2
        eta = -Y_n @ (theta_n - x[:r])
        np.testing.assert_allclose(out.signals["normal_feedforward"], eta, rtol=1e-12)
        np.testing.assert_allclose(out.tau, ref.tau - A.T @ eta, rtol=1e-12, atol=1e-12)
        J_q = np.array([1.0, -A[0, 0] / A[0, 1]])  # the null space of A* where A* is taken
        assert abs(J_q @ (out.tau - ref.tau)) < 1e-12  # the torque change is along A*ᵀ only
        lam = np.array([4.0])
        xdot, ref_dot = ctl.derivative(out, lam), plain.derivative(ref, lam)
        np.testing.assert_array_equal(xdot[: r + 1], ref_dot)
        z_n = out.signals["lam_d"] - lam + 20.0 * x[r]
        expected = ctl.projection(theta_n, -4.0 * 0.5 * Y_n.T @ z_n / (1.0 + np.sum(Y_n**2)))
        np.testing.assert_allclose(xdot[r + 1 :], expected, rtol=1e-12)


def test_extension_options_are_checked(paper):
    robot, wall, param = paper
    with pytest.raises(ControlError, match="force_extension"):
        RobustAdaptiveController(
            robot, param, wall, *paper_refs(), Gains.paper(), {"force_extension": "pid"}
        )
    with pytest.raises(GainError, match="kc"):
        Gains.paper().replace(kc=0.0)


def test_the_law_keeps_its_resolved_values_in_its_record(paper):
    """The resolved law is ``record`` alone (no mirror of it on the law), and the law runs it:
    the gains at full size with their unset values chosen, and τ moving with record.gains.K
    by E1 ΔK s (9) only."""
    robot, wall, param = paper
    ctrl = RobustAdaptiveController(robot, param, wall, *paper_refs(), Gains.paper())
    record = ctrl.record
    assert record.gains is ctrl.gains and record.options is ctrl.options
    assert record.sizes == (1, 1, 6)
    np.testing.assert_array_equal(record.gains.K, [[20.0]])
    np.testing.assert_array_equal(record.gains.Lambda_f, [[10.0]])
    assert record.gains.delta == 0.1 and record.gains.ki_f == record.gains.kf == 20.0
    with pytest.raises(AttributeError):
        record.gains = None  # frozen
    for mirror in ("K", "Lambda_m", "Gamma", "kf", "filter_gain", "robust_term",
                   "y2_bound_squared"):  # fmt: skip
        assert not hasattr(ctrl, mirror)
    softer = RobustAdaptiveController(
        robot, param, wall, *paper_refs(), Gains.paper().replace(K=12.0)
    )
    np.testing.assert_array_equal(softer.record.gains.K, [[12.0]])
    q, dq = np.array([0.6, 0.85]), np.array([0.2, -0.1])
    a = ctrl.compute(0.3, q, dq, ctrl.initial_state())
    b = softer.compute(0.3, q, dq, softer.initial_state())
    expected = np.zeros(2)
    expected[ctrl.partition.q1] = (12.0 - 20.0) * a.signals["s"]
    np.testing.assert_allclose(b.tau - a.tau, expected, rtol=1e-12, atol=1e-12)
    assert ctrl.force_integral is ctrl.composite_adaptation is ctrl.normal_adaptation is None
    gains = Gains.paper().replace(ki_f=12.0, integral_limit=30.0)
    ext = RobustAdaptiveController(
        robot, param, wall, *paper_refs(), gains, {"force_extension": "integral"}
    )
    assert ext.force_integral.ki_f == ext.record.gains.ki_f == 12.0
    np.testing.assert_array_equal(ext.force_integral.clamp.M_squared, [900.0])
    assert ext.force_integral.clamp.eps == 3.0  # INTEGRAL_EPSILON · L
