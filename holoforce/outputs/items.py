"""The meshcat items of the 3-D view: robot, surfaces, force arrows, trail, text, painters.

Each item is drawn once on a meshcat visualizer and then posed through a :class:`Painter`: a
:class:`LivePainter` sends transforms to a live viewer, a :class:`FramePainter` writes them as
keyframes of a ``meshcat.animation.Animation``. :class:`SceneDrawing` holds the items of one
:class:`~holoforce.outputs.scene.RunScene` and poses them at a :class:`SceneState`.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from importlib.util import find_spec
from typing import TYPE_CHECKING

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from ..constraints.geometry import SurfaceGeometry, orthonormal_complement
from ..exceptions import LogError
from ..robot import Robot

if TYPE_CHECKING:  # pragma: no cover
    from .scene import CameraView, RunScene, SceneState

# --- colours (0xRRGGBB) and sizes ----------------------------------------------------------

TRUE_SURFACE_COLOR = 0xFF8C1A  #: the true surface φ_true = 0 (orange)
NOMINAL_SURFACE_COLOR = 0x2E6BFF  #: the nominal surface φ* = 0 the controller sees (blue)
FORCE_COLOR = 0xD62728  #: measured force λ (red)
DESIRED_FORCE_COLOR = 0x2CA02C  #: desired force λd (green)
TRAIL_COLOR = 0xE600E6  #: path of the contact point (magenta)

#: Longest force arrow, as a fraction of the robot's size in the scene.
ARROW_FRACTION = 0.3

#: Scene paths, under the visualizer's root ("/meshcat").
ROBOT_PATH = "robot"
TRUE_SURFACE_PATH = "surfaces/true"
NOMINAL_SURFACE_PATH = "surfaces/nominal"
FORCE_PATH = "forces/measured"
DESIRED_FORCE_PATH = "forces/desired"
TRAIL_PATH = "trail"
TIME_PATH = "time"
FLOOR_PATH = "floor"
FLOOR_COLOR = 0x8A8A8A

_Y = np.array([0.0, 1.0, 0.0])
_Z = np.array([0.0, 0.0, 1.0])


# --- small geometry ------------------------------------------------------------------------


def rotation_from_to(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation R with R a = b for unit vectors a, b (a half-turn if opposite)."""
    a = np.asarray(a, dtype=float) / np.linalg.norm(a)
    b = np.asarray(b, dtype=float) / np.linalg.norm(b)
    return pin.Quaternion.FromTwoVectors(a, b).toRotationMatrix()


def homogeneous(rotation: np.ndarray | None = None, translation=None) -> np.ndarray:
    """A 4×4 rigid transform."""
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    if translation is not None:
        T[:3, 3] = translation
    return T


def frame_for_normal(normal: np.ndarray) -> np.ndarray:
    """A right-handed rotation whose third column is the unit ``normal``."""
    n = normal / np.linalg.norm(normal)
    basis = orthonormal_complement(n)
    return np.column_stack([basis[:, 0], basis[:, 1], n])


def frame_for_axis_y(direction: np.ndarray) -> np.ndarray:
    """A right-handed rotation whose second column (the axis of a meshcat cylinder) is ``d``."""
    d = direction / np.linalg.norm(direction)
    basis = orthonormal_complement(d)  # [n1 n2 d] is right-handed, so is [n2 d n1]
    return np.column_stack([basis[:, 1], d, basis[:, 0]])


# --- painters: where poses go ------------------------------------------------------------------


class Painter:
    """Receives the poses of scene nodes (a live viewer or an animation frame)."""

    def set_pose(self, path: str, matrix: np.ndarray, scale=None) -> None:
        """Place node ``path`` (rigid 4×4 ``matrix``, optional per-axis ``scale``)."""
        raise NotImplementedError

    def set_visible(self, path: str, visible: bool) -> None:
        """Show or hide node ``path``."""
        raise NotImplementedError


