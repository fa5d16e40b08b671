"""The joints holoforce supports: one coordinate each, so that nq = nv = the number of joints.

The law, the constraint partition q = (q1, q2) and the integrator all treat q and q̇ as
vectors of the same size, one entry per joint. Revolute and prismatic joints (Pinocchio's
``RX``, ``RY``, ``RZ``, ``RevoluteUnaligned``, ``PX``, ``PY``, ``PZ``, ``PrismaticUnaligned``)
are that. A URDF ``continuous`` joint is a revolute joint without position limits, but
Pinocchio models it as an *unbounded* revolute joint (``RUB*``), whose configuration is
(cos θ, sin θ): nq = 2, nv = 1. :func:`one_coordinate_model` rebuilds such a model with each
unbounded joint replaced by the revolute joint of the same axis, with the same placement,
inertia, frames, effort, velocity, damping and friction, and position limits ±∞.

A URDF ``revolute`` or ``prismatic`` joint needs a ``<limit>`` with ``effort`` and
``velocity`` (and finite ``lower``, ``upper``); :func:`limit_problem` names a joint without one,
which Pinocchio's parser only reports as "not a valid URDF model".

Every other joint (a ``floating`` joint, Pinocchio's ``FreeFlyer``: nq = 7, nv = 6; ``planar``;
spherical, translation, ...) is refused by :func:`check_joints`, which names it.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import UnsupportedJointError

#: Pinocchio's unbounded revolute joints and the revolute joint each one becomes.
_UNBOUNDED = {
    "JointModelRUBX": lambda joint: pin.JointModelRX(),
    "JointModelRUBY": lambda joint: pin.JointModelRY(),
    "JointModelRUBZ": lambda joint: pin.JointModelRZ(),
    "JointModelRevoluteUnboundedUnaligned": lambda joint: pin.JointModelRevoluteUnaligned(
        _axis(joint)
    ),
}

#: The URDF type a Pinocchio joint comes from, where it is not revolute or prismatic.
_URDF_TYPES = {
    "JointModelFreeFlyer": "floating",
    "JointModelPlanar": "planar",
    **{name: "continuous" for name in _UNBOUNDED},
}

#: Model vectors of size nv (Pinocchio 4): the same in both models, as nv is.
_V_VECTORS = (
    "armature",
    "damping",
    "friction",
    "lowerDryFrictionLimit",
    "upperDryFrictionLimit",
    "effortLimit",
    "lowerEffortLimit",
    "upperEffortLimit",
    "velocityLimit",
    "lowerVelocityLimit",
    "upperVelocityLimit",
    "rotorInertia",
    "rotorGearRatio",
)

#: Model vectors of size nq: the position limits and their margin.
_Q_VECTORS = ("lowerPositionLimit", "upperPositionLimit", "positionLimitMargin")


def _axis(joint) -> np.ndarray:
    """The rotation axis of a one-dof revolute joint: the angular part of its motion subspace
    S (Pinocchio binds no ``axis`` of the unbounded unaligned joint)."""
    data = joint.createData()
    joint.calc(data, np.array([1.0, 0.0]))
    return np.array(data.S, dtype=float).reshape(6)[3:]


def _joints(model: pin.Model) -> Iterator[tuple[int, str, str]]:
    """(index, name, Pinocchio type) of every joint but the universe."""
    for j in range(1, model.njoints):
        yield j, model.names[j], model.joints[j].shortname()


def has_unbounded_joints(model: pin.Model) -> bool:
    """Whether ``model`` has a continuous (unbounded revolute) joint."""
    return any(kind in _UNBOUNDED for _, _, kind in _joints(model))


def one_coordinate_model(model: pin.Model) -> pin.Model:
    """``model`` with every continuous joint as a revolute joint without limits (see above).

    Joint and frame indices are unchanged; a model without such joints is returned as it is.
    Other joints are copied as they are (:func:`check_joints` refuses the unsupported ones).
    """
    if not has_unbounded_joints(model):
        return model
    rebuilt = pin.Model()
    rebuilt.name, rebuilt.gravity = model.name, model.gravity
    for j, name, kind in _joints(model):
        joint = _UNBOUNDED[kind](model.joints[j]) if kind in _UNBOUNDED else model.joints[j]
        rebuilt.addJoint(model.parents[j], joint, model.jointPlacements[j], name)
    for j in range(1, model.njoints):
        rebuilt.inertias[j] = model.inertias[j]
    for frame in list(model.frames)[1:]:
        rebuilt.addFrame(pin.Frame(frame), False)  # the inertias are already the joints'
    _copy_limits(model, rebuilt)
    return rebuilt


def _copy_limits(model: pin.Model, rebuilt: pin.Model) -> None:
    """Copy the nv-sized vectors whole and the nq-sized ones joint by joint (±∞ and 0 for
    the joints that were unbounded)."""
    for name in _V_VECTORS:
        setattr(rebuilt, name, getattr(model, name).copy())
    for name in _Q_VECTORS:
        old = getattr(model, name)
        new = np.full(rebuilt.nq, -np.inf if name.startswith("lower") else np.inf)
        if name == "positionLimitMargin":
            new[:] = 0.0
        for j, _, kind in _joints(model):
            if kind not in _UNBOUNDED:
                a, b, n = model.joints[j].idx_q, rebuilt.joints[j].idx_q, model.joints[j].nq
                new[b : b + n] = old[a : a + n]
        setattr(rebuilt, name, new)


def check_joints(model: pin.Model, robot: str) -> None:
    """Refuse a model with a joint of more or less than one coordinate (nq = nv = 1).

    Raises:
        UnsupportedJointError: naming the first such joint, its type and its sizes.
    """
    for j, name, kind in _joints(model):
        joint = model.joints[j]
        if joint.nq == joint.nv == 1:
            continue
        urdf = _URDF_TYPES.get(kind)
        written = f"a URDF {urdf!r} joint, " if urdf else ""
        if kind in _UNBOUNDED:
            way_out = (
                "Robot.from_urdf makes it a revolute joint without limits; for a model built "
                "by hand, pass it through holoforce.robot.joints.one_coordinate_model"
            )
        else:
            way_out = (
                "holoforce controls fixed-base arms of revolute, continuous and prismatic "
                "joints (one coordinate each); fix or remove that joint, or lock it"
            )
        kind = kind.removeprefix("JointModel")
        raise UnsupportedJointError(
            f"robot {robot!r}: joint {name!r} is {written}Pinocchio's {kind} "
            f"(nq = {joint.nq}, nv = {joint.nv}): {way_out}"
        )


def _not_finite(value: str | None) -> bool:
    try:
        return value is not None and not math.isfinite(float(value))
    except ValueError:
        return True


def limit_problem(path: Path) -> str | None:
    """What is wrong with the ``<limit>`` of a revolute or prismatic joint of a URDF, if any.

    For the error message of a URDF that Pinocchio cannot parse; ``None`` when the limits
    are well formed (or the file is not XML: the parser's own message stands).
    """
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return None
    for joint in root.iter("joint"):
        name, kind = joint.get("name"), joint.get("type")
        if kind not in ("revolute", "prismatic"):
            continue
        limit = joint.find("limit")
        if limit is None:
            hint = ' (a revolute joint without limits is type="continuous")'
            return (
                f"joint {name!r} is {kind} without <limit>: a {kind} joint needs "
                f'<limit lower="…" upper="…" effort="…" velocity="…"/>'
                + (hint if kind == "revolute" else "")
            )
        for attribute in ("effort", "velocity"):
            if limit.get(attribute) is None:
                return f"joint {name!r}: its <limit> has no {attribute!r} (URDF requires it)"
        for attribute in ("lower", "upper", "effort", "velocity"):
            if _not_finite(limit.get(attribute)):
                return (
                    f"joint {name!r}: <limit> {attribute} = {limit.get(attribute)!r} is not a "
                    "finite number"
                )
    return None
