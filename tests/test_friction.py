"""Friction of the true plant: joint friction and friction on the constraint surface."""

import numpy as np
import pytest

from holoforce.constraints.loader import load_constraint
from holoforce.exceptions import SimulationError
from holoforce.robot import Configuration, Robot
from holoforce.simulation.friction import JointFriction, TangentialFriction, cartesian_normals


@pytest.fixture(scope="module")
def paper():
    robot = Robot.load("paper_two_link")
    uc = load_constraint("paper_vertical_line", robot)
    return uc.true.robot, uc.true


def test_joint_friction_is_the_papers_formula():
    rng = np.random.default_rng(0)
    fv, fc, fs, vs = [0.2, 0.3], [0.5, 0.1], [0.1, 0.2], [0.1, 0.3]
    f = JointFriction(2, fv, fc, fs, vs)
    for _ in range(20):
        dq = rng.normal(size=2)
        sgn = np.sign(dq)
        want = [
            fv[i] * dq[i] + fc[i] * sgn[i] + fs[i] * sgn[i] * np.exp(-abs(dq[i]) / vs[i])
            for i in range(2)
        ]
        np.testing.assert_allclose(f.torque(dq), want, rtol=0, atol=1e-15)


def test_sign_of_zero_is_zero_and_friction_resists():
    f = JointFriction(3, viscous=0.2, coulomb=0.5, stribeck_magnitude=0.1, stribeck_velocity=0.1)
    np.testing.assert_array_equal(f.torque(np.zeros(3)), np.zeros(3))
    dq = np.array([0.3, -2.0, 1e-9])
    assert np.all(f.torque(dq) * dq > 0)  # a term of F: positive power, it dissipates


def test_scalars_broadcast_and_zero_is_detected():
    f = JointFriction(4, viscous=0.2)
    np.testing.assert_array_equal(f.viscous, np.full(4, 0.2))
    assert not f.is_zero
    assert JointFriction(4).is_zero


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"viscous": -0.1}, "non-negative"),
        ({"coulomb": [0.1, 0.2, 0.3]}, "2 values"),
        ({"stribeck_magnitude": 0.1, "stribeck_velocity": 0.0}, "stribeck_velocity"),
        ({"viscous": float("nan")}, "finite"),
    ],
)
def test_bad_joint_friction(kwargs, match):
    with pytest.raises(SimulationError, match=match):
        JointFriction(2, **kwargs)


def _paper_jq(q, l1):
    s1, s12, c1, c12 = np.sin(q[0]), np.sin(q[0] + q[1]), np.cos(q[0]), np.cos(q[0] + q[1])
    return np.array([[-l1 * s1 - s12, -s12], [l1 * c1 + c12, c12]])


@pytest.mark.parametrize("direction", ["tangent", "normal"])
def test_tangential_friction_is_the_papers_term(paper, direction):
    """J_qᵀ[0; ϑ3 sign ẏ + ϑ4 ẏ] (tangent) or J_qᵀ[ϑ3 sign ẋ + ϑ4 ẋ; 0] (normal), l1 = 0.95."""
    robot, constraint = paper
    tf = TangentialFriction("ee", coulomb=0.2, viscous=0.1, direction=direction)
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = np.array([rng.uniform(0.2, 1.3), rng.uniform(0.3, 1.5)])
        dq = rng.normal(size=2)
        config = Configuration(robot, q, dq)
        A = constraint.evaluate(config, 0.3).A
        Jq = _paper_jq(q, 0.95)
        v = Jq @ dq  # paper (ẋ, ẏ)
        k = 1 if direction == "tangent" else 0
        force = np.zeros(2)
        force[k] = 0.2 * np.sign(v[k]) + 0.1 * v[k]
        np.testing.assert_allclose(tf.torque(config, A), Jq.T @ force, atol=1e-12)


def test_no_sliding_no_friction(paper):
    robot, constraint = paper
    q = np.array([0.6, 0.9])
    config = Configuration(robot, q, np.zeros(2))
    A = constraint.evaluate(config, 0.0).A
    tf = TangentialFriction("ee", coulomb=0.2, viscous=0.1)
    np.testing.assert_array_equal(tf.torque(config, A), np.zeros(2))