class LivePainter(Painter):
    """Poses sent at once to a ``meshcat.Visualizer`` (scale folded into the matrix)."""

    def __init__(self, vis) -> None:
        self.vis = vis

    def set_pose(self, path: str, matrix: np.ndarray, scale=None) -> None:
        T = np.array(matrix, dtype=float)
        if scale is not None:
            T[:3, :3] = T[:3, :3] * np.asarray(scale, dtype=float)
        self.vis[path].set_transform(T)

    def set_visible(self, path: str, visible: bool) -> None:
        self.vis[path].set_property("visible", bool(visible))


def rotation_quaternions(rotations: np.ndarray) -> np.ndarray:
    """The unit quaternions (x, y, z, w), w ≥ 0, of rotation matrices (k×3×3), all at once.

    meshcat's own ``transformations.quaternion_from_matrix`` (Bar-Itzhack's method: the
    eigenvector of the largest eigenvalue of the symmetric 4×4 matrix K built from R, sign
    chosen so that w ≥ 0), batched: the same K, entry by entry, through one stacked
    ``numpy.linalg.eigh`` (the same LAPACK routine on each K), so that each quaternion is the
    one meshcat's ``js_quaternion`` gives, to the last bit.
    """
    R = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    m00, m01, m02 = R[:, 0, 0], R[:, 0, 1], R[:, 0, 2]
    m10, m11, m12 = R[:, 1, 0], R[:, 1, 1], R[:, 1, 2]
    m20, m21, m22 = R[:, 2, 0], R[:, 2, 1], R[:, 2, 2]
    K = np.zeros((len(R), 4, 4))  # lower triangle, as meshcat fills it (eigh reads it)
    K[:, 0, 0] = m00 - m11 - m22
    K[:, 1, 0], K[:, 1, 1] = m01 + m10, m11 - m00 - m22
    K[:, 2, 0], K[:, 2, 1], K[:, 2, 2] = m02 + m20, m12 + m21, m22 - m00 - m11
    K[:, 3, 0], K[:, 3, 1], K[:, 3, 2] = m21 - m12, m02 - m20, m10 - m01
    K[:, 3, 3] = m00 + m11 + m22
    K /= 3.0
    w, V = np.linalg.eigh(K)
    q = V[np.arange(len(R)), :, np.argmax(w, axis=1)]  # (x, y, z, w): K's order
    return np.where(q[:, 3:] < 0.0, -q, q)


class KeyframeQuaternions:
    """The quaternion keyframes of an animation, computed together at the end.

    :meth:`add` takes a pose's rotation and returns the (still empty) list that is the
    keyframe's value; :meth:`fill` computes every quaternion at once
    (:func:`rotation_quaternions`) and writes it into its list, so that the animation holds
    what meshcat's per-frame ``set_transform`` would have put there.
    """

    def __init__(self) -> None:
        self._rotations: list[np.ndarray] = []
        self._values: list[list] = []

    def add(self, matrix: np.ndarray) -> list:
        self._rotations.append(np.array(matrix[:3, :3], dtype=float))
        value: list = []
        self._values.append(value)
        return value

    def fill(self) -> None:
        if not self._values:
            return
        for value, q in zip(self._values, rotation_quaternions(np.array(self._rotations)),
                            strict=True):  # fmt: skip
            value[:] = q  # NumPy floats, as meshcat's js_quaternion gives
        self._rotations, self._values = [], []


class FramePainter(Painter):
    """Poses written as keyframes of one frame of a ``meshcat.animation.Animation``.

    Position and quaternion come from the rigid matrix (meshcat's animation
    ``set_transform``: tracks ``position`` and ``quaternion``); scale is its own track
    (that ``set_transform`` keeps no scale). With ``quaternions`` (shared by the frames of
    one animation) the quaternions are left to :meth:`KeyframeQuaternions.fill`, which
    computes them all at once.
    """

    def __init__(self, frame, quaternions: KeyframeQuaternions | None = None) -> None:
        self.frame = frame
        self.quaternions = quaternions

    def set_pose(self, path: str, matrix: np.ndarray, scale=None) -> None:
        node = self.frame[path]
        matrix = np.asarray(matrix, dtype=float)
        if self.quaternions is None:
            node.set_transform(matrix)
        else:  # meshcat's AnimationFrameVisualizer.set_transform, its quaternion deferred
            clip, frame = node.get_clip(), node.current_frame
            clip.set_property(frame, "position", "vector3", list(matrix[:3, 3]))
            clip.set_property(frame, "quaternion", "quaternion", self.quaternions.add(matrix))
        if scale is not None:
            node.set_property("scale", "vector3", [float(s) for s in scale])

    def set_visible(self, path: str, visible: bool) -> None:
        self.frame[path].set_property("visible", "boolean", bool(visible))


