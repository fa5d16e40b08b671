"""``[plant]``: how the true plant differs from the nominal model the controller knows.

The true robot is ``nominal.perturbed(**robot errors)``; on top of its rigid-body dynamics
come unstructured scalings of M, C, g, joint friction, friction on the constraint surface, a
disturbance added to F, sensor noise, and the initial state.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from .fields import (
    Check,
    Part,
    boolean,
    choice,
    either,
    integer,
    is_number,
    is_numbers,
    key,
    number,
    number_or_numbers,
    number_table,
    numbers,
    part,
    required_part,
    signal,
    string,
)


class FrictionModel(StrEnum):
    """Joint friction laws (``plant.friction.model``): the paper's sign(q̇) Coulomb law, or
    Karnopp stick-slip (holoforce.simulation.stiction)."""

    SIGN = "sign"
    STICK_SLIP = "stick_slip"


class SurfaceDirection(StrEnum):
    """Which direction surface friction opposes (``plant.tangential_friction.direction``)."""

    TANGENT = "tangent"
    NORMAL = "normal"


FRICTION_MODELS = tuple(FrictionModel)
DIRECTIONS = tuple(SurfaceDirection)

#: The engines of the true plant (``plant.engine``).
ENGINES = ("ideal", "mujoco")

#: MuJoCo's friction cones and integrators offered (``plant.mujoco.cone``, ``.integrator``).
MUJOCO_CONES = ("elliptic", "pyramidal")
MUJOCO_INTEGRATORS = ("euler", "implicitfast")

#: The keys of ``[plant]`` that make the true robot (``Robot.perturbed``).
ROBOT_ERRORS = ("link_lengths", "joint_origin_offsets", "mass_scale", "inertia_scale", "payload")


def _is_payload(item: Any) -> bool:
    return (
        isinstance(item, list | tuple) and len(item) == 3 and isinstance(item[0], str)
        and is_number(item[1]) and is_numbers(item[2]) and len(item[2]) == 3
    )  # fmt: skip


def _payloads(v: Any) -> bool:
    if _is_payload(v):
        return True
    return isinstance(v, list) and len(v) > 0 and all(_is_payload(x) for x in v)


_OFFSETS = Check(
    lambda v: isinstance(v, Mapping)
    and all(is_number(x) or (is_numbers(x) and len(x) == 3) for x in v.values()),
    "a table {joint = delta (m) or [dx, dy, dz]}",
)
_SCALE = either(number(positive=True), number_table("a table {link = scale}"))


_SCALING = Check(
    lambda v: is_number(v) and v > -1.0,
    "a number > -1 (the true term is (1 + a) times the robot's)",
)


@dataclass(frozen=True, kw_only=True)
class UnstructuredSpec(Part):
    """``[plant.unstructured]``: M, C, g of the true plant scaled by (1 + a)."""

    mass: float = key(_SCALING, 0.0, "a of M")
    coriolis: float = key(_SCALING, 0.0, "a of C")
    gravity: float = key(_SCALING, 0.0, "a of g")


@dataclass(frozen=True, kw_only=True)
class FrictionSpec(Part):
    """``[plant.friction]``: joint friction F(q̇) (numbers, or one per joint): the friction
    record, the one home of its defaults and checks
    (:class:`~holoforce.simulation.friction.JointFriction` is built from it; its resolved
    form has one value per joint)."""

    viscous: Any = key(number_or_numbers(nonneg=True), 0.0, "N·m·s/rad")
    coulomb: Any = key(number_or_numbers(nonneg=True), 0.0, "N·m")
    stribeck_magnitude: Any = key(number_or_numbers(nonneg=True), 0.0, "N·m")
    stribeck_velocity: Any = key(number_or_numbers(nonneg=True), 1.0, "rad/s")
    model: FrictionModel = key(
        choice(FrictionModel), FrictionModel.SIGN,
        "the dry friction: sign(q̇) (the paper's) or Karnopp stick-slip",
    )  # fmt: skip
    stick_velocity: float = key(
        number(positive=True), 0.01,
        "rad/s: the stick-slip band |q̇| < v_th (above h·F_c/I of the lightest joint)",
    )  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class TangentialFrictionSpec(Part):
    """``[plant.tangential_friction]``: friction of the contact point on the true surface
    (the record :class:`~holoforce.simulation.friction.TangentialFriction` is built from)."""

    coulomb: float = key(number(nonneg=True), 0.0, "μ (force per unit normal force)")
    viscous: float = key(number(nonneg=True), 0.0, "N·s/m")
    direction: SurfaceDirection = key(
        choice(SurfaceDirection), SurfaceDirection.TANGENT, "what it opposes"
    )
    frame: str | None = key(string(), None, "the contact frame (default: the constraint's)")
    local_point: list | None = key(numbers(3), None, "the point in that frame (m)")
    coulomb_band: float = key(
        number(nonneg=True), 0.0,
        "m/s: the Coulomb part ϑ3 w/max(‖w‖, ε), viscous-like inside (0: ϑ3 w/‖w‖)",
    )  # fmt: skip

    @property
    def active(self) -> bool:
        return bool(self.coulomb or self.viscous)


@dataclass(frozen=True, kw_only=True)
class NoiseSpec(Part):
    """``[plant.noise]``: white sensor noise (standard deviations) and a force low-pass."""

    q: Any = key(number_or_numbers(nonneg=True), 0.0, "rad")
    dq: Any = key(number_or_numbers(nonneg=True), 0.0, "rad/s")
    lam: Any = key(number_or_numbers(nonneg=True), 0.0, "N")
    force_lowpass_hz: float = key(number(nonneg=True), 0.0, "cut-off of λ's filter (Hz; 0: off)")


@dataclass(frozen=True, kw_only=True)
class InitialSpec(Part):
    """``[plant.initial]``: the initial state, projected onto the true constraint."""

    q: list = key(numbers(), doc="initial joint values (rad)", required=True)
    dq: list | None = key(numbers(), None, "initial joint velocities (rad/s; default 0)")
    project: bool = key(boolean(), True, "project q onto φ = 0")
    max_offset: float = key(number(positive=True), 0.1, "largest allowed projection (rad)")


def _solref(v: Any) -> bool:
    return is_numbers(v) and len(v) == 2 and v[0] > 0 and v[1] > 0


def _solimp(v: Any) -> bool:
    return (
        is_numbers(v) and len(v) == 5 and 0 < v[0] < 1 and 0 < v[1] < 1 and v[2] > 0
        and 0 < v[3] < 1 and v[4] >= 1
    )  # fmt: skip


_SOLIMP_WORDS = "[dmin, dmax, width > 0, midpoint, power >= 1] with 0 < dmin, dmax, midpoint < 1"


@dataclass(frozen=True, kw_only=True)
class MujocoSpec(Part):
    """``[plant.mujoco]``: the contact of the MuJoCo engine (``plant.engine = "mujoco"``).

    The defaults are MuJoCo's, except a stiffer solref (MuJoCo's is [0.02, 1], a 20 ms
    contact; rfc/0013-mujoco-plant.md has the stiffness study) and no contact friction
    (the scenario's ``[plant.tangential_friction]`` applies on both engines).
    """

    solref: Any = key(
        either(number(positive=True), Check(_solref, "[timeconst > 0 (s), dampratio > 0]")),
        [0.002, 1.0],
        "contact stiffness and damping as a time constant and a damping ratio (a number: "
        "the time constant, critically damped; what a sweep varies)",
    )
    solimp: list = key(
        Check(_solimp, _SOLIMP_WORDS),
        [0.9, 0.95, 0.001, 0.5, 2.0],
        "contact impedance d(penetration) (MuJoCo's default)",
    )
    friction: float = key(number(nonneg=True), 0.0, "Coulomb μ of the contact (0: condim 1)")
    cone: str = key(choice(MUJOCO_CONES), "elliptic", "the friction cone (with friction > 0)")
    substeps: int = key(integer(1), 4, "MuJoCo steps per simulation.step (timestep: step/substeps)")
    integrator: str = key(choice(MUJOCO_INTEGRATORS), "euler", "MuJoCo's integrator")
    tool_radius: float = key(number(positive=True), 0.005, "radius of the tool-tip sphere (m)")
    surface_size: float = key(number(positive=True), 2.0, "half extent of the surface boxes (m)")

    @property
    def solref_pair(self) -> tuple[float, float]:
        """(time constant, damping ratio)."""
        if is_number(self.solref):
            return float(self.solref), 1.0
        return float(self.solref[0]), float(self.solref[1])


@dataclass(frozen=True, kw_only=True)
class PlantSpec(Part):
    """``[plant]``: the true robot's errors and everything the plant adds to it."""

    engine: str = key(choice(ENGINES), "ideal", "the ideal constraint or MuJoCo contact")

    link_lengths: dict | None = key(
        number_table("a table {joint = length (m)}"), None, "the true link lengths"
    )
    joint_origin_offsets: dict | None = key(_OFFSETS, None, "{joint = delta (m)}")
    mass_scale: Any = key(_SCALE, None, "a number or {link = scale}")
    inertia_scale: Any = key(_SCALE, None, "a number or {link = scale}")
    payload: list | None = key(
        Check(_payloads, "a list [link, mass, [x, y, z]] or a list of them"), None, "kg, m"
    )
    unstructured: UnstructuredSpec = part(UnstructuredSpec)
    friction: FrictionSpec = part(FrictionSpec)
    tangential_friction: TangentialFrictionSpec = part(TangentialFrictionSpec)
    disturbance: Any = key(signal(), None, "a signal added to F (N·m)")
    noise: NoiseSpec = part(NoiseSpec)
    initial: InitialSpec = required_part(InitialSpec)
    mujoco: MujocoSpec = part(MujocoSpec)

    def robot_errors(self) -> dict[str, Any]:
        """The ``Robot.perturbed`` keyword arguments ({} when the true robot is the nominal)."""
        out = {k: getattr(self, k) for k in ROBOT_ERRORS if getattr(self, k) is not None}
        if "payload" in out:
            items = out["payload"] if not _is_payload(out["payload"]) else [out["payload"]]
            out["payload"] = [(p[0], float(p[1]), tuple(float(x) for x in p[2])) for p in items]
        return out
