"""Joint types: continuous joints as revolute joints without limits; nq ≠ nv joints refused."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from holoforce.exceptions import MalformedURDFError, UnsupportedJointError
from holoforce.robot import Robot
from holoforce.robot.joints import one_coordinate_model

_INERTIAL = (
    '<inertial><origin xyz="{c} 0.02 0"/><mass value="{m}"/>'
    '<inertia ixx="0.01" iyy="0.02" izz="0.03" ixy="0.001" ixz="0" iyz="0.002"/></inertial>'
)
_VISUAL = '<visual><geometry><box size="0.1 0.05 0.05"/></geometry></visual>'


def _link(name: str, c: float, m: float) -> str:
    return f'<link name="{name}">{_INERTIAL.format(c=c, m=m)}{_VISUAL}</link>'


def urdf_text(j2: str = "continuous", j2_limit: str = "", extra: str = "") -> str:
    """Three joints: revolute z (limited), j2 of type ``j2`` about an unaligned axis, j3
    continuous about x, and a fixed tool frame."""
    return f"""<robot name="arm">
  <link name="base"/>
  {_link("l1", 0.3, 1.5)}{_link("l2", 0.2, 1.0)}{_link("l3", 0.1, 0.5)}
  <link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="50" velocity="3"/>
    <dynamics damping="0.3" friction="0.1"/></joint>
  <joint name="j2" type="{j2}"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.6 0 0.1" rpy="0.1 0.2 0.3"/><axis xyz="0 0.6 0.8"/>{j2_limit}
    <dynamics damping="0.2" friction="0.4"/></joint>
  <joint name="j3" type="continuous"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.4 0 0"/><axis xyz="1 0 0"/><limit effort="7" velocity="2"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="l3"/><child link="tool"/>
    <origin xyz="0.2 0.05 0"/></joint>
  {extra}
</robot>"""


@pytest.fixture
def continuous_urdf(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text(urdf_text())
    return path


def _rub_q(rub: pin.Model, theta: np.ndarray) -> np.ndarray:
    """The configuration of Pinocchio's RUB model (cos θ, sin θ per continuous joint)."""
    q = np.empty(rub.nq)
    for j in range(1, rub.njoints):
        i, k = rub.joints[j].idx_q, rub.joints[j].idx_v
        if rub.joints[j].nq == 2:
            q[i : i + 2] = np.cos(theta[k]), np.sin(theta[k])
        else:
            q[i] = theta[k]
    return q


def test_a_continuous_joint_is_a_revolute_joint_without_limits(continuous_urdf):
    robot = Robot.from_urdf(continuous_urdf)
    rub = pin.buildModelFromUrdf(str(continuous_urdf))  # Pinocchio's: nq = 5, nv = 3
    assert (rub.nq, rub.nv) == (5, 3)
    assert robot.nq == robot.nv == 3
    assert robot.joint_names == ["j1", "j2", "j3"]
    kinds = [robot.model.joints[j].shortname() for j in range(1, 4)]
    assert kinds == ["JointModelRZ", "JointModelRevoluteUnaligned", "JointModelRX"]
    np.testing.assert_allclose(robot.model.joints[2].extract().axis, [0.0, 0.6, 0.8])
    # limits: j1 as written; the continuous ones without position limits
    np.testing.assert_array_equal(robot.model.lowerPositionLimit, [-2.0, -np.inf, -np.inf])
    np.testing.assert_array_equal(robot.model.upperPositionLimit, [2.0, np.inf, np.inf])
    for name in ("effortLimit", "velocityLimit", "damping", "friction"):
        np.testing.assert_array_equal(getattr(robot.model, name), getattr(rub, name))
    assert robot.frame_names == [f.name for f in rub.frames]
    # the same dynamics and kinematics as Pinocchio's RUB model, at random states
    rng = np.random.default_rng(4)
    rub_data = rub.createData()
    tool = rub.getFrameId("tool")
    for _ in range(5):
        theta, dq = rng.uniform(-4, 4, 3), rng.normal(size=3)
        qr = _rub_q(rub, theta)
        np.testing.assert_allclose(
            robot.mass_matrix(theta), pin.crba(rub, rub_data, qr), rtol=1e-12, atol=1e-14
        )
        np.testing.assert_allclose(
            robot.bias(theta, dq), pin.nonLinearEffects(rub, rub_data, qr, dq), atol=1e-12
        )
        pin.framesForwardKinematics(rub, rub_data, qr)
        np.testing.assert_allclose(
            robot.frame_position(theta, "tool"), rub_data.oMf[tool].translation, atol=1e-13
        )
        np.testing.assert_allclose(
            robot.frame_jacobian(theta, "tool"),
            pin.computeFrameJacobian(rub, rub_data, qr, tool, pin.LOCAL_WORLD_ALIGNED),
            atol=1e-13,
        )