# --- scene items ---------------------------------------------------------------------------


def _material(color: int, opacity: float = 1.0) -> mg.MeshPhongMaterial:
    if opacity < 1.0:
        return mg.MeshPhongMaterial(
            color=color, opacity=opacity, transparent=True, depthWrite=False
        )
    return mg.MeshPhongMaterial(color=color)


def meshcat_visualizer() -> type:
    """Pinocchio's ``MeshcatVisualizer`` class, imported without trimesh when viser is absent.

    ``pinocchio.visualize`` also imports its viser viewer, which imports trimesh (and with it
    scipy.spatial: ≈ 0.7 s) before it finds that viser is not installed. Without viser that
    viewer cannot be used, so trimesh is kept out of that one import (``sys.modules`` entry
    ``None``: its ``import`` fails at once, as the viewer expects) and then let in again.
    """
    blocked = (
        "pinocchio.visualize" not in sys.modules
        and "trimesh" not in sys.modules
        and find_spec("viser") is None
    )
    if blocked:
        sys.modules["trimesh"] = None
    try:
        from pinocchio.visualize import MeshcatVisualizer
    finally:
        if blocked:
            del sys.modules["trimesh"]
    return MeshcatVisualizer


class RobotItem:
    """The robot's visual geometry (URDF meshes and primitives) through Pinocchio's
    ``MeshcatVisualizer``; poses come from ``pin.updateGeometryPlacements``."""

    def __init__(self, robot: Robot, root: str = ROBOT_PATH) -> None:
        MeshcatVisualizer = meshcat_visualizer()
        self.robot = robot
        self.root = root
        self.visual_model = robot.visual_model
        self._mv = MeshcatVisualizer(robot.model, None, self.visual_model)
        self._data = robot.model.createData()
        self._gdata = pin.GeometryData(self.visual_model)
        self.paths = [
            f"{root}/visuals/{g.name}" for g in self.visual_model.geometryObjects
        ]  # MeshcatVisualizer.getViewerNodeName with rootNodeName=root
        self._scales = [self._scale(g) for g in self.visual_model.geometryObjects]  # fixed

    @property
    def geometry_count(self) -> int:
        """Number of visual geometry objects."""
        return len(self.paths)

    def draw(self, vis) -> None:
        """Send every geometry object of the robot (meshes read from their files)."""
        import warnings

        self._mv.initViewer(viewer=vis)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # unsupported shapes are skipped
            self._mv.loadViewerModel(rootNodeName=self.root)

    def placements(self, q: np.ndarray) -> list[tuple[str, np.ndarray, np.ndarray | None]]:
        """(path, rigid 4×4, scale or None) of every geometry object at q."""
        pin.forwardKinematics(self.robot.model, self._data, q)
        pin.updateGeometryPlacements(self.robot.model, self._data, self.visual_model, self._gdata)
        return [
            (path, oMg.homogeneous, scale)
            for path, oMg, scale in zip(self.paths, self._gdata.oMg, self._scales, strict=True)
        ]

    @staticmethod
    def _scale(geom) -> np.ndarray | None:
        """A geometry object's mesh scale (``None``: none, 1 on every axis)."""
        scale = np.asarray(geom.meshScale, dtype=float)
        return None if np.allclose(scale, 1.0) else scale

    def pose(self, painter: Painter, q: np.ndarray) -> None:
        for path, T, scale in self.placements(q):
            painter.set_pose(path, T, scale)


#: The surfaces drawn from points in world coordinates (sampled or meshed, not placed).
_SAMPLED = ("curve", "cloud", "mesh")


