"""Baselines: no robust term, no adaptation, reduced-order computed torque."""

import math

import numpy as np
import pytest
from control_plant import (
    PANDA_Q0,
    KKTPlant,
    panda_line,
    panda_robot,
    paper_robot,
    paper_wall,
)

from holoforce.control import (
    ComputedTorqueController,
    Gains,
    NoAdaptationController,
    NoRobustController,
    RobustAdaptiveController,
)
from holoforce.exceptions import ControlError
from holoforce.models.paper_two_link import PaperTwoLinkParameterization
from holoforce.robot.parameters import StandardParameterization
from holoforce.signals import Sinusoid

MOVING = {"kind": "sinusoid", "amplitude": 0.01, "omega": 3.0}


def refs():
    return Sinusoid(math.pi / 4, 0.5, 1.0), Sinusoid(5.0, 1.0, 1.0)


@pytest.fixture(scope="module")
def arm():
    robot = paper_robot()
    return robot, paper_wall(robot, motion=MOVING), PaperTwoLinkParameterization(kappa=0.8)


def on_manifold_state(c, rng, q1_center, spread=0.1):
    t = rng.uniform(0, 5)
    q1 = q1_center + rng.uniform(-spread, spread, c.n - c.m)
    q = c.on_manifold(q1, t)
    J, v = c.velocity_map(q1, t)
    dq1 = rng.normal(size=c.n - c.m)
    return t, q, J @ dq1 + v, dq1


@pytest.mark.parametrize("case", ["paper_moving_wall", "panda_line"])
def test_computed_torque_imposes_the_error_dynamics_on_an_exact_plant(arm, case):
    """With the nominal robot as the plant, at any state on φ = 0 (moving or not):
    q̈1 = q̈1d + Kd ė_m + Kp e_m and λ = λd + ki z, exactly."""
    if case == "panda_line":
        robot = panda_robot()
        c = panda_line(robot)
        n1 = c.n - c.m
        q1d = Sinusoid(PANDA_Q0[c.partition.q1], 0.1, 1.0, np.linspace(0, 1, n1))
        lam_d, center = Sinusoid([5.0, -2.0], 1.0, 1.0), PANDA_Q0[c.partition.q1]
    else:
        robot, c, _ = arm
        (q1d, lam_d), center = refs(), np.array([0.7])
    gains = Gains(Lambda_m=4.0, kf=15.0, ki=7.0, Kp=9.0, Kd=6.0)
    ctl = ComputedTorqueController(robot, None, c, q1d, lam_d, gains)
    plant = KKTPlant(robot, c)
    rng = np.random.default_rng(0)
    for _ in range(5):
        t, q, dq, dq1 = on_manifold_state(c, rng, center)
        z = rng.normal(size=c.m)
        out = ctl.compute(t, q, dq, z)
        ddq, lam = plant.accel(t, q, dq, out.tau)
        qd, dqd, ddqd = q1d(t)
        e, de = qd - q[c.partition.q1], dqd - dq1
        np.testing.assert_allclose(ddq[c.partition.q1], ddqd + 6 * de + 9 * e, atol=1e-8)
        np.testing.assert_allclose(lam, lam_d.value(t) + 7.0 * z, atol=1e-8)
        np.testing.assert_allclose(ctl.derivative(out, lam), lam_d.value(t) - lam)


def test_computed_torque_from_the_parameterisation(arm):
    """model='parameterization': τ = Y(q, q̇, q̇, a)θ̂(0) − A*ᵀ(λd + ki z)."""
    robot, c, param = arm
    gains = Gains.paper()
    ctl = ComputedTorqueController(robot, param, c, *refs(), gains, model="parameterization")
    rob = ComputedTorqueController(robot, param, c, *refs(), gains)
    rng = np.random.default_rng(1)
    t, q, dq, _ = on_manifold_state(c, rng, np.array([0.7]))
    z = np.array([0.3])
    a_tau = ctl.compute(t, q, dq, z).tau
    r_tau = rob.compute(t, q, dq, z).tau
    assert np.linalg.norm(a_tau - r_tau) > 1.0  # 4/5 model, no friction estimate: different
    with pytest.raises(ControlError, match="computed-torque model"):
        ComputedTorqueController(robot, param, c, *refs(), gains, model="exact")
    np.testing.assert_allclose(ctl.compute(t, q, dq, z).signals["theta_hat"], gains.theta0)


def test_no_robust_and_no_adaptation_differ_from_the_law_as_documented(arm):
    robot, c, param = arm
    gains = Gains.paper()
    law = RobustAdaptiveController(robot, param, c, *refs(), gains)
    norob = NoRobustController(robot, param, c, *refs(), gains)
    noad = NoAdaptationController(robot, param, c, *refs(), gains)
    rng = np.random.default_rng(2)
    t, q, dq, _ = on_manifold_state(c, rng, np.array([0.7]))
    x = law.initial_state() + np.r_[0.01 * rng.normal(size=6), 0.2]
    out = law.compute(t, q, dq, x)
    out_n = norob.compute(t, q, dq, x)
    out_a = noad.compute(t, q, dq, x)
    E1 = np.array([1.0, 0.0])
    np.testing.assert_allclose(out.tau - out_n.tau, E1 * out.signals["v_a"][0], atol=1e-12)
    np.testing.assert_allclose(out_n.signals["v_a"], 0.0)
    np.testing.assert_allclose(out_a.tau, out.tau, atol=1e-12)  # same τ at the same x
    lam = np.array([4.0])
    d_law, d_noad = law.derivative(out, lam), noad.derivative(out_a, lam)
    np.testing.assert_array_equal(d_noad[:6], 0.0)  # Γ = 0: θ̂ frozen
    np.testing.assert_allclose(d_noad[6:], d_law[6:])  # the same force filter
    assert np.linalg.norm(d_law[:6]) > 0
    assert noad.kind == "no_adaptation" and norob.kind == "no_robust"


def test_no_adaptation_accepts_a_full_gamma(arm):
    """Γ is unused without adaptation, so the diagonal requirement of (11) does not apply."""
    robot, c, param = arm
    full = np.eye(6) + 0.1 * (np.ones((6, 6)) - np.eye(6))
    NoAdaptationController(robot, param, c, *refs(), Gains.paper().replace(Gamma=full))


def test_computed_torque_on_the_panda_standard_model_uses_robot_dynamics():
    robot = panda_robot()
    c = panda_line(robot)
    n1 = c.n - c.m
    ctl = ComputedTorqueController(
        robot,
        StandardParameterization(robot),
        c,
        Sinusoid(PANDA_Q0[c.partition.q1], 0.1, 1.0),
        [5.0, 0.0],
        Gains(Lambda_m=3.0),
    )
    assert ctl.state_size == 2 and ctl.state_labels() == ["lam_int[0]", "lam_int[1]"]
    out = ctl.compute(0.0, PANDA_Q0, np.zeros(7), np.zeros(2))
    assert out.signals["v_a"].shape == (n1,) and out.signals["lam_int"].shape == (2,)
