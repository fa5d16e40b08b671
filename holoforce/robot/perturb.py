"""Perturbed copies of a URDF: the "true" plant beside the nominal model.

The paper's uncertainty is a robot whose geometry and masses differ from the model the
controller knows (docs/example.md#geometry: l1 = 1 ± 0.05). :func:`perturb_urdf` rewrites a URDF
with
`yourdfpy <https://github.com/clemense/yourdfpy>`_ (meshes are neither loaded nor renamed:
``package://`` paths stay as they are, relative ones are made absolute) and writes it
atomically, under a name derived from its content (its SHA-256), to the per-user cache
(:mod:`holoforce.cache`: ``~/.cache/holoforce/perturbed_urdf``), where a file of that name is
reused only if its bytes still have that hash (an edited or planted copy is rebuilt, with a
note). The changes, applied in this order:

* ``link_lengths={joint: L}``: the link that ends at ``joint`` (the joint's parent link) is
  stretched along the direction û of the joint's origin t, so that ``|t| = L``. Every point
  of that link frame moves as ``x → x + (s − 1)(û·x) û`` with ``s = L/|t|``: the origins of
  all its child joints, its centre of mass, its visuals and collisions. Cylinders and boxes
  whose axis is along û are lengthened by s; spheres and meshes keep their size, and the
  rotational inertia about the centre of mass is kept (a point mass at the link's end stays
  a point mass at the new end).
* ``joint_origin_offsets={joint: d}``: d = [dx, dy, dz] is added to the joint's origin
  (in its parent link's frame); a scalar d lengthens the origin by d along its direction.
* ``mass_scale``: ``{link: s}`` or one s for every link: mass and rotational inertia are
  multiplied by s (a denser link), so all ten standard parameters of the body scale by s.
* ``inertia_scale``: ``{link: s}`` or one s: the rotational inertia about the centre of mass
  only.
* ``payload=(link, mass, com)`` (or a list of them): a point mass at ``com`` in the link's
  frame, merged into the link's inertial with Pinocchio's ``Inertia`` sum.

A request already answered is answered without yourdfpy (whose import, with trimesh's, is
most of a short run's model build): the cache also keeps, under a key of the request (the
source's path and bytes, the changes, this module's source and yourdfpy's version), the name
of the file it produced, and returns that file when its bytes still have the hash in its name
(:func:`_known_answer`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from .. import cache
from ..exceptions import (
    MalformedURDFError,
    PerturbationError,
    UnknownFrameError,
    UnknownJointError,
    URDFNotFoundError,
    format_choices,
)

if TYPE_CHECKING:
    import yourdfpy

    from .robot import Robot

#: The cache kind of perturbed URDFs (:func:`holoforce.cache.path_for`).
CACHE_KIND = "perturbed_urdf"
#: The cache kind of the answered requests: request key → the name of its perturbed URDF.
REQUEST_KIND = "perturbed_urdf_requests"

_PARALLEL_TOL = 1e-9

Scale = float | Mapping[str, float]


def perturb_urdf(
    robot_or_path: Robot | str | Path,
    *,
    link_lengths: Mapping[str, float] | None = None,
    joint_origin_offsets: Mapping[str, float | Sequence[float]] | None = None,
    mass_scale: Scale | None = None,
    inertia_scale: Scale | None = None,
    payload: tuple | Sequence[tuple] | None = None,
    out_dir: str | Path | None = None,
) -> Path:
    """Write a perturbed copy of a URDF and return its path (see the module docstring).

    Args:
        robot_or_path: a :class:`Robot` built from a URDF, or a URDF path.
        link_lengths: ``{joint: L}``: set the length of the link ending at ``joint`` to L.
        joint_origin_offsets: ``{joint: [dx, dy, dz]}`` or ``{joint: delta}``.
        mass_scale: ``{link: s}`` or a scalar for all links (mass and rotational inertia).
        inertia_scale: ``{link: s}`` or a scalar (rotational inertia about the CoM only).
        payload: ``(link, mass, com)`` or a sequence of them: point masses to add.
        out_dir: where to write (default: the per-user cache, :data:`CACHE_KIND`).

    Returns:
        The written file, ``<stem>-<SHA-256 of its content>.urdf``; the same request gives the
        same file. It is checked to load in Pinocchio.
    """
    source = _source_path(robot_or_path)
    changes = {
        "link_lengths": link_lengths, "joint_origin_offsets": joint_origin_offsets,
        "mass_scale": mass_scale, "inertia_scale": inertia_scale, "payload": payload,
    }  # fmt: skip
    request = _request_key(source, changes) if out_dir is None else None
    known = _known_answer(request) if request is not None else None
    if known is not None:
        return known
    urdf = load_urdf(source)
    if link_lengths:
        for joint, length in link_lengths.items():
            set_link_length(urdf, joint, length)
    if joint_origin_offsets:
        for joint, offset in joint_origin_offsets.items():
            offset_joint_origin(urdf, joint, offset)
    for link, s in _per_link(urdf, mass_scale):
        scale_link_mass(urdf, link, s)
    for link, s in _per_link(urdf, inertia_scale):
        scale_link_inertia(urdf, link, s)
    for link, mass, com in _payloads(payload):
        add_point_mass(urdf, link, mass, com)
    _absolute_mesh_paths(urdf, source.parent)
    path = _write_cached(urdf, source.stem, Path(out_dir) if out_dir else None)
    if request is not None:
        cache.write(cache.path_for(REQUEST_KIND, request), path.name.encode())
    return path


def _request_key(source: Path, changes: Mapping) -> str | None:
    """The SHA-256 of what a perturbed URDF is made of: the source file's resolved path
    (relative mesh names are made absolute against it) and bytes, the changes, this module's
    source and yourdfpy's version; ``None`` when one of them cannot be read (no shortcut)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        made_of = {
            "source": str(source.resolve()),
            "bytes": cache.content_key(source.read_bytes()),
            "code": cache.content_key(Path(__file__).read_bytes()),
            "yourdfpy": version("yourdfpy"),
            "changes": changes,
        }
        text = json.dumps(made_of, sort_keys=True, default=lambda x: np.asarray(x).tolist())
    except (OSError, TypeError, ValueError, PackageNotFoundError):
        return None  # a missing source, a change that is no number: the full path says why
    return cache.content_key(text.encode())


