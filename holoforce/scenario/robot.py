"""``[robot]``: the nominal robot, the one the controller knows, and its parameterisation."""

from __future__ import annotations

from dataclasses import dataclass

from ..robot.robot import BASES
from .fields import Part, choice, key, number, numbers, part, string, strings

#: Regressor parameterisations (``[robot.parameterization] kind``).
PARAMETERIZATIONS = ("paper_two_link", "standard", "base")

#: How joint friction enters the regressor (``standard`` and ``base``).
FRICTION_MODELS = ("joint", "shared", "none")


@dataclass(frozen=True, kw_only=True)
class ParameterizationSpec(Part):
    """``[robot.parameterization]``: Y(q, q̇, u, u̇) and θ of the nominal model.

    ``paper_two_link`` is the paper's six-parameter model of its two-link arm (θ scaled by the
    nominal factor κ); ``standard`` the ten inertial parameters per body (plus friction
    columns); ``base`` its identifiable base parameters. ``coulomb_band`` ε > 0 replaces
    the Coulomb columns sign(q̇ᵢ) of any of them by sat(q̇ᵢ/ε) (holoforce.robot.parameters).
    """

    kind: str = key(choice(PARAMETERIZATIONS), "standard", "the regressor")
    kappa: float = key(number(positive=True), 0.8, "paper_two_link: the nominal factor κ")
    theta: list | None = key(numbers(), None, "paper_two_link: θ of the nominal model")
    friction: str = key(choice(FRICTION_MODELS), "joint", "standard/base: friction columns")
    coulomb_band: float = key(
        number(nonneg=True),
        0.0,
        "the Coulomb columns' band ε (rad/s): sat(q̇/ε) = clip(q̇/ε, −1, 1); 0 keeps sign(q̇)",
    )


@dataclass(frozen=True, kw_only=True)
class RobotSpec(Part):
    """``[robot]``: a URDF path, a name in the project's ``urdf/``, or an example-robot-data
    name."""

    model: str = key(string(), doc="the robot", required=True)
    lock: list | None = key(strings(), None, "joint names to lock")
    package_dirs: list | None = key(
        strings(), None, "folders that hold the URDF's package:// meshes (relative: to the file)"
    )
    base: str = key(
        choice(BASES),
        "auto",
        "fixed: bolt a floating-base example robot (a quadruped, a humanoid) to the world; "
        "auto refuses one",
    )
    parameterization: ParameterizationSpec = part(ParameterizationSpec)
