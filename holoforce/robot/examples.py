"""Locate the robots of the installed ``example-robot-data`` package.

Its Python loader exists only up to version 4.3.0, so the URDF files are found from the
package's installed file list (``importlib.metadata``), which works with every release.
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
        found.setdefault(urdf.stem, ExampleRobot(urdf.stem, urdf, root))
    for name, (rel, lock) in _ALIASES.items():
        path = root / rel
        if path.is_file():
            found[name] = ExampleRobot(name, path, root, lock)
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
