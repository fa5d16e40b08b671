"""What the 3-D view draws of a run, and where: robot, surfaces, force arrows, trail, camera.

A :class:`RunScene` holds a log with the robot and the constraints of its run. For any time t
it gives a :class:`SceneState` (the configuration, the contact point, the measured and desired
Cartesian forces, the true and nominal surfaces) by linear interpolation of the log. It then
draws the scene once on a meshcat visualizer (:meth:`RunScene.draw`) and poses it at a state
through a :class:`Painter`: a :class:`LivePainter` sends transforms to a live viewer, a
:class:`FramePainter` writes them as keyframes of a ``meshcat.animation.Animation``.

The force on the robot is Aᵀλ (docs/theory.md#constrained-dynamics). For a constraint on a frame
point p(q),
φ = h(p, t) and A = G J_p with G = ∂h/∂p, so the Cartesian force at the contact is f = Gᵀλ.
G is recovered from the public A and J_p as G = A J_p⁺ (exact when J_p has full row rank 3,
and the in-range part of G otherwise, e.g. in the plane of a planar arm). λ > 0 pushes along
+∇φ: for a plane of unit normal n, f = λ n.

Surfaces come from the constraint: ``constraint.surface(t)`` describes a kind's own geometry
(a plane, line, sphere or point that follows t). A kind without one (``None``) that can mesh
its level set near the path (``surface_mesh``: an expression φ = h(p, t), marching cubes) is
drawn as that mesh; another (a user's φ(q, t)) as points of φ = 0 sampled near the logged path
(:func:`~holoforce.constraints.level_set.sampled_surface`: a curve, or a cloud of points),
once, at the run's first time. The path and the force arrows need only a contact point: a
``contact_point(q)`` method or a ``frame`` attribute of the constraint.

A unilateral contact (the MuJoCo engine) logs whether the tool touches (``extra.contact``).
During a lift-off the state's measured force is zero and the measured force arrow is hidden;
the desired force λd stays drawn (what the controller asks for).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..constraints.geometry import SurfaceGeometry, skew
from ..constraints.level_set import sampled_surface
from ..exceptions import LogError, ViewerError
from ..robot import Robot
from .items import (
    ARROW_FRACTION,
    DESIRED_FORCE_COLOR,
    DESIRED_FORCE_PATH,
    FLOOR_PATH,
    FORCE_COLOR,
    FORCE_PATH,
    NOMINAL_SURFACE_COLOR,
    NOMINAL_SURFACE_PATH,
    TRUE_SURFACE_COLOR,
    TRUE_SURFACE_PATH,
    ArrowItem,
    RobotItem,
    SceneDrawing,
    SurfaceItem,
    floor_grid,
    homogeneous,
)

# --- the camera ------------------------------------------------------------------------------


@dataclass(frozen=True)
class CameraView:
    """A camera looking at ``target`` from ``target + offset`` (world frame)."""

    target: np.ndarray
    offset: np.ndarray
    fov: float = 40.0  #: vertical field of view (degrees)

    def apply(self, vis) -> None:
        """Set meshcat's default camera through its scene paths.

        Pinocchio's ``setCamera*`` helpers call ``set_cam_pos``/``set_cam_target``, which
        meshcat 0.3.2 lacks. Its orbit controls always look at the world origin, so the
        scene is moved instead: ``/meshcat`` (everything drawn here), ``/Grid`` and ``/Axes``
        are shifted by −target, and the camera is placed at ``offset`` in the ``rotated``
        frame of ``/Cameras/default`` (a +90° turn about x: local (x, y, z) is world
        (x, −z, y)).
        """
        shift = homogeneous(None, -np.asarray(self.target, dtype=float))
        for path in ("/meshcat", "/Axes"):
            vis[path].set_transform(shift)
        # meshcat's own grid keeps its rotation in the node that a transform replaces (it
        # would land above a tall robot): the scene draws its own floor (items.floor_grid)
        vis["/Grid"].set_property("visible", False)
        w = self.offset
        camera = vis["/Cameras/default/rotated/<object>"]
        camera.set_property("position", [float(w[0]), float(w[2]), float(-w[1])])
        camera.set_property("fov", float(self.fov))

    @classmethod
    def framing(
        cls, points: np.ndarray, fov_deg: float = 40.0, extra: np.ndarray | None = None
    ) -> CameraView:
        """A view of all ``points`` (k×3) and ``extra`` (the drawn surface's extent), far
        enough that they fit the field of view; the direction comes from ``points`` only.

        If they lie in a plane (a planar arm), the camera looks at that plane from the side,
        turned 30° about the vertical and raised 15° so that surfaces normal to the plane are
        seen as bands, not edge-on; else it looks from an oblique direction.
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        seen = pts if extra is None else np.vstack([pts, np.asarray(extra, float).reshape(-1, 3)])
        lo, hi = seen.min(axis=0), seen.max(axis=0)
        target = 0.5 * (lo + hi)
        radius = max(0.5 * float(np.linalg.norm(hi - lo)), 0.3)
        direction = np.array([1.0, -1.4, 0.7])
        if len(pts) >= 3:
            _, sv, vt = np.linalg.svd(pts - pts.mean(axis=0), full_matrices=False)
            if vt.shape[0] == 3 and sv[0] > 0 and sv[-1] < 1e-3 * sv[0]:
                normal = vt[-1] if vt[-1] @ np.array([0.1, -1.0, 0.1]) > 0 else -vt[-1]
                direction = _turn(normal, math.radians(30.0), math.radians(15.0))
        direction = direction / np.linalg.norm(direction)
        distance = 1.35 * radius / math.sin(math.radians(fov_deg) / 2)
        return cls(target=target, offset=distance * direction, fov=fov_deg)


def _turn(direction: np.ndarray, yaw: float, pitch: float) -> np.ndarray:
    """``direction`` turned by ``yaw`` about the world z axis, then raised by ``pitch``."""
    c, s = math.cos(yaw), math.sin(yaw)
    d = np.array(
        [c * direction[0] - s * direction[1], s * direction[0] + c * direction[1], direction[2]]
    )
    horizontal = math.hypot(d[0], d[1])
    if horizontal < 1e-9:
        return d
    elevation = math.atan2(d[2], horizontal) + pitch
    return np.array(
        [
            d[0] / horizontal * math.cos(elevation),
            d[1] / horizontal * math.cos(elevation),
            math.sin(elevation),
        ]
    )


# --- the run -------------------------------------------------------------------------------


@dataclass(frozen=True)
class SceneState:
    """What is drawn at one time t."""

    t: float
    q: np.ndarray
    contact: np.ndarray | None = None  #: the constrained point (3,)
    force: np.ndarray | None = None  #: measured Cartesian force f = Gᵀλ (3,), N
    desired_force: np.ndarray | None = None  #: desired f_d = Gᵀλd (3,), N
    true_surface: SurfaceGeometry | None = None
    nominal_surface: SurfaceGeometry | None = None
    #: the tool touches the surface (a unilateral contact's log, e.g. the MuJoCo engine's);
    #: ``None``: the constraint is bilateral and always holds (the ideal plant)
    touching: bool | None = None


@dataclass
class RunScene:
    """A logged run with what is needed to draw it.

    Args:
        robot: the robot drawn (the plant's, i.e. the *true* robot when the constraint is
            uncertain, so that its contact point lies on the true surface).
        t, q, lam, lam_d: the log's time (N,), joint positions (N, n), force and desired
            force (N, m).
        true_constraint: the constraint the plant enforced (draws the true surface, gives
            the contact point and the force directions); ``None`` draws the robot only.
        nominal_constraint: the constraint the controller saw (draws the nominal surface).
        show_robot: draw the robot (off for a reference picture of the scene without it).
        contact: the log's contact state (N,) or (N, m), 1 where the tool touches a normal's
            surface (the MuJoCo engine's ``extra.contact``); ``None`` for a bilateral
            constraint. Where no normal touches, the state's force is zero and the measured
            force arrow is hidden (a lift-off).
    """

    robot: Robot
    t: np.ndarray
    q: np.ndarray
    lam: np.ndarray
    lam_d: np.ndarray
    true_constraint: object | None = None
    nominal_constraint: object | None = None
    show_robot: bool = True
    title: str = ""
    contact: np.ndarray | None = None
    _robot_item: RobotItem | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        self.t = _array(self.t, "t").reshape(-1)
        n = len(self.t)
        if n < 1:
            raise LogError("the log is empty: no time sample to draw")
        self.q = _array(self.q, "q")
        if self.q.ndim != 2 or self.q.shape[0] != n:
            raise LogError(f"log q has shape {self.q.shape}, expected ({n}, nq)")
        if self.q.shape[1] != self.robot.nq:
            raise LogError(
                f"log q has width {self.q.shape[1]} but robot {self.robot.name!r} has "
                f"nq = {self.robot.nq}: the log comes from another robot"
            )
        if not np.isfinite(self.q).all() or not np.isfinite(self.t).all():
            raise LogError("log t or q contains NaN or infinity: cannot draw it")
        for name in ("lam", "lam_d"):
            arr = _array(getattr(self, name), name)
            if arr.ndim == 1 and arr.size == n:
                arr = arr.reshape(n, 1)
            if arr.ndim != 2 or arr.shape[0] != n:
                raise LogError(f"log {name} has shape {arr.shape}, expected ({n}, m)")
            # a diverged run may end on a non-finite force: drawn as no arrow
            setattr(self, name, np.where(np.isfinite(arr), arr, 0.0))
        if self.contact is not None:
            contact = _array(self.contact, "contact")
            if contact.ndim == 1 and contact.size == n:
                contact = contact.reshape(n, 1)
            if contact.ndim != 2 or contact.shape[0] != n or not np.isfinite(contact).all():
                raise LogError(
                    f"log contact has shape {contact.shape} (or non-finite values), expected "
                    f"({n}, m) of 0/1"
                )
            self.contact = contact.max(axis=1)  # touching any normal's surface
        for c in (self.true_constraint, self.nominal_constraint):
            if c is not None and getattr(c, "m", self.lam.shape[1]) != self.lam.shape[1]:
                raise LogError(
                    f"log λ has {self.lam.shape[1]} columns but constraint "
                    f"{getattr(c, 'name', c)!r} has m = {c.m}: the log is from another run"
                )
        self._robot_item = RobotItem(self.robot) if self.show_robot else None
        self._trail_t, self._trail = self._sample_trail()
        self._sampled = {
            "true": self._sampled_surface(self.true_constraint),
            "nominal": self._sampled_surface(self.nominal_constraint),
        }

    # --- sampling ---------------------------------------------------------------------------

    @property
    def t0(self) -> float:
        return float(self.t[0])

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def frame_times(self, fps: float) -> np.ndarray:
        """Times t0, t0 + 1/fps, ..., and the last logged time."""
        times = self.t0 + np.arange(0.0, self.duration, 1.0 / fps)
        if times.size == 0 or times[-1] < self.t[-1] - 1e-12:
            times = np.append(times, self.t[-1])
        return times

    def _interp(self, arr: np.ndarray, t: float) -> np.ndarray:
        return np.array([np.interp(t, self.t, arr[:, j]) for j in range(arr.shape[1])])

    def state(self, t: float) -> SceneState:
        """The scene at time t (log interpolated linearly, clamped to its span)."""
        t = float(np.clip(t, self.t[0], self.t[-1]))
        q = self._interp(self.q, t)
        true_c, nom_c = self.true_constraint, self.nominal_constraint
        if true_c is None:
            return SceneState(t, q)
        contact = self._contact(q)
        G = self._force_map(q, t, contact)
        lam, lam_d = self._interp(self.lam, t), self._interp(self.lam_d, t)
        touching = self.touching(t)
        if touching is False:  # lift-off: no contact force (λ between two samples would blend)
            lam = np.zeros_like(lam)
        return SceneState(
            t,
            q,
            contact=contact,
            touching=touching,
            force=None if G is None else G.T @ lam,
            desired_force=None if G is None else G.T @ lam_d,
            true_surface=_surface(true_c, t) or self._sampled["true"],
            nominal_surface=None
            if nom_c is None
            else _surface(nom_c, t) or self._sampled["nominal"],
        )

    def touching(self, t: float) -> bool | None:
        """Whether the tool touches the surface at t (the nearest logged sample), ``None``
        without a logged contact state (a bilateral constraint always holds)."""
        if self.contact is None:
            return None
        k = int(np.argmin(np.abs(self.t - t)))
        return bool(self.contact[k] > 0.5)

    def _contact(self, q: np.ndarray, constraint=None) -> np.ndarray | None:
        """The contact point of ``constraint`` (default: the true one) at q, or ``None``."""
        c = self.true_constraint if constraint is None else constraint
        if hasattr(c, "contact_point"):
            p = c.contact_point(q)
            return None if p is None else np.asarray(p, dtype=float)
        frame = getattr(c, "frame", None)
        robot = self.robot if constraint is None else getattr(c, "robot", self.robot)
        return robot.frame_position(q, frame) if frame else None

    def _sampled_surface(self, constraint) -> SurfaceGeometry | None:
        """φ = 0 near the logged path, for a constraint that draws no surface: a mesh of the
        level set when the constraint can make one (an expression φ = h(p, t), m = 1), else
        points of it."""
        if constraint is None or _surface(constraint, self.t0) is not None:
            return None
        mesh = getattr(constraint, "surface_mesh", None)
        if mesh is not None and len(self._trail):
            surface = mesh(self._trail, self.t0)
            if surface is not None:
                return surface
        if not hasattr(constraint, "partition") or self._contact(self.q[0], constraint) is None:
            return None
        rows = np.arange(0, len(self.t), max(1, len(self.t) // 400))
        return sampled_surface(
            constraint, self.q[rows], self.t0, lambda q: self._contact(q, constraint)
        )

    def _force_map(self, q, t, contact) -> np.ndarray | None:
        """G (m×3) with A = G J_p, from the public A and the frame Jacobian (G = A J_p⁺)."""
        c = self.true_constraint
        frame = getattr(c, "frame", None)
        if frame is None or contact is None:
            return None
        A = np.asarray(c.jacobian(q, t), dtype=float)
        J = self.robot.frame_jacobian(q, frame)
        r = contact - self.robot.frame_position(q, frame)
        Jp = J[:3] - skew(r) @ J[3:]
        return A @ np.linalg.pinv(Jp, rcond=1e-8)

    def _sample_trail(self) -> tuple[np.ndarray, np.ndarray]:
        """(times, contact points (k×3)) at up to 2000 logged times; empty without a contact."""
        if self.true_constraint is None:
            return np.zeros(0), np.zeros((0, 3))
        rows = np.arange(0, len(self.t), max(1, len(self.t) // 2000))
        pts = [self._contact(self.q[k]) for k in rows]
        if any(p is None for p in pts):
            return np.zeros(0), np.zeros((0, 3))
        return self.t[rows], np.asarray(pts)

    # --- sizes ------------------------------------------------------------------------------

    def scene_points(self, samples: int = 12) -> np.ndarray:
        """Points that the camera must see: robot geometry at some times, and the trail."""
        idx = np.unique(np.linspace(0, len(self.t) - 1, samples).astype(int))
        pts = [np.zeros(3)]
        item = self._robot_item or RobotItem(self.robot)
        for k in idx:
            pts.extend(T[:3, 3] for _, T, _ in item.placements(self.q[k]))
            data = self.robot.model.createData()
            pin.forwardKinematics(self.robot.model, data, self.q[k])
            pts.extend(np.array(M.translation) for M in data.oMi)
        if len(self._trail):
            pts.extend(self._trail)
        return np.asarray(pts)

    def size(self) -> float:
        """A length scale of the scene (m): the largest distance of a scene point from the
        base, at least 0.3 m."""
        pts = self.scene_points()
        return max(float(np.max(np.linalg.norm(pts, axis=1))), 0.3)

    def force_scale(self, length: float) -> float:
        """Metres per newton so that the largest force (95th percentile) is ``length``."""
        if self.true_constraint is None:
            return 0.0
        mags = np.concatenate([np.abs(self.lam).max(axis=1), np.abs(self.lam_d).max(axis=1)])
        ref = float(np.percentile(mags, 95)) if mags.size else 0.0
        return length / ref if ref > 0 else 0.0

    # --- drawing ----------------------------------------------------------------------------

    def build(self, vis) -> SceneDrawing:
        """Draw every object once on ``vis`` and return what poses them."""
        size = self.size()
        arrow_len = ARROW_FRACTION * size
        points = self.scene_points()
        drawing = SceneDrawing(
            scene=self,
            robot=self._robot_item,
            force_scale=self.force_scale(arrow_len),
            camera=CameraView.framing(points),
        )
        if self._robot_item is not None:
            self._robot_item.draw(vis)
        if self.true_constraint is None:
            self._draw_floor(vis, points, drawing.camera)
            drawing.camera.apply(vis)
            return drawing
        first = self.state(self.t0)
        anchor = self._trail.mean(axis=0) if len(self._trail) else np.zeros(3)
        spread = (
            float(np.max(np.linalg.norm(self._trail - anchor, axis=1))) if len(self._trail) else 0
        )
        half = min(max(spread + 0.15 * size, 0.25 * size), 2.0 * size)
        if first.true_surface is not None:
            drawing.true_surface = SurfaceItem.of(
                TRUE_SURFACE_PATH, first.true_surface, TRUE_SURFACE_COLOR, anchor, half, 0.4
            )
            drawing.true_surface.draw(vis)
            # frame the part of the surface that is drawn, not only the robot and the path
            extent = drawing.true_surface.extent(first.true_surface)
            drawing.camera = CameraView.framing(points, extra=extent)
            points = np.vstack([points, extent])
        self._draw_floor(vis, points, drawing.camera)
        drawing.camera.apply(vis)
        if first.nominal_surface is not None:
            drawing.nominal_surface = SurfaceItem.of(
                NOMINAL_SURFACE_PATH, first.nominal_surface, NOMINAL_SURFACE_COLOR, anchor, half,
                0.25,
            )  # fmt: skip
            drawing.nominal_surface.draw(vis)
        if first.force is not None:
            radius, head = 0.012 * size, 0.06 * size
            drawing.force = ArrowItem(FORCE_PATH, FORCE_COLOR, radius, head)
            drawing.desired_force = ArrowItem(  # a translucent sheath around the measured one
                DESIRED_FORCE_PATH, DESIRED_FORCE_COLOR, 1.7 * radius, 1.1 * head, opacity=0.45
            )
            drawing.force.draw(vis)
            drawing.desired_force.draw(vis)
        return drawing

    def _draw_floor(self, vis, points: np.ndarray, camera: CameraView) -> None:
        """A grid under everything drawn, normal to the robot's gravity (z up if none)."""
        g = np.asarray(self.robot.model.gravity.linear, dtype=float)
        up = -g if np.linalg.norm(g) > 0 else np.array([0.0, 0.0, 1.0])
        half = 1.5 * float(np.linalg.norm(camera.offset)) * math.sin(math.radians(camera.fov) / 2)
        vis[FLOOR_PATH].set_object(floor_grid(points, up, half))

    @property
    def trail(self) -> np.ndarray:
        """The contact point along the run (k×3), empty without a constraint."""
        return self._trail

    @property
    def trail_times(self) -> np.ndarray:
        """The times of :attr:`trail` (k,)."""
        return self._trail_t


def _array(value, name: str) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise LogError(f"log {name} is not a numeric array") from None


def _surface(constraint, t: float) -> SurfaceGeometry | None:
    surface = getattr(constraint, "surface", None)
    if surface is None:
        return None
    return surface(float(t))


# --- frames of the animation ----------------------------------------------------------------

#: At most this many animation frames (a longer run gets a lower frame rate).
MAX_FRAMES = 6000


def frame_rate(scene: RunScene, fps: float) -> float:
    """Frames per simulated second: ``fps``, lowered so that a run has at most MAX_FRAMES."""
    if not (np.isfinite(fps) and fps > 0):
        raise ViewerError(f"fps must be a positive number, got {fps!r}")
    if scene.duration * fps > MAX_FRAMES:
        return MAX_FRAMES / scene.duration
    return float(fps)