class SurfaceItem:
    """A translucent drawing of a :class:`~holoforce.constraints.geometry.SurfaceGeometry`.

    A plane is a thin square patch, a line a thin cylinder, a sphere a unit sphere scaled by
    its radius, a point a small ball. Patches and lines are centred on the projection of the
    ``anchor`` (the middle of the end-effector path) and sized ``2 * half_size``. A sampled
    ``"curve"`` is a polyline and a ``"cloud"`` a set of dots through its ``points``, a
    ``"mesh"`` the triangles ``faces`` of its vertices ``points`` (world coordinates, drawn as
    given: they do not move).
    """

    THICKNESS = 0.004

    def __init__(
        self,
        path: str,
        kind: str,
        color: int,
        anchor: np.ndarray,
        half_size: float,
        opacity: float = 0.35,
        points: np.ndarray | None = None,
        faces: np.ndarray | None = None,
    ) -> None:
        if kind not in ("plane", "line", "sphere", "point", *_SAMPLED):
            raise LogError(f"cannot draw a surface of kind {kind!r}")
        if kind in _SAMPLED and (points is None or len(points) < 2):
            raise LogError(f"a surface of kind {kind!r} needs at least 2 points")
        if kind == "mesh" and (faces is None or len(faces) < 1):
            raise LogError("a surface of kind 'mesh' needs at least one triangle")
        self.path, self.kind, self.color, self.opacity = path, kind, color, opacity
        self.points = None if points is None else np.asarray(points, dtype=float)
        self.faces = None if faces is None else np.asarray(faces, dtype=np.int64)
        self.anchor = np.asarray(anchor, dtype=float)
        self.half_size = float(half_size)
        self._rotation: tuple[bytes, np.ndarray] | None = None  # the last axis and its frame

    @classmethod
    def of(
        cls, path: str, surface, color: int, anchor: np.ndarray, half_size: float, opacity: float
    ) -> SurfaceItem:
        """The drawing of a :class:`~holoforce.constraints.geometry.SurfaceGeometry` (its kind,
        and the points and faces of a sampled one)."""
        return cls(
            path, surface.kind, color, anchor, half_size, opacity, surface.points, surface.faces
        )

    def draw(self, vis) -> None:
        size, th = 2.0 * self.half_size, self.THICKNESS
        if self.kind == "mesh":
            mesh = mg.TriangularMeshGeometry(self.points, self.faces)
            vis[self.path].set_object(mesh, _material(self.color, self.opacity))
            return
        if self.kind in ("curve", "cloud"):
            vis[self.path].set_object(_sampled_object(self.kind, self.points, self.color))
            return
        if self.kind == "plane":
            geometry = mg.Box([size, size, th])
        elif self.kind == "line":
            geometry = mg.Cylinder(size, radius=0.01)
        elif self.kind == "sphere":
            geometry = mg.Sphere(1.0)
        else:
            geometry = mg.Sphere(0.03)
        vis[self.path].set_object(geometry, _material(self.color, self.opacity))

    def placement(self, surface: SurfaceGeometry) -> tuple[np.ndarray, np.ndarray | None]:
        """(rigid 4×4, scale or None) drawing ``surface``."""
        if self.kind in _SAMPLED:
            return np.eye(4), None  # drawn in world coordinates
        p = np.asarray(surface.point, dtype=float)
        if self.kind == "plane":
            n = np.asarray(surface.normal, dtype=float)
            centre = self.anchor - float(n @ (self.anchor - p)) * n
            return homogeneous(self._frame(frame_for_normal, n), centre), None
        if self.kind == "line":
            d = np.asarray(surface.direction, dtype=float)
            centre = p + float(d @ (self.anchor - p)) * d
            return homogeneous(self._frame(frame_for_axis_y, d), centre), None
        if self.kind == "sphere":
            r = float(surface.radius)
            return homogeneous(None, p), np.array([r, r, r])
        return homogeneous(None, p), None

    def _frame(self, frame_for, axis: np.ndarray) -> np.ndarray:
        """``frame_for(axis)``, computed again only when the axis changes (a surface that
        only moves keeps its normal over every frame of an animation)."""
        key = axis.tobytes()
        if self._rotation is None or self._rotation[0] != key:
            self._rotation = (key, frame_for(axis))
        return self._rotation[1]

    def pose(self, painter: Painter, surface: SurfaceGeometry) -> None:
        T, scale = self.placement(surface)
        painter.set_pose(self.path, T, scale)

    def extent(self, surface: SurfaceGeometry) -> np.ndarray:
        """Points (k×3, world) bounding what is drawn of ``surface``: the patch's corners, the
        segment's ends, the sphere's box, the samples (for the camera to frame)."""
        if self.kind in _SAMPLED:
            return self.points
        T, scale = self.placement(surface)
        h = self.half_size
        if self.kind == "plane":
            local = np.array([[x, y, 0.0] for x in (-h, h) for y in (-h, h)])
        elif self.kind == "line":
            local = np.array([[0.0, -h, 0.0], [0.0, h, 0.0]])
        elif self.kind == "sphere":
            local = np.vstack([np.eye(3), -np.eye(3)]) * float(scale[0])
        else:
            local = np.zeros((1, 3))
        return local @ T[:3, :3].T + T[:3, 3]


