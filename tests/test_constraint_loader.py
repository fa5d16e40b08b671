"""Constraint definitions in constraints/*.toml: the shipped files, overrides and every error."""

import numpy as np
import pytest

from holoforce.constraints import (
    LineConstraint,
    PlaneConstraint,
    SphereConstraint,
    available_constraints,
    constraint_path,
    load_constraint,
)
from holoforce.exceptions import ConstraintDefinitionError, UnknownConstraintError
from holoforce.robot import PROJECT_URDF_DIR, Robot

SHIPPED = {
    "paper_vertical_line": ("paper_two_link", PlaneConstraint),
    "panda_tilted_moving_plane": ("panda", PlaneConstraint),
    "panda_line": ("panda", LineConstraint),
    "ur5_sphere": ("ur5", SphereConstraint),
}


def test_available_constraints_lists_the_shipped_files():
    assert set(SHIPPED) <= set(available_constraints())
    assert constraint_path("panda_line").name == "panda_line.toml"


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_files_load_and_are_usable_at_their_reference(robots, name):
    robot_name, kind = SHIPPED[name]
    u = load_constraint(name, robots[robot_name])
    assert type(u.nominal) is kind and type(u.true) is kind
    assert u.name == name and u.meta["source"].endswith(f"{name}.toml")
    for c in (u.nominal, u.true):
        q = c.reference_q
        part = c.partition
        # ψ exists near the reference and the partition is well-conditioned there
        q2 = c.psi(q[part.q1], 0.0, q2_guess=q[part.q2])
        assert np.abs(q2 - q[part.q2]).max() < 0.1
        qm = part.join(q[part.q1], q2)
        assert np.abs(c.value(qm, 0.0)).max() <= 1e-12
        assert c.state(qm, None, 0.0).A2_cond < 20
        assert c.surface(0.0) is not None and c.frame is not None
    assert np.abs(u.nominal.value(u.nominal.reference_q, 0.0)).max() < 1e-3  # on the surface


def test_the_paper_file(robots):
    u = load_constraint("paper_vertical_line", robots["paper_two_link"])
    assert u.nominal.motion is None and u.nominal.offset == 1.0
    assert u.true.robot.name != "paper_two_link"  # the perturbed arm, l1 = 0.95
    q = np.array([0.6, 0.7])
    np.testing.assert_allclose(
        u.true.value(q, 0.5),
        [0.95 * np.cos(0.6) + np.cos(1.3) - 1 - 0.01 * np.sin(1.5)],
        atol=1e-12,
    )
    assert u.partition.q2.tolist() == [1]


def test_the_panda_plane_deltas(robots):
    u = load_constraint("panda_tilted_moving_plane", robots["panda"])
    nom, true = u.nominal, u.true
    assert np.degrees(np.arccos(nom.normal[2])) == pytest.approx(12.0)
    assert np.degrees(np.arccos(true.normal[2])) == pytest.approx(14.0)
    assert nom.motion is not None and true.motion is not None
    # +1 cm along the normal at the (tilt-invariant) reference contact point
    q = nom.reference_q
    assert true.value(q, 0.0)[0] - nom.value(q, 0.0)[0] == pytest.approx(-0.01, abs=1e-9)


def test_true_robot_argument_and_overrides(robots):
    paper = robots["paper_two_link"]
    u = load_constraint("paper_vertical_line", paper, true_robot=paper)
    assert u.true.robot is paper  # [uncertainty.robot] ignored when the plant's robot is given
    q = np.array([0.6, 0.7])
    o = load_constraint(
        "paper_vertical_line",
        paper,
        true_robot=paper,
        overrides={"uncertainty.motion.amplitude": 0.02, "nominal.offset": 1.1},
    )
    assert o.nominal.value(q, 0.0)[0] == pytest.approx(u.nominal.value(q, 0.0)[0] - 0.1)
    assert o.delta_phi(q, np.pi / 6)[0] == pytest.approx(-0.02)
    assert o.meta["definition"]["uncertainty"]["motion"]["amplitude"] == 0.02
    new = load_constraint(
        "panda_tilted_moving_plane", robots["panda"], overrides={"uncertainty.tilt_deg": 0.0}
    )
    np.testing.assert_allclose(new.true.normal, new.nominal.normal)
    # NumPy values (as a sweep produces them) are accepted
    arr = load_constraint(
        "panda_tilted_moving_plane",
        robots["panda"],
        overrides={
            "uncertainty.offset": np.float64(0.02),
            "uncertainty.tilt_deg": np.int64(0),
            "nominal.point": np.zeros(3),
        },
    )
    assert arr.nominal.offset == 0.0
    assert arr.delta_phi(arr.nominal.reference_q, 0.0)[0] == pytest.approx(-0.02, abs=1e-9)


