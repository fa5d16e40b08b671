"""example-robot-data lookup: names, files, default locks, errors."""

from __future__ import annotations

import pytest

from holoforce.exceptions import UnknownRobotError
from holoforce.robot import Robot, example_names, find_example
from holoforce.robot.examples import robots_dir


def test_robots_dir_is_installed():
    assert robots_dir().is_dir()
    assert robots_dir().name == "robots"


@pytest.mark.parametrize("name", ["panda", "ur5", "double_pendulum"])
def test_known_examples_resolve_to_files(name):
    assert name in example_names()
    example = find_example(name)
    assert example.urdf.is_file()
    assert example.urdf.suffix == ".urdf"
    assert example.package_dir == robots_dir()


def test_unknown_example_lists_the_names():
    with pytest.raises(UnknownRobotError, match=r"unknown example robot 'not_a_robot'") as info:
        find_example("not_a_robot")
    message = str(info.value)
    assert "'panda'" in message and "'ur5'" in message


def test_from_example_locks_panda_fingers_by_default():
    assert Robot.from_example("panda").nq == 7
    assert Robot.from_example("panda", lock=[]).nq == 9


def test_from_example_ur5():
    ur5 = Robot.from_example("ur5")
    assert ur5.nq == ur5.nv == 6
    assert ur5.urdf_path == find_example("ur5").urdf
    assert "tool0" in ur5.frame_names


def test_example_visual_meshes_resolve():
    panda = Robot.from_example("panda")
    meshes = [g.meshPath for g in panda.visual_model.geometryObjects]
    assert meshes and all(path.startswith(str(robots_dir())) for path in meshes)