def floor_grid(points: np.ndarray, up: np.ndarray, half: float) -> mg.LineSegments:
    """A square grid under ``points`` (k×3): in the plane normal to ``up`` (against gravity)
    through the lowest point, ``2 half`` wide around their centre, at a round spacing (0.05,
    0.1, 0.2, 0.5 m ...) giving about ten cells a side."""
    up = np.asarray(up, dtype=float) / np.linalg.norm(up)
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    R = frame_for_normal(up)  # columns: e1, e2 in the floor, up
    local = pts @ R
    centre = 0.5 * (local.min(axis=0) + local.max(axis=0))
    level = float(local[:, 2].min())
    raw = 2.0 * half / 10.0
    step = min(m * 10.0**e for e in range(-3, 3) for m in (1, 2, 5) if m * 10.0**e >= raw)
    lo = np.floor((centre[:2] - half) / step) * step
    count = int(np.ceil(2.0 * half / step))
    hi = lo + count * step
    segments = []
    for k in range(count + 1):
        a, b = lo + k * step
        segments += [[a, lo[1]], [a, hi[1]], [lo[0], b], [hi[0], b]]
    flat = np.column_stack([np.asarray(segments), np.full(len(segments), level)])
    world = (flat @ R.T).astype(np.float32).T
    return mg.LineSegments(
        mg.PointsGeometry(world), mg.LineBasicMaterial(color=FLOOR_COLOR, linewidth=1)
    )


class ArrowItem:
    """An arrow (cylinder shaft + cone head) from a point along a vector.

    Nodes: ``path`` (placed at the origin, its y axis along the vector), ``path/shaft``
    (a unit-height cylinder, scaled along y to the shaft length) and ``path/head`` (a cone
    moved to the end of the shaft).
    """

    def __init__(
        self, path: str, color: int, radius: float, head_length: float, opacity: float = 1.0
    ) -> None:
        self.path, self.color, self.opacity = path, color, float(opacity)
        self.radius, self.head_length = float(radius), float(head_length)

    def draw(self, vis) -> None:
        material = _material(self.color, self.opacity)
        vis[f"{self.path}/shaft/body"].set_object(mg.Cylinder(1.0, radius=self.radius), material)
        vis[f"{self.path}/shaft/body"].set_transform(homogeneous(None, [0.0, 0.5, 0.0]))
        head = mg.Cylinder(self.head_length, radiusTop=0.0, radiusBottom=2.5 * self.radius)
        vis[f"{self.path}/head/body"].set_object(head, material)
        vis[f"{self.path}/head/body"].set_transform(
            homogeneous(None, [0.0, 0.5 * self.head_length, 0.0])
        )

    def placement(self, origin: np.ndarray, vector: np.ndarray):
        """{node: (rigid 4×4, scale or None)} for an arrow from ``origin`` along ``vector``."""
        length = float(np.linalg.norm(vector))
        tiny = 1e-6
        if length < tiny:
            R, length = np.eye(3), tiny
        else:
            R = rotation_from_to(_Y, vector / length)
        head = min(self.head_length, length)
        shaft = length - head  # the head starts where the shaft ends; the tip is at length
        k = max(head / self.head_length, tiny)
        return {
            self.path: (homogeneous(R, origin), None),
            f"{self.path}/shaft": (np.eye(4), np.array([1.0, max(shaft, tiny), 1.0])),
            f"{self.path}/head": (homogeneous(None, [0.0, shaft, 0.0]), np.array([k, k, k])),
        }

    def pose(self, painter: Painter, origin: np.ndarray, vector: np.ndarray) -> None:
        for path, (T, scale) in self.placement(origin, vector).items():
            painter.set_pose(path, T, scale)


