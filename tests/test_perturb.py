"""Perturbed URDFs: link lengths, joint offsets, masses, inertias, payloads; files; errors."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import yourdfpy

from holoforce.exceptions import (
    MalformedURDFError,
    RobotModelError,
    UnknownFrameError,
    UnknownJointError,
    URDFNotFoundError,
)
from holoforce.models import PaperTwoLinkParameterization, paper_theta
from holoforce.robot import PROJECT_URDF_DIR, Robot
from holoforce.robot.parameters import StandardParameterization
from holoforce.robot.perturb import perturb_urdf

G = 9.81


@pytest.fixture(scope="module")
def out_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("perturbed")


@pytest.fixture(scope="module")
def arm() -> Robot:
    return Robot.load("paper_two_link")


@pytest.fixture(scope="module")
def short_arm(arm, out_dir) -> Robot:
    return arm.perturbed(link_lengths={"joint2": 0.95}, out_dir=out_dir)


def paper_M(q, th):
    c2 = np.cos(q[1])
    return np.array([[th[0] + 2 * th[1] * c2, th[2] + th[1] * c2], [th[2] + th[1] * c2, th[2]]])


def paper_g(q, th):
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    return G * np.array([th[3] * c1 + th[2] * c12, th[2] * c12])


def states(n: int, seed: int, nv: int = 2):
    rng = np.random.default_rng(seed)
    return [tuple(rng.uniform(-np.pi, np.pi, (4, nv))) for _ in range(n)]


# --- the paper's uncertain link length -------------------------------------------------------


def test_short_link_moves_the_end_effector_by_the_length_change(arm, short_arm):
    np.testing.assert_allclose(
        short_arm.frame_position(np.zeros(2), "ee") - arm.frame_position(np.zeros(2), "ee"),
        [-0.05, 0.0, 0.0],
        rtol=0,
        atol=1e-12,
    )
    for q, *_ in states(20, seed=1):
        shift = short_arm.frame_position(q, "ee") - arm.frame_position(q, "ee")
        np.testing.assert_allclose(
            shift, -0.05 * np.array([np.cos(q[0]), 0.0, np.sin(q[0])]), rtol=0, atol=1e-12
        )


def test_short_link_gives_the_papers_true_theta(short_arm):
    th = paper_theta(l1=0.95)
    np.testing.assert_allclose(th[:4], [3.7075, 0.95, 1.0, 2.85], rtol=0, atol=1e-14)
    paper = PaperTwoLinkParameterization(kappa=1.0)
    standard = StandardParameterization(short_arm, friction="none")
    th0 = paper_theta(l1=0.95, viscous=0.0, coulomb=0.0)
    for q, dq, u, du in states(50, seed=2):
        np.testing.assert_allclose(short_arm.mass_matrix(q), paper_M(q, th), rtol=0, atol=1e-10)
        np.testing.assert_allclose(short_arm.gravity(q), paper_g(q, th), rtol=0, atol=1e-10)
        np.testing.assert_allclose(
            standard.regressor(q, dq, u, du) @ standard.parameters(),
            paper.regressor(q, dq, u, du) @ th0,
            rtol=0,
            atol=1e-10,
        )


def test_short_link_keeps_point_masses_at_the_link_ends(short_arm):
    np.testing.assert_allclose(short_arm.model.inertias[1].lever, [0.95, 0.0, 0.0], atol=1e-15)
    np.testing.assert_array_equal(short_arm.model.inertias[1].inertia, np.zeros((3, 3)))
    np.testing.assert_allclose(short_arm.model.inertias[2].lever, [1.0, 0.0, 0.0], atol=1e-15)
    assert short_arm.model.inertias[1].mass == 2.0


def test_short_link_stretches_the_link_visuals(short_arm):
    urdf = yourdfpy.URDF.load(str(short_arm.urdf_path), build_scene_graph=False, load_meshes=False)
    link1 = urdf.link_map["link1"]
    cylinder = next(v for v in link1.visuals if v.geometry.cylinder is not None)
    sphere = next(v for v in link1.visuals if v.geometry.sphere is not None)
    assert cylinder.geometry.cylinder.length == pytest.approx(0.95, abs=1e-15)
    np.testing.assert_allclose(cylinder.origin[:3, 3], [0.475, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(sphere.origin[:3, 3], [0.95, 0.0, 0.0], atol=1e-15)
    assert sphere.geometry.sphere.radius == 0.07
    link2 = urdf.link_map["link2"]  # untouched
    assert next(v for v in link2.visuals if v.geometry.cylinder).geometry.cylinder.length == 1.0
    assert len(short_arm.visual_model.geometryObjects) == 5


def test_payload_is_a_heavier_second_mass(arm, out_dir):
    heavy = arm.perturbed(payload=("link2", 0.5, [1.0, 0.0, 0.0]), out_dir=out_dir)
    th = paper_theta(m2=1.5)
    for q, *_ in states(10, seed=3):
        np.testing.assert_allclose(heavy.mass_matrix(q), paper_M(q, th), rtol=0, atol=1e-10)
        np.testing.assert_allclose(heavy.gravity(q), paper_g(q, th), rtol=0, atol=1e-10)


# --- Panda -----------------------------------------------------------------------------------


def test_panda_joint_offset_translates_the_hand(panda, out_dir):
    d = np.array([0.01, -0.02, 0.03])
    moved = panda.perturbed(joint_origin_offsets={"panda_joint4": d}, out_dir=out_dir)
    assert moved.nq == 7 and moved.locked_joints == panda.locked_joints
    rng = np.random.default_rng(4)
    for _ in range(10):
        q = panda.random_configuration(rng)
        shift = moved.frame_position(q, "panda_hand") - panda.frame_position(q, "panda_hand")
        # Everything after joint 4 is rigidly translated by d, expressed in panda_link3's frame.
        np.testing.assert_allclose(shift, panda.frame_rotation(q, "panda_link3") @ d, atol=1e-12)
        np.testing.assert_allclose(
            moved.frame_rotation(q, "panda_hand"), panda.frame_rotation(q, "panda_hand"), atol=1e-12
        )


def test_panda_scalar_offset_lengthens_along_the_origin(panda, out_dir):
    moved = panda.perturbed(joint_origin_offsets={"panda_joint4": 0.02}, out_dir=out_dir)
    jid = panda.joint_id("panda_joint4")
    t = panda.model.jointPlacements[jid].translation
    np.testing.assert_allclose(
        moved.model.jointPlacements[jid].translation - t, 0.02 * t / np.linalg.norm(t), atol=1e-15
    )


def test_no_change_reproduces_the_model(panda, out_dir):
    same = panda.perturbed(out_dir=out_dir)
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = panda.random_configuration(rng)
        np.testing.assert_allclose(same.mass_matrix(q), panda.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(same.gravity(q), panda.gravity(q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(same.parameters(), panda.parameters(), rtol=0, atol=1e-12)


def test_mass_scale_scales_the_ten_standard_parameters(panda, out_dir):
    all_heavier = panda.perturbed(mass_scale=1.1, out_dir=out_dir)
    theta, scaled = panda.parameters(), all_heavier.parameters()
    np.testing.assert_allclose(scaled[:70], 1.1 * theta[:70], rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(scaled[70:], theta[70:])  # friction untouched
    one = panda.perturbed(mass_scale={"panda_link3": 2.0}, out_dir=out_dir).parameters()
    body = slice(20, 30)  # panda_joint3's body is panda_link3
    np.testing.assert_allclose(one[body], 2.0 * theta[body], rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(np.delete(one, np.r_[body]), np.delete(theta, np.r_[body]))


def test_inertia_scale_keeps_mass_and_centre_of_mass(panda, out_dir):
    softer = panda.perturbed(inertia_scale={"panda_link2": 0.5}, out_dir=out_dir)
    before, after = panda.model.inertias[2], softer.model.inertias[2]
    assert after.mass == pytest.approx(before.mass, rel=1e-15)
    np.testing.assert_allclose(after.lever, before.lever, atol=1e-15)
    np.testing.assert_allclose(after.inertia, 0.5 * before.inertia, rtol=1e-12, atol=1e-15)


def test_payload_merges_into_the_link_inertia(panda, out_dir):
    com = np.array([0.0, 0.0, 0.1])
    loaded = panda.perturbed(payload=[("panda_link5", 0.3, com)], out_dir=out_dir)
    before, after = panda.model.inertias[5], loaded.model.inertias[5]
    assert after.mass == pytest.approx(before.mass + 0.3, rel=1e-15)
    # Pinocchio's joint frame of panda_joint5 is panda_link5's frame: first moments add up.
    np.testing.assert_allclose(
        after.mass * after.lever, before.mass * before.lever + 0.3 * com, rtol=0, atol=1e-14
    )


# --- files -----------------------------------------------------------------------------------


def test_same_request_same_file_and_no_temporaries(panda, out_dir):
    a = perturb_urdf(panda, mass_scale=1.05, out_dir=out_dir)
    b = perturb_urdf(panda.urdf_path, mass_scale=1.05, out_dir=out_dir)
    assert a == b and a.parent == out_dir and a.name.startswith("panda-")
    assert not [p for p in os.listdir(out_dir) if p.endswith(".tmp")]


def test_package_mesh_names_are_untouched(panda, out_dir):
    text = perturb_urdf(panda, mass_scale=1.2, out_dir=out_dir).read_text()
    assert 'filename="package://example-robot-data/robots/panda_description/meshes/' in text
    assert 'filename="/' not in text


def test_relative_mesh_names_become_absolute(tmp_path):
    urdf = tmp_path / "mesh_arm.urdf"
    urdf.write_text(
        PROJECT_URDF_DIR.joinpath("paper_two_link.urdf")
        .read_text()
        .replace('<sphere radius="0.07"/>', '<mesh filename="meshes/ball.stl"/>')
    )
    out = perturb_urdf(urdf, link_lengths={"joint2": 0.9}, out_dir=tmp_path / "out")
    assert f'filename="{(tmp_path / "meshes" / "ball.stl").resolve()}"' in out.read_text()


# --- errors ----------------------------------------------------------------------------------


def test_unknown_joint_lists_joints(arm, out_dir):
    with pytest.raises(
        UnknownJointError, match=r"no joint 'joint3'.*'ee_joint', 'joint1', 'joint2'"
    ):
        arm.perturbed(link_lengths={"joint3": 1.0}, out_dir=out_dir)
    with pytest.raises(UnknownJointError, match="'joint1'"):
        perturb_urdf(arm, joint_origin_offsets={"elbow": 0.1}, out_dir=out_dir)


def test_unknown_link_lists_links(arm, out_dir):
    with pytest.raises(UnknownFrameError, match=r"no link 'link3'.*'base_link', 'ee', 'link1'"):
        perturb_urdf(arm, mass_scale={"link3": 2.0}, out_dir=out_dir)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"mass_scale": -1.0}, r"mass_scale of 'link1' must be finite and positive, got -1\.0"),
        ({"inertia_scale": {"link1": float("nan")}}, r"inertia_scale of 'link1' .* got nan"),
        ({"link_lengths": {"joint2": 0.0}}, r"link length of 'joint2' must be .*positive"),
        ({"link_lengths": {"joint1": 1.0}}, r"joint 'joint1' has a zero origin offset"),
        ({"payload": ("link1", 0.0, [0, 0, 0])}, r"payload mass on 'link1' must be"),
        ({"payload": ("link1", 1.0, [0, 0])}, r"payload com on 'link1' must be a finite 3-vector"),
        ({"payload": [("link1", 1.0)]}, r"a payload is \(link, mass, com\)"),
        ({"joint_origin_offsets": {"joint2": [0.1, 0.2]}}, r"offset of joint 'joint2' must be"),
        ({"mass_scale": {"base_link": 2.0}}, r"link 'base_link' has no <inertial>"),
    ],
)
def test_bad_perturbations(arm, out_dir, changes, message):
    with pytest.raises(RobotModelError, match=message):
        perturb_urdf(arm, out_dir=out_dir, **changes)


def test_missing_and_malformed_sources(tmp_path):
    with pytest.raises(URDFNotFoundError, match=r"missing\.urdf"):
        perturb_urdf(tmp_path / "missing.urdf", out_dir=tmp_path)
    broken = tmp_path / "broken.urdf"
    broken.write_text('<robot name="b"><link name="a"/><joint name="j" type="revolute">')
    with pytest.raises(MalformedURDFError, match=r"broken\.urdf"):
        perturb_urdf(broken, mass_scale=2.0, out_dir=tmp_path / "out")


def test_robot_without_urdf_cannot_be_perturbed(arm):
    bare = Robot(arm.model, name="bare")
    with pytest.raises(RobotModelError, match="not built from a URDF"):
        bare.perturbed(mass_scale=2.0)


def test_the_cache_is_per_user_and_a_hand_edited_entry_is_rebuilt_with_a_note(
    arm, tmp_path, monkeypatch, caplog
):
    """#29 (2): the perturbed URDF cache lived in the shared temp folder and was reused by its
    name: a hand-edited file changed a run's RMS λ̃ with no message."""
    import logging

    from holoforce import cache

    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "cache"))
    path = perturb_urdf(arm, link_lengths={"joint2": 0.95})
    assert path.parent == tmp_path / "cache" / "perturbed_urdf"
    assert path.stem.split("-")[-1] == cache.content_key(path.read_bytes())
    good = path.read_bytes()
    path.write_bytes(good.replace(b'<mass value="2', b'<mass value="3'))  # a hand edit
    with caplog.at_level(logging.WARNING, logger="holoforce.cache"):
        again = perturb_urdf(arm, link_lengths={"joint2": 0.95})
    assert again == path and path.read_bytes() == good
    assert "is rebuilt: its content does not match its hash" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="holoforce.cache"):
        perturb_urdf(arm, link_lengths={"joint2": 0.95})
    assert caplog.text == ""  # a sound entry is reused quietly