def test_panda_tangential_friction_opposes_sliding_in_the_plane():
    robot = Robot.load("panda")
    uc = load_constraint("panda_tilted_moving_plane", robot)
    c = uc.true
    tf = TangentialFriction(c.frame, coulomb=0.3, viscous=0.2, local_point=c.local_point)
    rng = np.random.default_rng(2)
    normal = c.normal / np.linalg.norm(c.normal)
    for _ in range(10):
        q = robot.random_configuration(rng) * 0.5
        dq = rng.normal(size=robot.nv)
        config = Configuration(robot, q, dq)
        A = c.evaluate(config, 0.2).A
        w, Jp = tf.sliding_velocity(config, A)
        assert abs(w @ normal) < 1e-10  # in the plane
        tangent = np.eye(3) - np.outer(normal, normal)
        np.testing.assert_allclose(w, tangent @ (Jp @ dq), atol=1e-10)
        assert dq @ tf.torque(config, A) > 0  # it dissipates


def test_cartesian_normals_recover_the_plane_normal():
    robot = Robot.load("panda")
    uc = load_constraint("panda_tilted_moving_plane", robot)
    c = uc.true
    q = robot.random_configuration(np.random.default_rng(3)) * 0.5
    config = Configuration(robot, q, None)
    A = c.evaluate(config, 0.0, need_rates=False).A
    Jp = TangentialFriction(c.frame, local_point=c.local_point).point_jacobian(config)
    N = cartesian_normals(Jp, A)
    np.testing.assert_allclose(N[0], c.normal, atol=1e-10)


def test_contact_point_jacobian_matches_finite_differences():
    robot = Robot.load("panda")
    lp = np.array([0.02, -0.01, 0.1])
    tf = TangentialFriction("panda_hand", local_point=lp)
    rng = np.random.default_rng(4)
    q = robot.random_configuration(rng) * 0.5

    def point(q):
        M = robot.frame_placement(q, "panda_hand")
        return M.translation + M.rotation @ lp

    Jp = tf.point_jacobian(Configuration(robot, q, None))
    h = 1e-6
    fd = np.column_stack(
        [(point(q + h * e) - point(q - h * e)) / (2 * h) for e in np.eye(robot.nq)]
    )
    np.testing.assert_allclose(Jp, fd, atol=1e-8)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"direction": "along_x"}, "direction"),
        ({"coulomb": -1.0}, "coulomb"),
        ({"coulomb": "0.5"}, "coulomb must be a number >= 0"),
        ({"viscous": float("nan")}, "viscous must be a number >= 0"),
        ({"local_point": [0, 0]}, "local_point"),
    ],
)
def test_bad_tangential_friction(kwargs, match):
    with pytest.raises(SimulationError, match=match):
        TangentialFriction("ee", **kwargs)


def test_a_given_normal_gives_the_least_squares_result(paper):
    robot, constraint = paper
    rng = np.random.default_rng(6)
    generic = TangentialFriction("ee", coulomb=0.2, viscous=0.1)
    fixed = TangentialFriction("ee", coulomb=0.2, viscous=0.1, normal=[2.0, 0.0, 0.0])
    for _ in range(5):
        q = np.array([rng.uniform(0.2, 1.3), rng.uniform(0.3, 1.5)])
        config = Configuration(robot, q, rng.normal(size=2))
        A = constraint.evaluate(config, 0.1).A
        np.testing.assert_allclose(fixed.torque(config, A), generic.torque(config, A), atol=1e-12)
    with pytest.raises(SimulationError, match="normal"):
        TangentialFriction("ee", normal=[0.0, 0.0, 0.0])