def _known_answer(request: str) -> Path | None:
    """The perturbed URDF a request produced before, if its entry and the file are sound
    (its bytes have the hash its name ends with); else ``None`` (it is made again)."""
    name = cache.read(cache.path_for(REQUEST_KIND, request))
    if name is None:
        return None
    text = name.decode(errors="replace")
    digest = text.removesuffix(".urdf").rsplit("-", 1)[-1]
    if text != Path(text).name or not text.endswith(".urdf"):
        return None
    path = cache.path_for(CACHE_KIND, text.removesuffix(".urdf"), ".urdf")
    return path if cache.read(path, digest) is not None else None


def load_urdf(path: str | Path) -> yourdfpy.URDF:
    """A yourdfpy model of ``path``, without meshes and with file names kept verbatim."""
    import yourdfpy  # imported here: it pulls in trimesh (~0.7 s), needed only to perturb
    path = Path(path)
    if not path.is_file():
        raise URDFNotFoundError(f"URDF file not found: {path}")
    try:
        urdf = yourdfpy.URDF.load(
            str(path),
            build_scene_graph=False,
            load_meshes=False,
            filename_handler=lambda name: name,
        )
    except Exception as exc:  # yourdfpy raises ValueError, KeyError, lxml errors, ...
        raise MalformedURDFError(f"cannot parse URDF {path}: {exc}") from exc
    if urdf.robot is None or not urdf.robot.links:
        raise MalformedURDFError(f"URDF {path} defines no link")
    return urdf


# --- single edits on a yourdfpy model --------------------------------------------------------


def set_link_length(urdf: yourdfpy.URDF, joint: str, length: float) -> None:
    """Stretch the parent link of ``joint`` along û = t/|t| (t the joint's origin) to |t| = L.

    Every frame attached to that link (child joint origins, inertial, visuals, collisions)
    moves as ``x → x + (s − 1)(û·x) û``, ``s = L/|t|``; cylinders and boxes along û are
    lengthened by s.
    """
    j = _joint(urdf, joint)
    length = _positive(length, f"link length of {joint!r}")
    origin = _origin(j)
    t = origin[:3, 3]
    norm = float(np.linalg.norm(t))
    if norm == 0.0:
        raise PerturbationError(
            f"joint {joint!r} has a zero origin offset: the length of its parent link is undefined"
        )
    axis, s = t / norm, length / norm
    link = urdf.link_map[j.parent]

    def stretch(T: np.ndarray) -> np.ndarray:
        T = T.copy()
        T[:3, 3] += (s - 1.0) * float(axis @ T[:3, 3]) * axis
        return T

    for other in urdf.robot.joints:
        if other.parent == j.parent:
            other.origin = stretch(_origin(other))
    if link.inertial is not None:
        link.inertial.origin = stretch(_origin(link.inertial))
    for element in [*link.visuals, *link.collisions]:
        element.origin = stretch(_origin(element))
        _stretch_geometry(element.geometry, element.origin[:3, :3], axis, s)


