"""A URDF read before Pinocchio parses it: its size against the limits, finite inertials."""

from pathlib import Path

import pytest

from holoforce.exceptions import MalformedURDFError, ResourceLimitError, ScenarioError
from holoforce.robot import Robot

LINK = """  <link name="{name}"><inertial><origin xyz="{xyz}"/><mass value="{mass}"/>
    <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
"""
JOINT = """  <joint name="j{i}" type="revolute"><parent link="l{p}"/><child link="l{i}"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="10"/></joint>
"""


def chain(tmp_path, joints: int, *, mass="1", ixx="0.01", xyz="0 0 0.05", bad_link=None):
    parts = ['<?xml version="1.0"?>\n<robot name="chain">\n']
    parts.append(LINK.format(name="l0", xyz="0 0 0", mass="1", ixx="0.01"))
    for i in range(1, joints + 1):
        odd = i == bad_link
        parts.append(
            LINK.format(
                name=f"l{i}", xyz=xyz if odd else "0 0 0.05", mass=mass if odd else "1",
                ixx=ixx if odd else "0.01",
            )
        )
        parts.append(JOINT.format(i=i, p=i - 1))
    parts.append("</robot>\n")
    path = tmp_path / "chain.urdf"
    path.write_text("".join(parts))
    return path


def test_a_finite_chain_loads(tmp_path):
    assert Robot.load(chain(tmp_path, 3)).nq == 3


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("mass", "nan", "link 'l2': <mass value='nan'/>"),
        ("mass", "-1", "link 'l2': <mass value='-1'/>"),
        ("ixx", "inf", "link 'l2': <inertia ixx='inf'/>"),
        ("xyz", "0 nan 0", "link 'l2': <inertial><origin xyz='0 nan 0'/>"),
    ],
)
def test_a_non_finite_inertial_is_refused_naming_the_link(tmp_path, field, value, message):
    """#29 (9): Pinocchio takes <mass value="nan"/> as a massless link and the run exits 0."""
    path = chain(tmp_path, 3, bad_link=2, **{field: value})
    with pytest.raises(MalformedURDFError, match=r"chain\.urdf") as info:
        Robot.load(path)
    assert message in str(info.value)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('<origin xyz="0 0 0.1"/><axis', '<origin xyz="0 nan 0.1"/><axis', "<origin xyz="),
        ('<axis xyz="0 1 0"/>', '<axis xyz="0 inf 0"/>', "<axis xyz="),
    ],
)
def test_a_joint_origin_or_axis_that_is_not_finite_is_refused(tmp_path, old, new, message):
    path = chain(tmp_path, 2)
    path.write_text(path.read_text().replace(old, new, 1))
    with pytest.raises(MalformedURDFError, match="joint 'j1'") as info:
        Robot.load(path)
    assert message in str(info.value)


def test_a_robot_beyond_the_joint_limit_is_refused_before_it_is_parsed(tmp_path):
    """#29 (6): 300 joints took 12.4 GB for 3 steps; 5 000 links crashed Pinocchio's parser."""
    path = chain(tmp_path, 150)
    with pytest.raises(ResourceLimitError, match=r"150 movable joints.*max_joints = 100"):
        Robot.load(path)
    assert Robot.load(path, max_joints=200).nq == 150  # the limit is a knob


def test_a_robot_beyond_the_link_limit_is_refused_before_it_is_parsed(tmp_path):
    path = chain(tmp_path, 5000)
    with pytest.raises(ResourceLimitError, match=r"5001 links.*max_links = 1000"):
        Robot.load(path, max_joints=10_000)


def test_the_scenario_key_raises_the_limit(tmp_path):
    from holoforce.scenario import load_scenario
    from holoforce.simulation.simulate import nominal_problem

    urdf = chain(tmp_path, 120)
    text = (Path(__file__).resolve().parents[1] / "examples" / "paper_two_link.toml").read_text()
    scenario = tmp_path / "s.toml"
    scenario.write_text(text.replace('model = "paper_two_link"', f'model = "{urdf}"', 1))
    with pytest.raises(ScenarioError, match=r"simulation\.limits\.max_joints = 100"):
        nominal_problem(load_scenario(scenario))
    scn = load_scenario(scenario, overrides={"simulation.limits.max_joints": 200})
    with pytest.raises(ScenarioError, match="constraint") as info:  # past the robot: its φ
        nominal_problem(scn)
    assert "max_joints" not in str(info.value)