def test_public_read_only_coefficients():
    """has_stribeck, −1/v_s and has_offset: what the compiled plant reads (core_plant)."""
    f = JointFriction(3, coulomb=0.5, stribeck_magnitude=[0.1, 0.0, 0.2],
                      stribeck_velocity=[0.1, 0.0, 0.4])  # fmt: skip
    assert f.has_stribeck
    assert not JointFriction(3, coulomb=0.5).has_stribeck
    np.testing.assert_array_equal(f.neg_inv_stribeck_velocity, [-10.0, -1.0, -2.5])
    e = np.exp(np.abs([0.3, 0.0, -0.2]) * f.neg_inv_stribeck_velocity)
    np.testing.assert_allclose(e, np.exp(-np.abs([0.3, 0.0, -0.2]) / [0.1, 1.0, 0.4]),
                               rtol=1e-15)  # fmt: skip
    f.neg_inv_stribeck_velocity[0] = 7.0  # a copy: the friction is unchanged
    assert f.neg_inv_stribeck_velocity[0] == -10.0
    assert TangentialFriction("ee", 0.2, local_point=[0.0, 0.1, 0.0]).has_offset
    assert not TangentialFriction("ee", 0.2).has_offset
    for obj, name in ((f, "has_stribeck"), (f, "neg_inv_stribeck_velocity"),
                      (TangentialFriction("ee", 0.2), "has_offset")):  # fmt: skip
        with pytest.raises(AttributeError):
            setattr(obj, name, 0)


#: ϑ3, ϑ4 and ε of the boundary-layer tests.
TH3, TH4, EPS = 0.5, 0.2, 1e-3


def _at_ydot(robot, constraint, ydot: float, xdot: float = 0.0):
    """(config, A, J_q) of the paper's arm with the tool's velocity (ẋ, ẏ) (the paper's
    plane; w is ẏ along the wall, ‖w‖ = |ẏ| to round-off relative to ẏ)."""
    q = np.array([0.6, 0.9])
    Jq = _paper_jq(q, 0.95)
    config = Configuration(robot, q, np.linalg.solve(Jq, [xdot, ydot]))
    return config, constraint.evaluate(config, 0.3).A, Jq


@pytest.mark.parametrize(
    "ydot, force",
    [
        (3 * EPS, TH3 + TH4 * 3 * EPS),  # outside: ϑ3 sign ẏ + ϑ4 ẏ
        (-1.7, -TH3 - TH4 * 1.7),
        (EPS, TH3 + TH4 * EPS),  # at the edge: both laws agree
        (-EPS, -TH3 - TH4 * EPS),
        (0.4 * EPS, (TH3 / EPS + TH4) * 0.4 * EPS),  # inside: viscous-like of gain ϑ3/ε
        (-0.9 * EPS, -(TH3 / EPS + TH4) * 0.9 * EPS),
        (1e-20, (TH3 / EPS + TH4) * 1e-20),  # round-off at rest: no ±ϑ3 flip
        (0.0, 0.0),
    ],
)
def test_coulomb_band_values(paper, ydot, force):
    """J_qᵀ [0; ϑ3 ẏ / max(|ẏ|, ε) + ϑ4 ẏ] inside, at the edge of and outside the band."""
    robot, constraint = paper
    banded = TangentialFriction("ee", TH3, TH4, coulomb_band=EPS)
    config, A, Jq = _at_ydot(robot, constraint, ydot)
    w, _ = banded.sliding_velocity(config, A)
    np.testing.assert_allclose(np.linalg.norm(w), abs(ydot), rtol=1e-12, atol=0)
    ref = Jq.T @ np.array([0.0, force])
    np.testing.assert_allclose(banded.torque(config, A), ref, rtol=1e-10, atol=1e-22)
    if abs(ydot) > EPS:  # outside the band: exactly the unbanded law, bit for bit
        plain = TangentialFriction("ee", TH3, TH4)
        np.testing.assert_array_equal(banded.torque(config, A), plain.torque(config, A))


