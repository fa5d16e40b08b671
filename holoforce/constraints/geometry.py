"""Small geometric helpers of the ready-made constraints: checked vectors, bases, rotations.

Every check raises :class:`~holoforce.exceptions.ConstraintDefinitionError` with a message
that names the argument, so that a constructor (or the TOML loader, which adds the file and
key) reports *what* was wrong instead of a NumPy traceback.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..exceptions import ConstraintDefinitionError

#: A normal or direction shorter than this is refused as "singular".
MIN_NORM = 1e-9


@dataclass(frozen=True, eq=False)
class SurfaceGeometry:
    """What the 3-D viewer draws for a constraint at one time t (world frame, metres).

    A kind describes its own surface by returning one from ``Constraint.surface(t)``; a kind
    that returns ``None`` is drawn from points of φ = 0 sampled near the run
    (:func:`~holoforce.constraints.level_set.sampled_surface`): a ``"curve"`` (a polyline,
    when the contact has one degree of freedom) or a ``"cloud"`` of points.

    Attributes:
        kind: ``"plane"``, ``"line"``, ``"sphere"``, ``"point"``, ``"curve"`` or ``"cloud"``.
        point: a point of the surface (plane, line: near the reference contact; sphere: the
            centre; point: the point itself).
        normal: unit normal of a plane (``None`` otherwise).
        direction: unit direction of a line (``None`` otherwise).
        radius: radius of a sphere (``None`` otherwise).
        points: the points of a curve (in order) or a cloud, or a mesh's vertices (k×3;
            ``None`` otherwise).
        faces: a ``"mesh"``'s triangles (f×3 vertex indices; ``None`` otherwise).
    """

    kind: Literal["plane", "line", "sphere", "point", "curve", "cloud", "mesh"]
    point: np.ndarray
    normal: np.ndarray | None = None
    direction: np.ndarray | None = None
    radius: float | None = None
    points: np.ndarray | None = None
    faces: np.ndarray | None = None


def float_array(x, expected: str) -> np.ndarray:
    """``x`` as a float array (a copy); else ConstraintDefinitionError ``<expected>, got x``."""
    try:
        return np.array(x, dtype=float)
    except (TypeError, ValueError):
        raise ConstraintDefinitionError(f"{expected}, got {x!r}") from None


def finite_vector(x, size: int, name: str) -> np.ndarray:
    """``x`` as a finite float vector of length ``size`` (a copy), or ConstraintDefinitionError."""
    arr = float_array(x, f"{name} must be a list of {size} numbers")
    if arr.ndim == 0 and size == 1:
        arr = arr.reshape(1)
    if arr.shape != (size,):
        raise ConstraintDefinitionError(
            f"{name} must be a list of {size} numbers, got shape {arr.shape}: {x!r}"
        )
    if not np.isfinite(arr).all():
        raise ConstraintDefinitionError(f"{name} contains NaN or infinity: {x!r}")
    return arr


def finite_scalar(x, name: str) -> float:
    """``x`` as a finite float, else ConstraintDefinitionError."""
    if isinstance(x, bool):
        raise ConstraintDefinitionError(f"{name} must be a number, got {x!r}")
    try:
        value = float(x)
    except (TypeError, ValueError):
        raise ConstraintDefinitionError(f"{name} must be a number, got {x!r}") from None
    if not math.isfinite(value):
        raise ConstraintDefinitionError(f"{name} must be finite, got {x!r}")
    return value


def unit_vector(x, name: str, owner: str = "") -> np.ndarray:
    """``x`` normalised to unit length; a (near-)zero vector is a "singular" one.

    ``owner`` (e.g. the constraint's name) prefixes the message.
    """
    prefix = f"{owner}: " if owner else ""
    arr = finite_vector(x, 3, prefix + name)
    norm = float(np.linalg.norm(arr))
    if norm < MIN_NORM:
        raise ConstraintDefinitionError(
            f"{prefix}singular {name}: {arr.tolist()} has norm {norm:.3g}; expected a non-zero "
            "3-vector"
        )
    return arr / norm


def orthonormal_complement(u: np.ndarray) -> np.ndarray:
    """Two unit vectors (3×2, columns) orthogonal to the unit vector ``u`` and to each other.

    Deterministic: the first column is ``u × e`` for the world axis ``e`` least aligned with
    ``u``, normalised; the second is ``u × first``. So ``[n1 n2 u]`` is right-handed.
    """
    e = np.zeros(3)
    e[int(np.argmin(np.abs(u)))] = 1.0
    n1 = np.cross(u, e)
    n1 /= np.linalg.norm(n1)
    n2 = np.cross(u, n1)
    return np.column_stack([n1, n2])


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` (rad) about the unit ``axis`` (Rodrigues)."""
    k = axis / np.linalg.norm(axis)
    K = skew(k)
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def tilt_axis(vector: np.ndarray, axis) -> np.ndarray:
    """The unit axis of a tilt of ``vector``: the given one, or a default orthogonal to it.

    A tilt must change the vector, so an axis (nearly) parallel to it is refused.
    """
    if axis is None:
        return orthonormal_complement(vector)[:, 0]
    k = unit_vector(axis, "tilt axis")
    if np.linalg.norm(np.cross(k, vector)) < 1e-6:
        raise ConstraintDefinitionError(
            f"tilt axis {k.tolist()} is parallel to {vector.tolist()}: the tilt would do "
            "nothing; expected an axis not parallel to the normal/direction"
        )
    return k


#: skew(r) = (_SKEW @ r).reshape(3, 3): one small product instead of nine element writes.
_SKEW = np.zeros((9, 3))
_SKEW[1, 2], _SKEW[2, 1], _SKEW[3, 2], _SKEW[5, 0], _SKEW[6, 1], _SKEW[7, 0] = -1, 1, 1, -1, -1, 1
_SKEW.flags.writeable = False


def skew(r: np.ndarray) -> np.ndarray:
    """The cross-product matrix [r]×: ``skew(r) @ x == np.cross(r, x)``."""
    return np.dot(_SKEW, r).reshape(3, 3)


#: [I  −[r]×] = _POINT_CONST + (_POINT @ r).reshape(3, 6): the map from a frame's twist
#: (LOCAL_WORLD_ALIGNED, linear first) to the velocity of the point at r from its origin.
_POINT = np.zeros((18, 3))
for _i in range(3):
    for _k in range(3):
        _POINT[6 * _i + 3 + _k] = -_SKEW[3 * _i + _k]
_POINT.flags.writeable = False
_POINT_CONST = np.hstack([np.eye(3), np.zeros((3, 3))])
_POINT_CONST.flags.writeable = False


def point_transform(r: np.ndarray) -> np.ndarray:
    """B = [I  −[r]×] (3×6): ṗ = v + ω × r = B [v; ω] for the point at r from a frame origin."""
    return np.dot(_POINT, r).reshape(3, 6) + _POINT_CONST