def _write(tmp_path, text, name="c.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


BASE = """
kind = "plane"
frame = "ee"
reference_q = [0.524, 0.913]
[nominal]
normal = [1.0, 0.0, 0.0]
offset = 1.0
"""


@pytest.mark.parametrize(
    "text, key, expected",
    [
        ("colour = 'red'\n" + BASE, "'colour'", "expected one of description"),
        (BASE + "colour = 'red'\n", "'nominal.colour'", "expected one of normal"),
        (BASE.replace('kind = "plane"', 'kind = "torus"'), "'kind'", "one of"),
        (BASE.replace('frame = "ee"', 'frame = "hand"'), "'frame'", "frame of robot"),
        (BASE.replace('frame = "ee"', "frame = 3"), "'frame'", "a string"),
        (BASE.replace("[1.0, 0.0, 0.0]", "[0.0, 0.0, 0.0]"), "'nominal.normal'", "singular"),
        (BASE.replace("[1.0, 0.0, 0.0]", "[1.0, 0.0]"), "'nominal.normal'", "3 numbers"),
        (BASE.replace("offset = 1.0", 'offset = "one"'), "'nominal.offset'", "a number"),
        (BASE.replace("offset = 1.0", "offset = true"), "'nominal.offset'", "a number"),
        (BASE.replace("offset = 1.0", ""), "'nominal.offset'", "exactly one of"),
        (BASE + "radius = 1.0\n", "'nominal.radius'", "unknown key"),
        (BASE.replace("[0.524, 0.913]", "[0.5]"), "'reference_q'", "2 numbers"),
        (BASE + "[x]\ny = 1\n", "unknown key 'x'", "expected one of"),
        ('partition = ["joint7"]\n' + BASE, "'partition'", "joint names"),
        ('partition = ["joint1", "joint2"]\n' + BASE, "'partition'", "m = 1"),
        (BASE.split("[nominal]")[0] + "nominal = 3\n", "'nominal'", "a table"),
        ('kind = "plane"\nframe = "ee"\n', "'nominal'", "missing"),
        (BASE + "[uncertainty]\ntilt = 2.0\n", "'uncertainty.tilt'", "unknown key"),
        (BASE + "[uncertainty]\ntilt_axis = [0, 1, 0]\n", "'uncertainty.tilt_deg'", "tilt angle"),
        (
            BASE + "[uncertainty]\ntilt_deg = 1\ntilt_axis = [1, 0, 0]\n",
            "'uncertainty'",
            "parallel",
        ),
        (BASE + "[uncertainty.motion]\nkind = 'square'\n", "'uncertainty.motion'", "signal"),
        (BASE + "[uncertainty]\nmotion = [0.1, 0.2]\n", "'uncertainty.motion'", "size 1"),
        (
            BASE + "[uncertainty.robot]\nlink_lengths = { joint9 = 0.9 }\n",
            "'uncertainty.robot.link_lengths.joint9'",
            "a joint of robot",
        ),
        (BASE + "[uncertainty.robot]\nlength = 0.9\n", "'uncertainty.robot.length'", "unknown key"),
        (
            BASE + "[uncertainty.robot]\nlink_lengths = { joint2 = -1.0 }\n",
            "'uncertainty.robot'",
            "positive",
        ),
    ],
)
def test_bad_files_name_the_file_the_key_and_what_was_expected(
    robots, tmp_path, text, key, expected
):
    path = _write(tmp_path, text)
    with pytest.raises(ConstraintDefinitionError) as err:
        load_constraint(path, robots["paper_two_link"])
    msg = str(err.value)
    assert str(path) in msg and key in msg and expected in msg, msg


def test_bad_sphere_and_line_definitions(robots, tmp_path):
    sphere = """
kind = "sphere"
frame = "tool0"
[nominal]
center = [0.5, 0.1, 0.2]
radius = -0.1
"""
    with pytest.raises(ConstraintDefinitionError, match=r"'nominal.radius'.*positive"):
        load_constraint(_write(tmp_path, sphere), robots["ur5"])
    tilted = sphere.replace("-0.1", "0.2") + "[uncertainty]\ntilt_deg = 2.0\n"
    with pytest.raises(ConstraintDefinitionError, match=r"unknown key 'uncertainty.tilt_deg'"):
        load_constraint(_write(tmp_path, tilted), robots["ur5"])
    line = """
kind = "line"
frame = "panda_hand"
[nominal]
point = [0.3, 0.0, 0.5]
direction = [0.0, 0.0, 0.0]
"""
    with pytest.raises(ConstraintDefinitionError, match=r"'nominal.direction'.*singular"):
        load_constraint(_write(tmp_path, line), robots["panda"])


def test_joint_linear_definition(robots, tmp_path):
    text = """
kind = "joint_linear"
[nominal]
matrix = [[1.0, -1.0]]
value = [0.2]
[uncertainty]
offset = [0.01]
"""
    u = load_constraint(_write(tmp_path, text), robots["paper_two_link"])
    assert u.delta_phi(np.zeros(2), 0.0)[0] == pytest.approx(-0.01)
    with pytest.raises(ConstraintDefinitionError, match=r"'frame'.*joint space"):
        load_constraint(_write(tmp_path, 'frame = "ee"\n' + text), robots["paper_two_link"])
    with pytest.raises(ConstraintDefinitionError, match=r"'nominal.matrix'"):
        load_constraint(
            _write(tmp_path, text.replace("[[1.0, -1.0]]", "[[1.0]]")), robots["paper_two_link"]
        )


def test_unknown_names_and_broken_files(robots, tmp_path):
    with pytest.raises(UnknownConstraintError, match="paper_vertical_line"):
        load_constraint("no_such_constraint", robots["panda"])
    with pytest.raises(UnknownConstraintError, match="not found"):
        load_constraint(tmp_path / "missing.toml", robots["panda"])
    with pytest.raises(ConstraintDefinitionError, match="not valid TOML"):
        load_constraint(_write(tmp_path, "kind = \n"), robots["panda"])
    with pytest.raises(ConstraintDefinitionError, match=r"frame of robot 'panda'.*paper_two_link"):
        load_constraint("paper_vertical_line", robots["panda"])


def test_bad_overrides(robots):
    with pytest.raises(ConstraintDefinitionError, match="not a table"):
        load_constraint("paper_vertical_line", robots["paper_two_link"], overrides={"kind.sub": 1})
    with pytest.raises(ConstraintDefinitionError, match="dotted key"):
        load_constraint("paper_vertical_line", robots["paper_two_link"], overrides={"a..b": 1})
    with pytest.raises(ConstraintDefinitionError, match=r"unknown key 'nominal.colour'"):
        load_constraint(
            "paper_vertical_line", robots["paper_two_link"], overrides={"nominal.colour": 1}
        )


def test_a_robot_with_a_continuous_joint_has_one_coordinate_per_joint(tmp_path):
    text = (PROJECT_URDF_DIR / "paper_two_link.urdf").read_text()
    path = tmp_path / "paper_continuous.urdf"
    path.write_text(text.replace('type="revolute"', 'type="continuous"'))
    robot = Robot.load(path)
    u = load_constraint("paper_vertical_line", robot)  # reference_q: 2 numbers, 2 joints
    np.testing.assert_array_equal(u.nominal.reference_q, [0.524, 0.913])
    with pytest.raises(ConstraintDefinitionError, match=r"a list of 2 numbers .*has 2 joints"):
        load_constraint("paper_vertical_line", robot, overrides={"reference_q": [0.5, 0.9, 0.1]})
