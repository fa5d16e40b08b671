"""Locate the robots of the installed ``example-robot-data`` package.

Its Python loader exists only up to version 4.3.0, so the URDF files are found from the
package's installed file list (``importlib.metadata``), which works with every release.

Legged robots, humanoids and aerial robots have a *floating* base: their URDFs have no joint
between the world and the root link, and the loader adds a free-flyer joint. Loaded as they
are they would be bolted to the world, so :attr:`ExampleRobot.floating` marks them: the
description folders of the loader's ``free_flyer`` robots, and any folder whose SRDF gives a
value to the free flyer (``root_joint``).
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from ..exceptions import RobotModelError, UnknownRobotError, format_choices


@dataclass(frozen=True)
class ExampleRobot:
    """Where one example robot lives: its URDF file and the folder that resolves ``package://``."""

    name: str
    urdf: Path
    package_dir: Path
    #: Joints locked by default (e.g. the Panda's fingers, which make it a 7-DOF arm).
    default_lock: tuple[str, ...] = ()
    #: Whether the robot has a floating base (see the module docstring).
    floating: bool = False


# The loader's names for the common arms, as ``name: (relative urdf path, default locked joints)``.
_ALIASES: dict[str, tuple[str, tuple[str, ...]]] = {
    "panda": ("panda_description/urdf/panda.urdf", ()),
    "panda_collision": ("panda_description/urdf/panda_collision.urdf", ()),
    "ur3": ("ur_description/urdf/ur3_robot.urdf", ()),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", ()),
    "ur5_limited": ("ur_description/urdf/ur5_joint_limited_robot.urdf", ()),
    "ur5_gripper": ("ur_description/urdf/ur5_gripper.urdf", ()),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", ()),
    "double_pendulum": ("double_pendulum_description/urdf/double_pendulum.urdf", ()),
    "double_pendulum_simple": (
        "double_pendulum_description/urdf/double_pendulum_simple.urdf",
        (),
    ),
    "kinova": ("kinova_description/robots/kinova.urdf", ()),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", ()),
    "z1": ("z1_description/urdf/z1.urdf", ()),
    "so100": ("so_arm_description/urdf/so100.urdf", ()),
    "so101": ("so_arm_description/urdf/so101.urdf", ()),
    "asr_twodof": ("asr_twodof_description/urdf/TwoDofs.urdf", ()),
}

#: Description folders of floating-base robots (example-robot-data's ``free_flyer`` loaders:
#: quadrupeds, humanoids, aerial robots).
_FLOATING_PACKAGES = frozenset(
    {
        "a1_description",
        "alexander_description",
        "anymal_b_simple_description",
        "anymal_c_simple_description",
        "b1_description",
        "bolt_description",
        "borinot_description",
        "cassie_description",
        "centauro_description",
        "go1_description",
        "go2_description",
        "hector_description",
        "hextilt_description",
        "human_description",
        "hyq_description",
        "icub_description",
        "iris_description",
        "laikago_description",
        "quadruped_description",
        "romeo_description",
        "simple_humanoid_description",
        "solo_description",
        "talos_data",
    }
)

#: Fixed-base robots in those folders (the loader's ``free_flyer = False`` exceptions).
_FIXED_ROBOTS = frozenset({"talos_left_arm"})


def _floating(urdf: Path) -> bool:
    """Whether the robot of an example URDF has a floating base (module docstring)."""
    if urdf.stem in _FIXED_ROBOTS:
        return False
    package = urdf.parent.parent
    if package.name in _FLOATING_PACKAGES:
        return True
    return any('name="root_joint"' in srdf.read_text() for srdf in package.glob("srdf/*.srdf"))


@cache
def robots_dir() -> Path:
    """The ``robots/`` folder installed by example-robot-data."""
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError as exc:
        raise RobotModelError(
            "example-robot-data is not installed: pip install example-robot-data"
        ) from exc
    for f in files:
        parts = Path(str(f)).parts
        if "example-robot-data" in parts and "robots" in parts and str(f).endswith(".urdf"):
            located = Path(f.locate())
            idx = located.parts.index("robots")
            return Path(*located.parts[: idx + 1])
    raise RobotModelError("example-robot-data is installed but ships no URDF file")


@cache
def _catalogue() -> dict[str, ExampleRobot]:
    root = robots_dir()
    found: dict[str, ExampleRobot] = {}
    for urdf in sorted(root.glob("*/*/*.urdf")):
        found.setdefault(urdf.stem, ExampleRobot(urdf.stem, urdf, root, floating=_floating(urdf)))
    for name, (rel, lock) in _ALIASES.items():
        path = root / rel
        if path.is_file():
            found[name] = ExampleRobot(name, path, root, lock, floating=_floating(path))
    return found


def example_names() -> list[str]:
    """Names accepted by :func:`find_example`: loader aliases and every URDF stem."""
    return sorted(_catalogue())


def find_example(name: str) -> ExampleRobot:
    """Look up an example robot by name, or raise :class:`UnknownRobotError` listing them."""
    try:
        return _catalogue()[name]
    except KeyError:
        raise UnknownRobotError(
            f"unknown example robot {name!r}; example-robot-data has: "
            f"{format_choices(example_names(), limit=200)}"
        ) from None
