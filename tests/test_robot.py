"""Robot: loading, dynamics properties (Property 3, Christoffel C), friction, bad input."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from holoforce.exceptions import (
    DimensionError,
    FloatingBaseError,
    MalformedURDFError,
    NonFiniteError,
    RobotModelError,
    UnknownFrameError,
    UnknownJointError,
    UnknownRobotError,
    URDFNotFoundError,
)
from holoforce.robot import PROJECT_URDF_DIR, Robot, project_robot_names

ROBOTS = ("panda", "ur5", "paper_two_link")


def random_state(robot: Robot, rng: np.random.Generator):
    return robot.random_configuration(rng), rng.normal(0.0, 1.5, robot.nv)


def mass_matrix_rate(robot: Robot, q, dq) -> np.ndarray:
    """Ṁ = Σ_k ∂M/∂q_k q̇_k from Pinocchio's RNEA derivatives at v = 0.

    ∂τ/∂q at (q, 0, a) is ∂(M(q)a)/∂q + ∂g/∂q, so column k of Ṁ is
    [∂τ/∂q(q, 0, e_k) − ∂τ/∂q(q, 0, 0)] q̇.
    """
    model, data = robot.model, robot.model.createData()
    zero = np.zeros(robot.nv)
    base = pin.computeRNEADerivatives(model, data, q, zero, zero)[0].copy()
    Mdot = np.empty((robot.nv, robot.nv))
    for k in range(robot.nv):
        e = np.zeros(robot.nv)
        e[k] = 1.0
        Mdot[:, k] = (pin.computeRNEADerivatives(model, data, q, zero, e)[0] - base) @ dq
    return Mdot


# --- loading ---------------------------------------------------------------------------------


def test_project_robot_is_listed_and_loads_by_name_and_path():
    assert "paper_two_link" in project_robot_names()
    by_name = Robot.load("paper_two_link")
    by_path = Robot.load(PROJECT_URDF_DIR / "paper_two_link.urdf")
    assert by_name.nq == by_path.nq == by_name.nv == 2
    assert by_name.joint_names == ["joint1", "joint2"]
    assert "ee" in by_name.frame_names


def test_panda_is_a_seven_dof_arm_with_locked_fingers(robots):
    panda = robots["panda"]
    assert panda.nq == panda.nv == 7
    assert panda.locked_joints == ("panda_finger_joint1", "panda_finger_joint2")
    assert robots["ur5"].nq == 6


# --- dynamics ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ROBOTS)
def test_mass_matrix_is_symmetric_positive_definite(robots, name):
    robot = robots[name]
    rng = np.random.default_rng(1)
    for _ in range(10):
        M = robot.mass_matrix(robot.random_configuration(rng))
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0.0


@pytest.mark.parametrize("name", ROBOTS)
def test_mass_matrix_is_crbas_upper_triangle_and_the_rneas_columns(robots, name):
    import pinocchio as pin

    robot = robots[name]
    rng = np.random.default_rng(2)
    for _ in range(5):
        q = robot.random_configuration(rng)
        M = robot.mass_matrix(q)
        upper = np.triu_indices(robot.nv)
        np.testing.assert_array_equal(M[upper], pin.crba(robot.model, robot.model.createData(),
                                                         q)[upper])  # fmt: skip
        g = robot.gravity(q)
        for i, e in enumerate(np.eye(robot.nv)):  # M e_i = RNEA(q, 0, e_i) − g(q)
            column = robot.inverse_dynamics(q, np.zeros(robot.nv), e) - g
            np.testing.assert_allclose(M[:, i], column, rtol=0, atol=1e-12 * (1 + abs(M).max()))


@pytest.mark.parametrize("name", ROBOTS)
def test_mass_matrix_rate_is_right(robots, name):
    """The Ṁ used below agrees with a five-point central difference of M along q̇."""
    robot = robots[name]
    rng = np.random.default_rng(2)
    h = 1e-3  # truncation O(h⁴) ≈ 1e-12, round-off ≈ eps·|M|/h ≈ 1e-12
    for _ in range(5):
        q, dq = random_state(robot, rng)
        M = [robot.mass_matrix(q + k * h * dq) for k in (-2, -1, 1, 2)]
        fd = (M[0] - 8 * M[1] + 8 * M[2] - M[3]) / (12 * h)
        np.testing.assert_allclose(mass_matrix_rate(robot, q, dq), fd, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", ROBOTS)
def test_mdot_minus_2c_is_skew_symmetric(robots, name):
    robot = robots[name]
    rng = np.random.default_rng(3)
    for _ in range(10):
        q, dq = random_state(robot, rng)
        S = mass_matrix_rate(robot, q, dq) - 2.0 * robot.coriolis_matrix(q, dq)
        np.testing.assert_allclose(S + S.T, 0.0, rtol=0, atol=1e-10)
        p = rng.normal(size=robot.nv)
        assert abs(p @ S @ p) < 1e-10


@pytest.mark.parametrize("name", ROBOTS)
def test_coriolis_is_symmetric_bilinear(robots, name):
    """C(q, a) b = C(q, b) a, and C(q, q̇) q̇ + g = the RNEA bias."""
    robot = robots[name]
    rng = np.random.default_rng(4)
    for _ in range(10):
        q = robot.random_configuration(rng)
        a, b = rng.normal(size=(2, robot.nv))
        np.testing.assert_allclose(
            robot.coriolis_matrix(q, a) @ b, robot.coriolis_matrix(q, b) @ a, rtol=0, atol=1e-10
        )
        np.testing.assert_allclose(
            robot.coriolis_matrix(q, a) @ a + robot.gravity(q), robot.bias(q, a), atol=1e-10
        )


def test_friction_is_viscous_plus_coulomb(robots):
    panda = robots["panda"]
    dq = np.array([1.0, -2.0, 0.0, 0.5, -0.1, 3.0, -1.0])
    expected = panda.model.damping * dq + panda.model.friction * np.sign(dq)
    np.testing.assert_array_equal(panda.friction(dq), expected)
    assert np.any(panda.model.damping > 0)
    custom = Robot(pin.Model(panda.model), name="coulomb")
    custom.model.friction = np.full(7, 0.5)
    np.testing.assert_allclose(custom.friction(dq), expected + 0.5 * np.sign(dq), atol=0)
    np.testing.assert_array_equal(robots["paper_two_link"].friction([3.0, -1.0]), [0.0, 0.0])


def test_regressor_and_parameters_on_robot(robots):
    arm = robots["paper_two_link"]
    q, dq, u, du = np.array([0.3, 0.9]), np.array([0.2, -0.5]), np.array([1.0, 2.0]), np.ones(2)
    tau = arm.mass_matrix(q) @ du + arm.coriolis_matrix(q, dq) @ u + arm.gravity(q)
    np.testing.assert_allclose(arm.regressor(q, dq, u, du) @ arm.parameters(), tau, atol=1e-12)


# --- bad input -------------------------------------------------------------------------------


def test_missing_file(tmp_path):
    missing = tmp_path / "nope.urdf"
    with pytest.raises(URDFNotFoundError, match=r"URDF file not found: .*nope\.urdf"):
        Robot.from_urdf(missing)
    with pytest.raises(URDFNotFoundError, match=r"nope\.urdf"):
        Robot.load(missing)


def test_malformed_urdf(tmp_path):
    broken = tmp_path / "broken.urdf"
    broken.write_text('<robot name="x"><link name="a"><joint name="j" type="revolute">')
    with pytest.raises(MalformedURDFError, match=r"cannot parse URDF .*broken\.urdf"):
        Robot.from_urdf(broken)


def test_urdf_without_movable_joint(tmp_path):
    static = tmp_path / "static.urdf"
    static.write_text('<robot name="s"><link name="a"/></robot>')
    with pytest.raises(MalformedURDFError, match="no movable joint"):
        Robot.from_urdf(static)


def test_unknown_robot_name_lists_valid_names():
    with pytest.raises(UnknownRobotError, match=r"unknown robot 'pandaa'") as info:
        Robot.load("pandaa")
    assert "'paper_two_link'" in str(info.value)
    assert "'panda'" in str(info.value)
    assert "'ur5'" in str(info.value)


def test_unknown_frame_lists_valid_frames(robots):
    arm = robots["paper_two_link"]
    with pytest.raises(UnknownFrameError, match=r"no frame 'tool'.*'ee'.*'link2'"):
        arm.frame_position(np.zeros(2), "tool")


def test_unknown_joint_lists_valid_joints(robots):
    with pytest.raises(UnknownJointError, match=r"no joint 'elbow'.*'joint1', 'joint2'"):
        robots["paper_two_link"].joint_id("elbow")
    with pytest.raises(UnknownJointError, match=r"cannot lock \['elbow'\].*'joint1'"):
        Robot.load("paper_two_link", lock=["elbow"])


@pytest.mark.parametrize(
    "call",
    [
        lambda r, q: r.mass_matrix(q),
        lambda r, q: r.gravity(q),
        lambda r, q: r.coriolis_matrix(q, np.zeros(2)),
        lambda r, q: r.frame_position(q, "ee"),
    ],
)
def test_wrong_sized_q(robots, call):
    with pytest.raises(DimensionError, match=r"^q must have shape \(2,\), got shape \(3,\)"):
        call(robots["paper_two_link"], np.zeros(3))


@pytest.mark.parametrize(
    "call",
    [
        lambda r, q: r.mass_matrix(q),
        lambda r, q: r.gravity(q),
        lambda r, q: r.frame_jacobian(q, "ee"),
    ],
)
def test_nan_q(robots, call):
    with pytest.raises(NonFiniteError, match=r"^q contains NaN"):
        call(robots["paper_two_link"], np.array([0.1, np.nan]))


def test_wrong_sized_dq(robots):
    with pytest.raises(DimensionError, match=r"^dq must have shape \(2,\)"):
        robots["paper_two_link"].friction(np.zeros(5))


# --- joint types and bases -------------------------------------------------------------------


def test_a_continuous_example_robot_loads_with_one_coordinate_per_joint():
    robot = Robot.load("double_pendulum_continuous")
    assert robot.nq == robot.nv == 2
    assert np.isinf(robot.model.upperPositionLimit).all()


@pytest.mark.parametrize("name", ["solo12", "anymal", "talos_reduced", "go2", "romeo"])
def test_a_floating_base_example_is_refused_unless_its_base_is_fixed_on_purpose(name):
    way_out = r'robot\.base = "fixed"'
    with pytest.raises(FloatingBaseError, match=rf"{name!r}.*floating base.*{way_out}"):
        Robot.load(name)
    fixed = Robot.load(name, base="fixed")
    assert fixed.nq == fixed.nv == len(fixed.joint_names) > 0


def test_fixed_base_examples_are_not_marked_floating():
    assert Robot.load("ur5").nq == 6
    assert Robot.load("talos_left_arm").nq == Robot.load("talos_left_arm", base="fixed").nq
    with pytest.raises(RobotModelError, match=r"base must be one of 'auto', 'fixed'"):
        Robot.load("ur5", base="floating")