def _sampled_object(kind: str, points: np.ndarray, color: int):
    """A polyline (curve) or dots (cloud) through ``points`` (k×3)."""
    geometry = mg.PointsGeometry(np.asarray(points, dtype=np.float32).T)
    if kind == "curve":
        return mg.Line(geometry, mg.LineBasicMaterial(color=color))
    return mg.Points(geometry, mg.PointsMaterial(size=0.015, color=color))


# --- the trail ---------------------------------------------------------------------------------


class OnTopLine(mg.Line):
    """A line drawn after everything else and through it (so a surface never hides it)."""

    def lower(self):
        data = super().lower()
        data["object"]["renderOrder"] = 10
        return data


def trail_line(points: np.ndarray) -> OnTopLine:
    """The polyline through ``points`` (k×3) in :data:`TRAIL_COLOR`."""
    geometry = mg.PointsGeometry(np.asarray(points, dtype=np.float32).T)
    material = mg.LineBasicMaterial(color=TRAIL_COLOR, depthTest=False, transparent=True)
    return OnTopLine(geometry, material)


# --- text for the live viewer ----------------------------------------------------------------


class TextTexture(mg.Texture):
    """A texture of text drawn by the meshcat viewer on a 256×256 canvas (its ``_text`` type)."""

    def __init__(self, text: str, font_size: int = 48, font_face: str = "sans-serif") -> None:
        super().__init__()
        self.text, self.font_size, self.font_face = text, font_size, font_face

    def lower(self, object_data):
        return {
            "uuid": self.uuid,
            "type": "_text",
            "text": self.text,
            "font_size": self.font_size,
            "font_face": self.font_face,
        }


class PlaneGeometry(mg.Geometry):
    """A three.js PlaneGeometry (width × height in its x–y plane, normal +z)."""

    def __init__(self, width: float, height: float) -> None:
        super().__init__()
        self.width, self.height = width, height

    def lower(self, object_data):
        return {
            "uuid": self.uuid,
            "type": "PlaneGeometry",
            "width": self.width,
            "height": self.height,
            "widthSegments": 1,
            "heightSegments": 1,
        }


def text_object(text: str, size: float) -> mg.Mesh:
    """A square of side ``size`` showing ``text`` (transparent background)."""
    material = mg.MeshBasicMaterial(map=TextTexture(text), transparent=True, depthWrite=False)
    return mg.Mesh(PlaneGeometry(size, size), material)


@dataclass
class SceneDrawing:
    """The drawn items of a :class:`RunScene`; :meth:`pose` places them at a state."""

    scene: RunScene
    robot: RobotItem | None
    force_scale: float
    camera: CameraView
    true_surface: SurfaceItem | None = None
    nominal_surface: SurfaceItem | None = None
    force: ArrowItem | None = None
    desired_force: ArrowItem | None = None

    def pose(self, painter: Painter, state: SceneState) -> None:
        """Place the robot, surfaces and arrows at ``state``."""
        if self.robot is not None:
            self.robot.pose(painter, state.q)
        if self.true_surface is not None and state.true_surface is not None:
            self.true_surface.pose(painter, state.true_surface)
        if self.nominal_surface is not None and state.nominal_surface is not None:
            self.nominal_surface.pose(painter, state.nominal_surface)
        if self.force is not None and state.force is not None:
            self.force.pose(painter, state.contact, self.force_scale * state.force)
            if state.touching is not None:  # a unilateral contact: no arrow during lift-off
                painter.set_visible(self.force.path, state.touching)
        if self.desired_force is not None and state.desired_force is not None:
            self.desired_force.pose(painter, state.contact, self.force_scale * state.desired_force)