def test_coulomb_band_zero_is_the_discontinuous_law(paper):
    """ε = 0 (the default) is J_pᵀ (ϑ3 w/‖w‖ + ϑ4 w) to the bit, 0 at w = 0, and jumps by
    2ϑ3 across w = 0."""
    robot, constraint = paper
    default, zero = TangentialFriction("ee", TH3, TH4), TangentialFriction(
        "ee", TH3, TH4, coulomb_band=0
    )
    assert default.coulomb_band == 0.0 and zero.coulomb_band == 0.0
    for ydot in (0.7, -1e-3, 4e-4, 1e-20, -1e-20):
        config, A, _ = _at_ydot(robot, constraint, ydot, xdot=0.3)
        w, Jp = default.sliding_velocity(config, A)
        norm = np.sqrt(w @ w)
        want = Jp.T.dot((TH4 + TH3 / norm) * w)  # the law before the band, as it was written
        np.testing.assert_array_equal(default.torque(config, A), want)
        np.testing.assert_array_equal(zero.torque(config, A), want)
    config, A, _ = _at_ydot(robot, constraint, 0.0)
    np.testing.assert_array_equal(default.torque(config, A), np.zeros(2))
    up, down = (default.torque(*_at_ydot(robot, constraint, s * 1e-12)[:2]) for s in (1, -1))
    np.testing.assert_allclose(up - down, 2 * TH3 * _paper_jq([0.6, 0.9], 0.95)[1], rtol=1e-9)


@pytest.mark.parametrize("centre", [EPS, -EPS, 0.0, 0.3 * EPS])
def test_coulomb_band_is_continuous_in_w(paper, centre):
    """‖f(ẏ + δ) − f(ẏ − δ)‖ = O(δ) at the band's edges, at w = 0 and inside: at most the
    largest slope (ϑ3/ε + ϑ4) ‖J_q‖ times 2δ."""
    robot, constraint = paper
    banded = TangentialFriction("ee", TH3, TH4, coulomb_band=EPS)
    slope = (TH3 / EPS + TH4) * np.abs(_paper_jq([0.6, 0.9], 0.95)[1]).max()
    for delta in (1e-6, 1e-9, 1e-12):
        a, b = (banded.torque(*_at_ydot(robot, constraint, centre + s * delta)[:2])
                for s in (1, -1))  # fmt: skip
        assert np.abs(a - b).max() <= 2.0 * delta * slope * (1 + 1e-6)


def test_coulomb_band_in_three_dimensions():
    """The Panda on a tilted plane: inside the band f_t = J_pᵀ (ϑ3/ε + ϑ4) w along any w in
    the plane, outside it J_pᵀ (ϑ3 w/‖w‖ + ϑ4 w)."""
    robot = Robot.load("panda")
    c = load_constraint("panda_tilted_moving_plane", robot).true
    tf = TangentialFriction(c.frame, TH3, TH4, local_point=c.local_point, coulomb_band=EPS)
    rng = np.random.default_rng(7)
    for scale in (1e-5, 3e-4, 0.5):
        q = robot.random_configuration(rng) * 0.5
        config0 = Configuration(robot, q, rng.normal(size=robot.nv))
        A = c.evaluate(config0, 0.2).A
        w0, _ = tf.sliding_velocity(config0, A)
        dq = config0.dq * (scale / np.linalg.norm(w0))  # ‖w‖ = scale (w is linear in q̇)
        config = Configuration(robot, q, dq)
        w, Jp = tf.sliding_velocity(config, A)
        norm = np.linalg.norm(w)
        np.testing.assert_allclose(norm, scale, rtol=1e-12)
        gain = TH4 + (TH3 / EPS if norm < EPS else TH3 / norm)
        np.testing.assert_allclose(tf.torque(config, A), Jp.T @ (gain * w), rtol=1e-12)


@pytest.mark.parametrize(
    "band", [-1e-3, float("nan"), float("inf"), True, "1e-3", None, [1e-3]]
)
def test_bad_coulomb_band(band):
    with pytest.raises(SimulationError, match=r"coulomb_band must be a number >= 0"):
        TangentialFriction("ee", 0.5, coulomb_band=band)


def test_coulomb_band_accepts_numbers():
    for band in (0, 1e-3, np.float64(2e-3), np.int64(1)):
        assert TangentialFriction("ee", 0.5, coulomb_band=band).coulomb_band == float(band)