def offset_joint_origin(urdf: yourdfpy.URDF, joint: str, offset: float | Sequence[float]) -> None:
    """Add ``offset`` (3-vector in the parent link frame, or a length along t) to an origin."""
    j = _joint(urdf, joint)
    origin = _origin(j)
    t = origin[:3, 3]
    delta = np.asarray(offset, dtype=float)
    if delta.ndim == 0:
        norm = float(np.linalg.norm(t))
        if norm == 0.0:
            raise PerturbationError(
                f"joint {joint!r} has a zero origin offset: a scalar offset has no direction; "
                "give [dx, dy, dz]"
            )
        delta = float(delta) * t / norm
    if delta.shape != (3,) or not np.isfinite(delta).all():
        raise PerturbationError(
            f"offset of joint {joint!r} must be a finite scalar or 3-vector, got {offset!r}"
        )
    origin[:3, 3] = t + delta
    j.origin = origin


def scale_link_mass(urdf: yourdfpy.URDF, link: str, s: float) -> None:
    """Multiply a link's mass and rotational inertia by s (its ten standard parameters scale)."""
    inertial = _inertial(urdf, link)
    s = _positive(s, f"mass_scale of {link!r}")
    inertial.mass = float(inertial.mass) * s
    inertial.inertia = _inertia_matrix(inertial) * s


def scale_link_inertia(urdf: yourdfpy.URDF, link: str, s: float) -> None:
    """Multiply a link's rotational inertia about its centre of mass by s."""
    inertial = _inertial(urdf, link)
    s = _positive(s, f"inertia_scale of {link!r}")
    inertial.inertia = _inertia_matrix(inertial) * s


def add_point_mass(urdf: yourdfpy.URDF, link: str, mass: float, com: Sequence[float]) -> None:
    """Merge a point mass at ``com`` (link frame) into the link's inertial."""
    lk = _link(urdf, link)
    mass = _positive(mass, f"payload mass on {link!r}")
    com = np.asarray(com, dtype=float)
    if com.shape != (3,) or not np.isfinite(com).all():
        raise PerturbationError(f"payload com on {link!r} must be a finite 3-vector, got {com}")
    total = pin.Inertia(mass, com, np.zeros((3, 3)))
    if lk.inertial is not None and lk.inertial.mass:
        origin = _origin(lk.inertial)
        R = origin[:3, :3]
        current = pin.Inertia(
            float(lk.inertial.mass), origin[:3, 3], R @ _inertia_matrix(lk.inertial) @ R.T
        )
        total = current + total
    import yourdfpy

    inertial = lk.inertial if lk.inertial is not None else yourdfpy.Inertial()
    inertial.origin = np.eye(4)
    inertial.origin[:3, 3] = total.lever
    inertial.mass = float(total.mass)
    inertial.inertia = 0.5 * (total.inertia + total.inertia.T)
    lk.inertial = inertial


# --- helpers ---------------------------------------------------------------------------------


def _source_path(robot_or_path) -> Path:
    if isinstance(robot_or_path, str | Path):
        return Path(robot_or_path)
    path = getattr(robot_or_path, "urdf_path", None)
    if path is None:
        raise PerturbationError(f"{robot_or_path!r} was not built from a URDF file: cannot perturb")
    return Path(path)


def _joint(urdf: yourdfpy.URDF, name: str) -> yourdfpy.Joint:
    return _named(urdf, urdf.joint_map, name, "joint", UnknownJointError)


def _link(urdf: yourdfpy.URDF, name: str) -> yourdfpy.Link:
    return _named(urdf, urdf.link_map, name, "link", UnknownFrameError)