def test_the_regressor_holds_on_a_robot_with_continuous_joints(continuous_urdf):
    robot = Robot.from_urdf(continuous_urdf)
    rng = np.random.default_rng(5)
    theta = robot.parameters()
    for _ in range(3):
        q, dq, u, du = (rng.normal(size=3) for _ in range(4))
        expected = (
            robot.mass_matrix(q) @ du
            + robot.coriolis_matrix(q, dq) @ u
            + robot.gravity(q)
            + robot.friction(dq)
        )
        np.testing.assert_allclose(robot.regressor(q, dq, u, du) @ theta, expected, atol=1e-11)
    friction = ("j1.fv", "j2.fv", "j3.fv", "j1.fc", "j2.fc", "j3.fc")
    assert robot.parameterization.names[-6:] == friction


def test_continuous_joints_lock_perturb_and_draw(continuous_urdf, tmp_path):
    locked = Robot.from_urdf(continuous_urdf, lock=["j2"])
    assert locked.nq == locked.nv == 2 and locked.joint_names == ["j1", "j3"]
    assert locked.visual_model.ngeoms == 3
    assert Robot.from_urdf(continuous_urdf).visual_model.ngeoms == 3
    heavier = Robot.from_urdf(continuous_urdf).perturbed(mass_scale=1.5, out_dir=tmp_path)
    assert heavier.nq == heavier.nv == 3
    q = np.array([0.3, -0.4, 1.2])
    np.testing.assert_allclose(
        heavier.mass_matrix(q), 1.5 * Robot.from_urdf(continuous_urdf).mass_matrix(q)
    )


def test_a_model_without_unbounded_joints_is_returned_as_it_is():
    model = pin.buildModelFromUrdf(str(Robot.load("paper_two_link").urdf_path))
    assert one_coordinate_model(model) is model


@pytest.mark.parametrize(
    ("joint_type", "pinocchio"), [("floating", "FreeFlyer"), ("planar", "Planar")]
)
def test_joints_of_more_than_one_coordinate_are_refused_naming_the_joint(
    tmp_path, joint_type, pinocchio
):
    extra = (
        f'<link name="l4">{_INERTIAL.format(c=0.1, m=0.2)}</link>'
        f'<joint name="odd_joint" type="{joint_type}"><parent link="tool"/><child link="l4"/>'
        '<axis xyz="0 0 1"/></joint>'
    )
    path = tmp_path / "odd.urdf"
    path.write_text(urdf_text(extra=extra))
    with pytest.raises(UnsupportedJointError, match=rf"'odd_joint'.*{joint_type}.*{pinocchio}"):
        Robot.from_urdf(path)


def test_a_spherical_joint_of_a_hand_built_model_is_refused():
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    model.appendBodyToJoint(jid, pin.Inertia.Random(), pin.SE3.Identity())
    with pytest.raises(UnsupportedJointError, match=r"'ball'.*Spherical.*nq = 4, nv = 3"):
        Robot(model)


def test_a_model_with_pinocchios_unbounded_joints_is_refused_with_the_way_out(continuous_urdf):
    with pytest.raises(UnsupportedJointError, match=r"'j2'.*continuous.*one_coordinate_model"):
        Robot(pin.buildModelFromUrdf(str(continuous_urdf)))
    robot = Robot(one_coordinate_model(pin.buildModelFromUrdf(str(continuous_urdf))))
    assert robot.nq == robot.nv == 3


@pytest.mark.parametrize(
    ("limit", "match"),
    [
        ("", r"joint 'j2' is revolute without <limit>.*type=\"continuous\""),
        ('<limit lower="-1" upper="1" velocity="2"/>', r"joint 'j2'.*<limit> has no 'effort'"),
        ('<limit lower="-1" upper="1" effort="2"/>', r"joint 'j2'.*<limit> has no 'velocity'"),
        (
            '<limit lower="-inf" upper="1" effort="2" velocity="2"/>',
            r"joint 'j2'.*lower = '-inf' is not a finite number",
        ),
    ],
)
def test_a_revolute_joint_with_a_missing_or_bad_limit_is_named(tmp_path, limit, match):
    path = tmp_path / "arm.urdf"
    path.write_text(urdf_text(j2="revolute", j2_limit=limit))
    with pytest.raises(MalformedURDFError, match=rf"arm\.urdf.*{match}"):
        Robot.from_urdf(path)
