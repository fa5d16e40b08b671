"""Small input checks shared by the whole package: shapes and finiteness, with clear errors."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..exceptions import DimensionError, MalformedURDFError, NonFiniteError, ResourceLimitError


def as_vector(x, size: int, name: str) -> np.ndarray:
    """Return ``x`` as a finite float vector of length ``size`` or raise a specific error."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0 and size == 1:
        arr = arr.reshape(1)
    if arr.shape != (size,):
        raise DimensionError(f"{name} must have shape ({size},), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise NonFiniteError(f"{name} contains NaN or infinity: {arr}")
    return arr


def as_matrix(x, shape: tuple[int, int], name: str) -> np.ndarray:
    """Return ``x`` as a finite float matrix of the given shape or raise a specific error."""
    arr = np.asarray(x, dtype=float)
    if arr.shape != shape:
        raise DimensionError(f"{name} must have shape {shape}, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise NonFiniteError(f"{name} contains NaN or infinity")
    return arr


def as_time(t, name: str = "t") -> float:
    """Return ``t`` as a finite float or raise :class:`NonFiniteError`."""
    value = float(t)
    if not np.isfinite(value):
        raise NonFiniteError(f"{name} must be finite, got {t!r}")
    return value


# --- a URDF read before Pinocchio parses it ---------------------------------------------------

#: Most links and joints of a URDF that is parsed (``simulation.limits.max_links``,
#: ``max_joints`` in a scenario): Pinocchio's parser and the run's matrices grow with them
#: (a chain of 5 000 links crashes the parser; 300 joints need gigabytes for a few steps).
MAX_LINKS = 1000
MAX_JOINTS = 100


def check_urdf(path: str | Path, *, max_links: int = MAX_LINKS, max_joints: int = MAX_JOINTS):
    """Refuse a URDF that is too large or has a non-finite ``<inertial>``, naming the link.

    Raises:
        ResourceLimitError: more links or movable joints than the limits.
        MalformedURDFError: a mass, inertia or inertial origin that is not finite (``nan``).
    """
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return  # Pinocchio's parser gives its own message
    size = urdf_size_problem(root, max_links=max_links, max_joints=max_joints)
    if size is not None:
        raise ResourceLimitError(
            f"URDF {path} has {size}: refused before it is parsed (a robot this large needs "
            "more memory and time than a run is meant to take); raise the limit to load it "
            "anyway, e.g. --set simulation.limits.max_joints=N"
        )
    problem = inertial_problem(root) or joint_problem(root)
    if problem is not None:
        raise MalformedURDFError(f"URDF {path}: {problem}")


def urdf_size_problem(root, *, max_links: int = MAX_LINKS, max_joints: int = MAX_JOINTS):
    """What makes a URDF too large to load (its ``<link>`` and movable ``<joint>`` counts
    against the limits), or ``None``. ``root``: the parsed XML's root element."""
    links = sum(1 for _ in root.iter("link"))
    movable = sum(1 for j in root.iter("joint") if j.get("type") not in (None, "fixed"))
    if links > max_links:
        return f"{links} links (simulation.limits.max_links = {max_links})"
    if movable > max_joints:
        return f"{movable} movable joints (simulation.limits.max_joints = {max_joints})"
    return None


def inertial_problem(root) -> str | None:
    """A link whose ``<inertial>`` has a mass, inertia or origin that is not a finite number
    (or a negative mass), or ``None``. Pinocchio takes ``value="nan"`` silently as a massless
    link."""
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        name = link.get("name")
        mass = inertial.find("mass")
        if mass is not None:
            value = _number(mass.get("value"))
            if value is None or value < 0.0:
                return (
                    f"link {name!r}: <mass value={mass.get('value')!r}/> is not a finite "
                    "number ≥ 0"
                )
        inertia = inertial.find("inertia")
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            text = None if inertia is None else inertia.get(key)
            if text is not None and _number(text) is None:
                return f"link {name!r}: <inertia {key}={text!r}/> is not a finite number"
        origin = inertial.find("origin")
        for key in ("xyz", "rpy"):
            text = None if origin is None else origin.get(key)
            if text is not None and any(_number(v) is None for v in text.split()):
                return f"link {name!r}: <inertial><origin {key}={text!r}/> is not finite"
    return None


def joint_problem(root) -> str | None:
    """A joint whose ``<origin>`` or ``<axis>`` is not finite (``xyz="nan 0 0"``), or
    ``None``: Pinocchio would take it and every kinematic quantity would be NaN."""
    for joint in root.iter("joint"):
        for tag, keys in (("origin", ("xyz", "rpy")), ("axis", ("xyz",))):
            element = joint.find(tag)
            for key in keys:
                text = None if element is None else element.get(key)
                if text is not None and any(_number(v) is None for v in text.split()):
                    return (
                        f"joint {joint.get('name')!r}: <{tag} {key}={text!r}/> is not finite"
                    )
    return None


def _number(text) -> float | None:
    """``float(text)`` if it is a finite number, else ``None``."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    return value if np.isfinite(value) else None