def _named(urdf: yourdfpy.URDF, elements: dict, name: str, what: str, error: type[Exception]):
    """``elements[name]``; an unknown name is ``error``, listing the URDF's ``what``s."""
    try:
        return elements[name]
    except KeyError:
        raise error(
            f"URDF {urdf.robot.name!r} has no {what} {name!r}; its {what}s are: "
            f"{format_choices(elements)}"
        ) from None


def _inertial(urdf: yourdfpy.URDF, name: str) -> yourdfpy.Inertial:
    inertial = _link(urdf, name).inertial
    if inertial is None or inertial.mass is None:
        raise PerturbationError(f"link {name!r} has no <inertial> to scale")
    return inertial


def _origin(element) -> np.ndarray:
    return np.eye(4) if element.origin is None else np.array(element.origin, dtype=float)


def _inertia_matrix(inertial: yourdfpy.Inertial) -> np.ndarray:
    return np.zeros((3, 3)) if inertial.inertia is None else np.array(inertial.inertia, float)


def _positive(value, what: str) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise PerturbationError(f"{what} must be a number, got {value!r}") from None
    if not (np.isfinite(value) and value > 0.0):
        raise PerturbationError(f"{what} must be finite and positive, got {value}")
    return value


def _stretch_geometry(geometry, rotation: np.ndarray, axis: np.ndarray, s: float) -> None:
    """Lengthen by s a cylinder (axis = local z) or a box side that lies along ``axis``."""
    if geometry is None:
        return
    if geometry.cylinder is not None and _parallel(rotation[:, 2], axis):
        geometry.cylinder.length = float(geometry.cylinder.length) * s
    if geometry.box is not None:
        size = np.array(geometry.box.size, dtype=float)
        for k in range(3):
            if _parallel(rotation[:, k], axis):
                size[k] *= s
        geometry.box.size = size


def _parallel(a: np.ndarray, b: np.ndarray) -> bool:
    return abs(abs(float(a @ b)) - 1.0) < _PARALLEL_TOL


def _per_link(urdf: yourdfpy.URDF, scale: Scale | None) -> list[tuple[str, float]]:
    if scale is None:
        return []
    if isinstance(scale, Mapping):
        for link in scale:
            _link(urdf, link)
        return list(scale.items())
    return [(lk.name, scale) for lk in urdf.robot.links if lk.inertial is not None]


def _payloads(payload) -> list[tuple[str, float, Sequence[float]]]:
    if payload is None or len(payload) == 0:
        return []
    items = [payload] if isinstance(payload[0], str) else list(payload)
    for item in items:
        if len(item) != 3 or not isinstance(item[0], str):
            raise PerturbationError(f"a payload is (link, mass, com), got {item!r}")
    return items


def _absolute_mesh_paths(urdf: yourdfpy.URDF, base: Path) -> None:
    """Make relative mesh file names absolute (``package://`` and URLs are kept)."""
    for link in urdf.robot.links:
        for element in [*link.visuals, *link.collisions]:
            mesh = element.geometry.mesh if element.geometry is not None else None
            if mesh is None or "://" in mesh.filename or os.path.isabs(mesh.filename):
                continue
            mesh.filename = str((base / mesh.filename).resolve())


def _write_cached(urdf: yourdfpy.URDF, stem: str, out_dir: Path | None) -> Path:
    """``<stem>-<SHA-256 of the text>.urdf`` in the cache (or ``out_dir``): reused when its
    bytes have that hash, else (missing, edited, a link, another user's) written atomically."""
    text = urdf.write_xml_string()
    digest = cache.content_key(text)
    name = f"{_safe_stem(stem)}-{digest}"
    if out_dir is None:
        path = cache.path_for(CACHE_KIND, name, ".urdf")
    else:
        out_dir.mkdir(parents=True, exist_ok=True)
        path = out_dir / f"{name}.urdf"
    if cache.read(path, digest) is not None:
        return path
    return cache.write(path, text, check=_check_loads, record=False)


def _safe_stem(stem: str) -> str:
    """The URDF's stem as a short plain file-name part."""
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in stem)[:64].lstrip(".") or "urdf"


def _check_loads(urdf_file: str) -> None:
    try:
        pin.buildModelFromUrdf(urdf_file)
    except (RuntimeError, ValueError) as exc:
        raise MalformedURDFError(f"the perturbed URDF does not load in Pinocchio: {exc}") from exc
