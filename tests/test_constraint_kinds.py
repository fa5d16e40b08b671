"""Every ready-made kind on the 7-DOF Panda and on the paper's 2-link arm, checked numerically.

For each kind: A, ∂φ/∂t, the drift and Ȧ against central finite differences of φ (or of A);
A J = 0 and A v + ∂φ/∂t = 0; φ(q1, ψ(q1, t), t) = 0; J̇ and v̇ against finite differences of
the velocity map along the motion; then hypothesis property tests over random planes, lines,
spheres and states. The surfaces pass through the contact point at a random configuration,
so that ψ exists near it.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from poses import PANDA_READY as PANDA_Q0

from holoforce.constraints import (
    CustomConstraint,
    JointLinearConstraint,
    LineConstraint,
    PlaneConstraint,
    PointConstraint,
    SphereConstraint,
)
from holoforce.signals import Sinusoid

H = 1e-6  # central differences of first derivatives: error ~ 1e-10
PAPER_Q0 = np.array([0.524, 0.913])


# --- constraints through the contact point of q0 at time t0 ---------------------------------


def _unit(v):
    return np.asarray(v, float) / np.linalg.norm(v)


def _contact(robot, frame, q, local_point):
    R = robot.frame_rotation(q, frame)
    return robot.frame_position(q, frame) + R @ local_point


def _motion3(rng):
    return Sinusoid(
        0.0, rng.uniform(0.005, 0.02, 3), rng.uniform(0.5, 3.0, 3), rng.uniform(0, 6, 3)
    )


def make(kind, robot, frame, q0, t0, rng, planar=False, local_point=None):
    """A constraint of ``kind`` through the contact point at (q0, t0)."""
    lp = np.zeros(3) if local_point is None else np.asarray(local_point, float)
    p0 = _contact(robot, frame, q0, lp)
    common = {"reference_q": q0, "local_point": lp}
    if kind == "plane":
        n = _unit([rng.normal(), 0.0, rng.normal()] if planar else rng.normal(size=3))
        motion = Sinusoid(0.0, 0.01, rng.uniform(0.5, 3.0), rng.uniform(0, 6))
        offset = n @ p0 - motion.value(t0)[0]
        return PlaneConstraint(robot, frame, n, offset, motion=motion, **common)
    if kind == "line":
        motion = _motion3(rng)
        return LineConstraint(
            robot, frame, p0 - motion.value(t0), rng.normal(size=3), motion=motion, **common
        )
    if kind == "sphere":
        u = _unit([rng.normal(), 0.0, rng.normal()] if planar else rng.normal(size=3))
        radius = rng.uniform(0.2, 0.6)
        motion = Sinusoid(0.0, [0.01, 0.0, 0.01] if planar else 0.01, 2.0, 0.3)
        center = p0 - radius * u - motion.value(t0)
        return SphereConstraint(robot, frame, center, radius, motion=motion, **common)
    if kind == "point":
        motion = _motion3(rng)
        return PointConstraint(robot, frame, p0 - motion.value(t0), motion=motion, **common)
    if kind == "joint_linear":
        C = rng.normal(size=(1, robot.nv))
        motion = Sinusoid(0.0, 0.05, 1.5, 0.2)
        return JointLinearConstraint(
            robot, C, C @ q0 - motion.value(t0), motion=motion, reference_q=q0
        )
    if kind == "custom":
        # φ = ‖q − c‖² / 2 − ρ²/2 + 0.01 sin 2t: a moving sphere in joint space, exact derivatives
        c = q0 + rng.normal(scale=0.3, size=robot.nv)
        rho2 = float((q0 - c) @ (q0 - c)) + 0.02 * np.sin(2 * t0)

        def phi(q, t):
            return np.array([0.5 * (q - c) @ (q - c) - 0.5 * rho2 + 0.01 * np.sin(2 * t)])

        return CustomConstraint(
            robot,
            1,
            phi,
            jacobian=lambda q, t: (q - c).reshape(1, -1),
            time_derivative=lambda q, t: np.array([0.02 * np.cos(2 * t)]),
            drift=lambda q, dq, t: np.array([dq @ dq - 0.04 * np.sin(2 * t)]),
            jacobian_dot=lambda q, dq, t: dq.reshape(1, -1),
            reference_q=q0,
        )
    if kind == "custom_fd":
        c = q0 + rng.normal(scale=0.3, size=robot.nv)
        rho2 = float((q0 - c) @ (q0 - c)) + 0.02 * np.sin(2 * t0)
        return CustomConstraint(
            robot,
            1,
            lambda q, t: np.array([0.5 * (q - c) @ (q - c) - 0.5 * rho2 + 0.01 * np.sin(2 * t)]),
            reference_q=q0,
        )
    raise ValueError(kind)


PANDA_KINDS = ["plane", "line", "sphere", "point", "joint_linear", "custom"]
PAPER_KINDS = ["plane", "sphere", "joint_linear", "custom"]
CASES = [("panda", k, lp) for k in PANDA_KINDS for lp in (None, [0.02, -0.01, 0.1])] + [
    ("paper", k, None) for k in PAPER_KINDS
]


def _case(request, robot_name, kind, local_point, seed):
    robot = request.getfixturevalue(robot_name)
    rng = np.random.default_rng(seed)
    if robot_name == "panda":
        q0 = PANDA_Q0 + rng.uniform(-0.3, 0.3, 7)
        frame = "panda_hand"
    else:
        q0 = PAPER_Q0 + rng.uniform(-0.1, 0.1, 2)
        frame = "ee"
    t0 = float(rng.uniform(0.0, 3.0))
    c = make(kind, robot, frame, q0, t0, rng, planar=robot_name == "paper", local_point=local_point)
    dq = rng.uniform(-1.0, 1.0, robot.nv)
    return c, q0, dq, t0


def _ids(case):
    robot, kind, lp = case
    return f"{robot}-{kind}" + ("-offset" if lp is not None else "")


def fd_jacobian(c, q, t):
    cols = []
    for e in np.eye(len(q)):
        cols.append((c.value(q + H * e, t) - c.value(q - H * e, t)) / (2 * H))
    return np.column_stack(cols)


def fd_phi_dot(c, q, dq, t):
    return c.jacobian(q, t) @ dq + c.time_derivative(q, t)


# --- derivatives --------------------------------------------------------------------------------


@pytest.mark.parametrize("case", CASES, ids=_ids)
def test_derivatives_match_central_differences(request, case):
    c, q, dq, t = _case(request, *case, seed=11)
    np.testing.assert_allclose(c.jacobian(q, t), fd_jacobian(c, q, t), atol=1e-8)
    fd_t = (c.value(q, t + H) - c.value(q, t - H)) / (2 * H)
    np.testing.assert_allclose(c.time_derivative(q, t), fd_t, atol=1e-8)
    # drift = d/ds φ̇(q + s q̇, t + s) at s = 0 with q̈ = 0, from the (checked) A and ∂φ/∂t
    fd_drift = (fd_phi_dot(c, q + H * dq, dq, t + H) - fd_phi_dot(c, q - H * dq, dq, t - H)) / (
        2 * H
    )
    np.testing.assert_allclose(c.drift(q, dq, t), fd_drift, atol=1e-7)
    fd_Adot = (c.jacobian(q + H * dq, t + H) - c.jacobian(q - H * dq, t - H)) / (2 * H)
    np.testing.assert_allclose(c.jacobian_dot(q, dq, t), fd_Adot, atol=1e-7)


@pytest.mark.parametrize("case", CASES, ids=_ids)
def test_evaluate_agrees_with_the_single_methods(request, case):
    c, q, dq, t = _case(request, *case, seed=12)
    from holoforce.robot import Configuration

    values = c.evaluate(Configuration(c.robot, q, dq), t)
    np.testing.assert_allclose(values.phi, c.value(q, t), atol=1e-14)
    np.testing.assert_allclose(values.A, c.jacobian(q, t), atol=1e-14)
    np.testing.assert_allclose(values.phi_t, c.time_derivative(q, t), atol=1e-14)
    np.testing.assert_allclose(values.A_dot, c.jacobian_dot(q, dq, t), atol=1e-12)
    np.testing.assert_allclose(values.drift, c.drift(q, dq, t), atol=1e-12)
    phi, A, phi_t = c.residual(q, t)
    np.testing.assert_allclose(phi, values.phi, atol=1e-14)
    np.testing.assert_allclose(A, values.A, atol=1e-14)
    np.testing.assert_allclose(phi_t, values.phi_t, atol=1e-14)
    assert values.phi.shape == (c.m,) and values.A.shape == (c.m, c.n)


# --- the derived quantities of eqs. (1), (2) ----------------------------------------------------


@pytest.mark.parametrize("case", CASES, ids=_ids)
def test_identities_and_psi(request, case):
    c, q0, dq, t = _case(request, *case, seed=13)
    part = c.partition
    st = c.state(q0, dq, t)
    np.testing.assert_allclose(st.A @ st.J, 0.0, atol=1e-12)
    np.testing.assert_allclose(st.A @ st.v + st.phi_t, 0.0, atol=1e-12)
    # q0 is on the constraint at t0 by construction: ψ(q1) = q2 there
    q1 = q0[part.q1]
    q2 = c.psi(q1, t, q2_guess=q0[part.q2] + 0.01)
    assert np.abs(c.value(part.join(q1, q2), t)).max() <= 1e-12
    np.testing.assert_allclose(q2, q0[part.q2], atol=1e-9)
    # ... and nearby, warm-started
    rng = np.random.default_rng(5)
    for _ in range(3):
        q1b = q1 + rng.uniform(-0.02, 0.02, len(q1))
        tb = t + float(rng.uniform(-0.1, 0.1))
        q2b = c.psi(q1b, tb)
        assert np.abs(c.value(part.join(q1b, q2b), tb)).max() <= 1e-12


@pytest.mark.parametrize("case", CASES, ids=_ids)
def test_J_dot_and_v_dot_are_derivatives_of_the_velocity_map(request, case):
    c, q0, _, t = _case(request, *case, seed=14)
    part = c.partition
    rng = np.random.default_rng(3)
    q1 = q0[part.q1]
    dq1 = rng.uniform(-1.0, 1.0, len(q1))
    q = c.on_manifold(q1, t, q0[part.q2])
    J, v = c.velocity_map(q1, t)
    st = c.state(q, J @ dq1 + v, t)
    h = 1e-5
    Jp, vp = c.velocity_map(q1 + h * dq1, t + h)
    Jm, vm = c.velocity_map(q1 - h * dq1, t - h)
    np.testing.assert_allclose(st.J_dot, (Jp - Jm) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(st.v_dot, (vp - vm) / (2 * h), atol=1e-6)
    # on the manifold J = [I; ∂ψ/∂q1] and v = [0; ∂ψ/∂t]
    e = np.zeros(len(q1))
    e[0] = 1.0
    dpsi = (c.psi(q1 + h * e, t) - c.psi(q1 - h * e, t)) / (2 * h)
    np.testing.assert_allclose(J[part.q2, 0], dpsi, atol=1e-6)
    np.testing.assert_allclose(
        v[part.q2], (c.psi(q1, t + h) - c.psi(q1, t - h)) / (2 * h), atol=1e-6
    )


def test_finite_difference_custom_constraint_is_flagged_and_close(panda):
    rng = np.random.default_rng(8)
    q0 = PANDA_Q0.copy()
    exact = make("custom", panda, "panda_hand", q0, 0.4, np.random.default_rng(1))
    approx = make("custom_fd", panda, "panda_hand", q0, 0.4, np.random.default_rng(1))
    assert approx.uses_finite_differences and not exact.uses_finite_differences
    q, dq = q0 + rng.uniform(-0.2, 0.2, 7), rng.uniform(-1, 1, 7)
    np.testing.assert_allclose(approx.jacobian(q, 0.7), exact.jacobian(q, 0.7), atol=1e-8)
    np.testing.assert_allclose(
        approx.time_derivative(q, 0.7), exact.time_derivative(q, 0.7), atol=1e-8
    )
    np.testing.assert_allclose(approx.drift(q, dq, 0.7), exact.drift(q, dq, 0.7), atol=1e-5)
    np.testing.assert_allclose(
        approx.jacobian_dot(q, dq, 0.7), exact.jacobian_dot(q, dq, 0.7), atol=1e-6
    )


# --- property tests -----------------------------------------------------------------------------

_vec3 = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(
    lambda v: np.linalg.norm(v) > 0.2
)
_noise = st.lists(st.floats(-0.3, 0.3), min_size=7, max_size=7)
_time = st.floats(0.0, 5.0)
_offset = st.lists(st.floats(-0.05, 0.05), min_size=3, max_size=3)


def _check_state_properties(c, q, dq, t):
    st_ = c.state(q, dq, t)
    np.testing.assert_allclose(st_.A @ st_.J, 0.0, atol=1e-12)
    np.testing.assert_allclose(st_.A @ st_.v + st_.phi_t, 0.0, atol=1e-12)
    np.testing.assert_allclose(c.jacobian(q, t), fd_jacobian(c, q, t), atol=1e-8)
    # d/dt (A J) = 0 along the motion: Ȧ J + A J̇ = 0
    np.testing.assert_allclose(st_.values.A_dot @ st_.J + st_.A @ st_.J_dot, 0.0, atol=1e-10)
    part = c.partition
    q1 = q[part.q1]
    q2 = c.psi(q1, t, q2_guess=q[part.q2])
    assert np.abs(c.value(part.join(q1, q2), t)).max() <= 1e-12


@settings(max_examples=25, deadline=None)
@given(normal=_vec3, noise=_noise, t=_time, lp=_offset)
def test_random_planes(panda, normal, noise, t, lp):
    q = PANDA_Q0 + np.array(noise)
    p = _contact(panda, "panda_hand", q, np.array(lp))
    n = _unit(normal)
    c = PlaneConstraint(
        panda,
        "panda_hand",
        n,
        n @ p - 0.01 * np.sin(2 * t),
        motion=Sinusoid(0.0, 0.01, 2.0),
        local_point=lp,
        reference_q=q,
    )
    _check_state_properties(c, q, np.cos(np.arange(7.0) + t), t)


@settings(max_examples=25, deadline=None)
@given(direction=_vec3, noise=_noise, t=_time)
def test_random_lines(panda, direction, noise, t):
    q = PANDA_Q0 + np.array(noise)
    p = panda.frame_position(q, "panda_hand")
    c = LineConstraint(panda, "panda_hand", p, direction, reference_q=q)
    _check_state_properties(c, q, np.sin(np.arange(7.0) - t), t)


@settings(max_examples=25, deadline=None)
@given(direction=_vec3, radius=st.floats(0.1, 1.0), noise=_noise, t=_time)
def test_random_spheres(panda, direction, radius, noise, t):
    q = PANDA_Q0 + np.array(noise)
    p = panda.frame_position(q, "panda_hand")
    center = p - radius * _unit(direction) - np.array([0.01, 0.0, -0.01]) * np.sin(t)
    motion = Sinusoid(0.0, [0.01, 0.0, -0.01], 1.0)
    c = SphereConstraint(panda, "panda_hand", center, radius, motion=motion, reference_q=q)
    _check_state_properties(c, q, np.cos(2 * np.arange(7.0) + t), t)