# --- an answered request: no yourdfpy (#27) ----------------------------------------------------

_AGAIN = """
import sys
from holoforce.robot import Robot
from holoforce.robot.perturb import perturb_urdf
print(perturb_urdf(Robot.load("paper_two_link"), link_lengths={"joint2": 0.95}))
print("yourdfpy" in sys.modules)
"""


def test_an_answered_request_is_answered_without_yourdfpy(arm, tmp_path, monkeypatch):
    """#27: importing yourdfpy (and trimesh) was most of a short run's build; the request's
    entry names the file it made, which is returned when its bytes still match its name."""
    import subprocess
    import sys

    from holoforce import cache

    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "cache"))
    first = perturb_urdf(arm, link_lengths={"joint2": 0.95})
    done = subprocess.run([sys.executable, "-c", _AGAIN], capture_output=True, text=True,
                          check=True, timeout=120)  # fmt: skip
    path, imported = done.stdout.split()
    assert (Path(path), imported) == (first, "False")
    other = perturb_urdf(arm, link_lengths={"joint2": 0.9})  # another request, another file
    assert other != first and b"0.9" in other.read_bytes()


def test_an_edited_answer_or_request_entry_is_made_again(arm, tmp_path, monkeypatch, caplog):
    import logging

    from holoforce import cache
    from holoforce.robot.perturb import REQUEST_KIND

    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "cache"))
    path = perturb_urdf(arm, payload=("link2", 0.5, [0.1, 0, 0]))
    good = path.read_bytes()
    path.write_bytes(good.replace(b'<mass value="', b'<mass value="1'))  # a hand edit
    with caplog.at_level(logging.WARNING, logger="holoforce.cache"):
        assert perturb_urdf(arm, payload=("link2", 0.5, [0.1, 0, 0])) == path
    assert path.read_bytes() == good and "does not match its hash" in caplog.text
    (entry,) = (p for p in (tmp_path / "cache" / REQUEST_KIND).iterdir() if not p.suffix)
    entry.write_text("../elsewhere.urdf")  # a planted answer: refused, the URDF made again
    with caplog.at_level(logging.WARNING, logger="holoforce.cache"):
        assert perturb_urdf(arm, payload=("link2", 0.5, [0.1, 0, 0])) == path
    assert path.read_bytes() == good
    assert entry.read_text() == path.name  # rewritten with the true answer
