"""Desired motion q1d(t) from a task-space path of the contact point on the NOMINAL constraint.

The paper's desired motion q1d(t) lives in joint space: the n − m independent joints
(docs/theory.md#errors). A wiping task is written in task space instead: the contact point p
traces a circle or a figure-eight on the surface. This module turns such a path into q1d:

1. **The path** p_d(t) on the nominal surface at time t: a planar shape (x, y)(α) — a
   :class:`Circle`, :class:`FigureEight` or :class:`Segment` — run by a :class:`PhaseLaw`
   α(t) whose speed ramps up from zero (C², so q̇1d(0) and q̈1d(0) follow the surface only),
   mapped onto the surface by a :class:`SurfaceChart` (plane: a tangent frame; sphere: the
   exponential map at a pole; line: arc length along it). The chart follows the surface's
   nominal motion, so p_d(t) satisfies φ*(·, t) = 0.
2. **Inverse kinematics** at sample times t_k (:func:`solve_point_ik`): damped least squares
   on p(q) = p_d(t_k), warm-started from the previous sample, with the redundancy (n − 3
   directions) resolved toward a rest posture q_r in the nullspace of J_p:

       Δq = J_pᵀ (J_p J_pᵀ + μ² I)⁻¹ (p_d − p(q)) + (I − J_p⁺ J_p)(q_r − q).

   The fixed point is p(q) = p_d with (I − J_p⁺J_p)(q_r − q) = 0: the posture nearest q_r to
   first order, a smooth function of p_d, so the samples are samples of a smooth map.
3. **q1 samples and a C² spline** (:class:`holoforce.signals.Spline`) through q1(t_k), clamped at
   both ends to q̇1 = d/dt of the IK map (one-sided differences of converged IK solutions), so
   that q̇1d, q̈1d are the exact derivatives of the interpolant and agree with the path.
4. **Checks** on a grid twice as fine as the samples (every sample and every midpoint): the
   robot at q = (q1d(t), ψ*(q1d(t), t)) (the nominal constraint, as the law sees it) has its
   contact point within ``path_tolerance`` of p_d(t), A2* nonsingular, and every joint within
   its limits (less ``limit_margin``). Any failure is a :class:`TrajectoryError` naming the time,
   the joint and the value.

:func:`partition_conditioning` ranks the choices of q2 along the samples (the worst
σ_min(A2*)/σ_max(A*) of each m-subset of joints): the showcase scenarios take q2 from it.
:func:`task_space_from_spec` builds all of this from a scenario's ``[desired.q1]`` table with
``kind = "task_space"`` (see :data:`SPEC_KEYS`).
"""

from __future__ import annotations

import bisect
import itertools
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..constraints import Constraint, LineConstraint, PlaneConstraint, SphereConstraint
from ..exceptions import ConstraintError, TrajectoryError
from ..signals import CubicPieces, Signal, Spline

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: The ``kind`` of a scenario's ``[desired.q1]`` table handled by :func:`task_space_from_spec`.
TASK_SPACE_KIND = "task_space"

#: Path shapes by name (the ``path`` key of a spec).
PATHS = ("circle", "figure_eight", "segment")


# --- the time law and the shapes ---------------------------------------------------------------


class PhaseLaw:
    """α(t) = α0 + ω S(t): constant speed ω = 2π/period after a C² ramp from rest.

    S(t) = ∫₀ᵗ σ(τ/T_r) dτ with the quintic smoothstep σ(x) = 10x³ − 15x⁴ + 6x⁵ (σ = 1 for
    x ≥ 1), so Ṡ(0) = S̈(0) = 0 and S(t) = T_r/2 + (t − T_r) after the ramp.

    Args:
        period: time of one lap at full speed (s, > 0).
        ramp: duration T_r of the speed ramp (s, ≥ 0; 0 = full speed at once).
        phase: α0 (rad).
    """

    def __init__(self, period: float, ramp: float = 0.0, phase: float = 0.0) -> None:
        self.period = _positive(period, "period")
        self.ramp = _nonneg(ramp, "ramp")
        self.phase = _finite(phase, "phase")
        self.omega = 2.0 * math.pi / self.period

    def __call__(self, t: float) -> tuple[float, float, float]:
        """(α, α̇, α̈) at t ≥ 0."""
        T, w = self.ramp, self.omega
        if T == 0.0 or t >= T:
            S, dS, ddS = (t - 0.5 * T), 1.0, 0.0
        elif t <= 0.0:
            S, dS, ddS = 0.0, 0.0, 0.0
        else:
            x = t / T
            S = T * x**4 * (2.5 - 3.0 * x + x * x)
            dS = x**3 * (10.0 - 15.0 * x + 6.0 * x * x)
            ddS = x * x * (30.0 - 60.0 * x + 30.0 * x * x) / T
        return self.phase + w * S, w * dS, w * ddS


class PathShape(ABC):
    """A closed (or back-and-forth) planar curve c(α) = (x, y) in the surface's tangent chart."""

    #: False for a shape that stays on the chart's first axis (y ≡ 0): the only kind a line
    #: constraint (m = 2, one direction of motion) can follow.
    planar: bool = True

    @abstractmethod
    def point(self, alpha: float) -> np.ndarray:
        """(x, y) at phase α (m)."""


class Circle(PathShape):
    """x = r cos α, y = r sin α: a circle of radius r about the chart's centre."""

    def __init__(self, radius: float) -> None:
        self.radius = _positive(radius, "radius")

    def point(self, alpha: float) -> np.ndarray:
        return self.radius * np.array([math.cos(alpha), math.sin(alpha)])


class FigureEight(PathShape):
    """x = (w/2) sin α, y = (h/2) sin 2α (Gerono's lemniscate): it starts at the centre."""

    def __init__(self, width: float, height: float) -> None:
        self.width = _positive(width, "width")
        self.height = _positive(height, "height")

    def point(self, alpha: float) -> np.ndarray:
        half_w, half_h = 0.5 * self.width, 0.5 * self.height
        return np.array([half_w * math.sin(alpha), half_h * math.sin(2 * alpha)])


class Segment(PathShape):
    """x = (L/2) sin α, y = 0: back and forth along the chart's first axis, from the centre."""

    planar = False

    def __init__(self, length: float) -> None:
        self.length = _positive(length, "length")

    def point(self, alpha: float) -> np.ndarray:
        return np.array([0.5 * self.length * math.sin(alpha), 0.0])


# --- charts: the tangent coordinates of a nominal surface -------------------------------------


class SurfaceChart(ABC):
    """Maps tangent coordinates (x, y) at time t to a point of the nominal surface.

    The chart is anchored at ``center`` (projected onto the surface at t = 0) with its first
    axis along ``axis`` projected onto the tangent plane there; it moves with the surface's
    nominal motion, so every point it gives satisfies φ*(·, t) = 0.
    """

    @abstractmethod
    def to_world(self, xy: np.ndarray, t: float) -> np.ndarray:
        """The surface point (3,) of tangent coordinates ``xy`` at time t."""


def _tangent_axes(normal: np.ndarray, axis) -> tuple[np.ndarray, np.ndarray]:
    """(u, v): u = ``axis`` projected orthogonally to ``normal``, v = normal × u."""
    candidates = [axis] if axis is not None else [np.array([1.0, 0, 0]), np.array([0, 1.0, 0])]
    for a in candidates:
        a = np.asarray(a, dtype=float)
        u = a - (a @ normal) * normal
        if np.linalg.norm(u) > 1e-6:
            u = u / np.linalg.norm(u)
            return u, np.cross(normal, u)
    raise TrajectoryError(
        f"the path axis {np.asarray(axis).tolist()} is parallel to the surface normal "
        f"{normal.tolist()}: give an axis along the surface"
    )


class PlaneChart(SurfaceChart):
    """p = c0 + x u + y v + (c(t) − c(0)) n on the plane nᵀp = c(t)."""

    def __init__(self, plane: PlaneConstraint, center: np.ndarray, axis=None) -> None:
        self.plane = plane
        n = plane.normal
        c0 = plane.plane_offset(0.0)
        self.center = center - (n @ center - c0) * n
        self.u, self.v = _tangent_axes(n, axis)

    def to_world(self, xy, t):
        plane = self.plane
        shift = plane.plane_offset(t) - plane.plane_offset(0.0)
        return self.center + xy[0] * self.u + xy[1] * self.v + shift * plane.normal


class SphereChart(SurfaceChart):
    """The exponential map at the pole e: p = c(t) + R (cos(ρ/R) e + sin(ρ/R) w).

    ρ = ‖(x, y)‖ and w = (x u + y v)/ρ: geodesic polar coordinates, so a circle of radius r
    in the chart is the sphere's circle at geodesic distance r from the pole.
    """

    def __init__(self, sphere: SphereConstraint, center: np.ndarray, axis=None) -> None:
        self.sphere = sphere
        e = center - sphere.sphere_center(0.0)
        if np.linalg.norm(e) < 1e-9:
            raise TrajectoryError("the path centre is the sphere's centre: give a surface point")
        self.pole = e / np.linalg.norm(e)
        self.u, self.v = _tangent_axes(self.pole, axis)

    def to_world(self, xy, t):
        R = self.sphere.radius
        rho = math.hypot(xy[0], xy[1])
        direction = self.pole
        if rho > 0.0:
            w = (xy[0] * self.u + xy[1] * self.v) / rho
            direction = math.cos(rho / R) * self.pole + math.sin(rho / R) * w
        return self.sphere.sphere_center(t) + R * direction


class LineChart(SurfaceChart):
    """p = c(t) + (s0 + x) u on the line {c(t) + s u}; y must be 0 (one direction of motion)."""

    def __init__(self, line: LineConstraint, center: np.ndarray) -> None:
        self.line = line
        self.s0 = float(line.direction @ (center - line.line_point(0.0)))

    def to_world(self, xy, t):
        return self.line.line_point(t) + (self.s0 + xy[0]) * self.line.direction


class ManifoldChart(SurfaceChart):
    """Any constraint on a contact frame: the tangent plane moved onto the constraint along N.

    The tangent space at the centre c comes from the contact normals in the point's space,
    N = (A J_p⁺)ᵀ at the rest posture on φ = 0 (N = ∇ₚh when φ = h(p, t)). The chart point of
    (x, y) is the contact point where the line (m = 1; for m = 2, the normal plane) through
    x₀ = c + x u + y v along N meets the constraint: Newton with minimum-norm steps on

        p(q) − x₀ − N s = 0,   φ(q, t) = 0      (unknowns q and s ∈ Rᵐ; zero residual),

    warm-started from the previous point (quadratic convergence). For φ = h(p, t) this is the
    surface point above x₀ along the centre's normal; it moves with the surface through t.
    """

    #: Newton steps before the chart gives up (TrajectoryError).
    MAX_ITER = 50

    def __init__(self, constraint: Constraint, center: np.ndarray, rest: np.ndarray, axis=None):
        if constraint.m > 2:
            raise TrajectoryError(
                f"a task-space path needs a surface (m = 1) or a curve (m = 2); "
                f"{constraint.name!r} has m = {constraint.m}: its contact point cannot move"
            )
        self.constraint = constraint
        self.kin = PointKinematics(constraint)
        q0 = constraint.project(np.asarray(rest, dtype=float), 0.0)
        p0, Jp = self.kin(q0)
        G = constraint.jacobian(q0, 0.0) @ np.linalg.pinv(Jp)  # contact normals (m × 3)
        norms = np.linalg.norm(G, axis=1)
        if np.any(norms < 1e-12):
            raise TrajectoryError(
                f"{constraint.name!r}: the contact point does not change φ at the rest posture "
                "(∂φ/∂p = 0): no tangent space"
            )
        self.normals = (G / norms[:, None]).T  # N (3 × m)
        self.curve = constraint.m == 2
        if self.curve:
            d = np.cross(G[0], G[1])
            d = d / np.linalg.norm(d)
            if axis is not None and float(np.asarray(axis, dtype=float) @ d) < 0:
                d = -d
            self.u, self.v = d, np.zeros(3)
        else:
            self.u, self.v = _tangent_axes(self.normals[:, 0], axis)
        self._q, self._s = q0, np.zeros(constraint.m)
        c0 = np.asarray(center, dtype=float)
        self.center = c0 - self.normals @ (self.normals.T @ (c0 - p0))  # into the tangent plane
        self.center = self._solve(self.center, 0.0)

    def to_world(self, xy, t):
        return self._solve(self.center + xy[0] * self.u + xy[1] * self.v, float(t))

    def _solve(self, x0: np.ndarray, t: float) -> np.ndarray:
        c, N = self.constraint, self.normals
        m, n = c.m, c.n
        q, s = self._q.copy(), self._s.copy()
        K = np.zeros((3 + m, n + m))
        K[:3, n:] = -N
        residual = np.inf
        for _ in range(self.MAX_ITER):
            p, Jp = self.kin(q)
            phi, A, _ = c.residual(q, t)
            F = np.concatenate([p - x0 - N @ s, phi])
            residual = float(np.abs(F).max())
            if residual < 1e-13:
                self._q, self._s = q, s
                return p
            K[:3, :n], K[3:, :n] = Jp, A
            step = np.linalg.lstsq(K, -F, rcond=None)[0]  # the minimum-norm Newton step
            q, s = q + step[:n], s + step[n:]
        raise TrajectoryError(
            f"{c.name!r}: no configuration on the constraint along the normal through the path "
            f"point {np.round(x0, 5).tolist()} at t = {t:.4g} (residual {residual:.3g} after "
            f"{self.MAX_ITER} Newton steps: out of reach?)"
        )


def surface_chart(constraint: Constraint, center, axis=None, rest=None) -> SurfaceChart:
    """The chart of a nominal constraint on a contact frame.

    Planes, spheres and lines have closed-form charts; any other constraint that names a
    contact frame (an expression, a user's kind with ``frame``) the :class:`ManifoldChart`
    (starting from ``rest``, default its ``reference_q``).
    """
    center = np.asarray(center, dtype=float)
    if isinstance(constraint, PlaneConstraint):
        return PlaneChart(constraint, center, axis)
    if isinstance(constraint, SphereConstraint):
        return SphereChart(constraint, center, axis)
    if isinstance(constraint, LineConstraint):
        return LineChart(constraint, center)
    if has_contact_frame(constraint):
        start = constraint.reference_q if rest is None else np.asarray(rest, dtype=float)
        return ManifoldChart(constraint, center, start, axis)
    raise TrajectoryError(
        f"a task-space path needs a constraint on a contact frame; {constraint.name!r} "
        f"({type(constraint).__name__}) names none (give it a frame)"
    )


def has_contact_frame(constraint: Constraint) -> bool:
    """Whether the constraint names a contact frame (``frame``, ``frame_id``, ``local_point``)."""
    return (
        getattr(constraint, "frame", None) is not None
        and getattr(constraint, "frame_id", None) is not None
        and getattr(constraint, "local_point", None) is not None
    )


@dataclass(frozen=True)
class TaskSpacePath:
    """p_d(t) = chart(shape(α(t)), t): the contact point's path on the nominal surface."""

    chart: SurfaceChart
    shape: PathShape
    phase: PhaseLaw

    def __post_init__(self) -> None:
        curve = isinstance(self.chart, LineChart) or getattr(self.chart, "curve", False)
        if curve and self.shape.planar:
            raise TrajectoryError(
                f"a line constraint leaves one direction of motion: use the 'segment' path, "
                f"not a {type(self.shape).__name__}"
            )

    def position(self, t: float) -> np.ndarray:
        """p_d(t) (3,)."""
        return self.chart.to_world(self.shape.point(self.phase(t)[0]), t)


# --- inverse kinematics ------------------------------------------------------------------------


class PointKinematics:
    """p(q) and J_p(q) of a constraint's contact point, on a private ``pin.Data``."""

    def __init__(self, constraint: Constraint) -> None:
        self.model = constraint.robot.model
        self.data = self.model.createData()
        self.frame_id = constraint.frame_id
        self.local_point = np.asarray(constraint.local_point, dtype=float)

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(p, J_p) at q: J_p = J_v − [r]× J_ω with r = R o (LOCAL_WORLD_ALIGNED)."""
        J = pin.computeFrameJacobian(self.model, self.data, q, self.frame_id, _LWA)
        oMf = self.data.oMf[self.frame_id]
        r = oMf.rotation @ self.local_point
        Jp = J[:3] - np.cross(r, J[3:].T).T  # −[r]× J_ω: column-wise r × ω_j
        return oMf.translation + r, Jp


def solve_point_ik(
    kin: PointKinematics,
    target: np.ndarray,
    q0: np.ndarray,
    rest: np.ndarray,
    *,
    damping: float = 1e-4,
    tol: float = 1e-12,
    null_tol: float = 1e-10,
    max_iter: int = 200,
) -> np.ndarray:
    """q with p(q) = target, nearest ``rest`` in the nullspace (module docstring, step 2).

    Raises:
        TrajectoryError: no convergence (the target is out of reach or at a singularity).
    """
    q = np.array(q0, dtype=float)
    mu2 = damping * damping
    for _ in range(max_iter):
        p, Jp = kin(q)
        e = target - p
        task = Jp.T @ np.linalg.solve(Jp @ Jp.T + mu2 * np.eye(3), e)
        null = rest - q
        null = null - np.linalg.pinv(Jp) @ (Jp @ null)
        q = q + task + null
        if float(e @ e) <= tol * tol and float(null @ null) <= null_tol * null_tol:
            return q
    p, _ = kin(q)
    raise TrajectoryError(
        f"inverse kinematics did not converge to the path point {np.round(target, 5).tolist()}: "
        f"‖p − p_d‖ = {np.linalg.norm(target - p):.3g} m after {max_iter} iterations (out of "
        "reach or at a singularity?)"
    )


# --- the q1d signal ---------------------------------------------------------------------------


@dataclass(frozen=True)
class TrajectoryReport:
    """What the checks of step 4 measured."""

    max_path_error: float  #: max ‖p(q) − p_d(t)‖ on the check grid (m)
    max_phi: float  #: max |φ*| at the checked q (must be ~0: q2 = ψ*(q1, t))
    min_limit_margin: float  #: smallest distance of a joint to its limits (rad or m)
    min_limit_joint: str  #: the joint where that margin is reached
    worst_a2_ratio: float  #: min σ_min(A2*)/σ_max(A*) along the checks
    samples: int  #: IK samples
    checks: int  #: check points


class TaskSpaceTrajectory(Signal):
    """q1d(t): a C² spline through the q1 of IK solutions of a task-space path.

    Build it with :func:`task_space_q1d`. Attributes: ``path``, ``times`` (K,), ``q`` (K, n)
    the IK samples, ``q1`` (K, n − m), ``spline`` (:class:`~holoforce.signals.Spline`),
    ``report`` (:class:`TrajectoryReport`), ``t_end`` (the last time it is defined for).
    """

    def __init__(self, path, times, q, q1, spline: Spline, report, partition, joint_names):
        self.path = path
        self.times = times
        self.q = q
        self.q1 = q1
        self.spline = spline
        self.report = report
        self.partition = partition
        self.joint_names = list(joint_names)
        self.size = q1.shape[1]
        self.t_end = float(times[-1])
        pp = spline.piecewise  # scipy CubicSpline: coefficients c[k, i, :] of (t − x_i)^(3 − k)
        self._breaks = pp.x.tolist()
        self._c = np.ascontiguousarray(np.moveaxis(pp.c, 1, 0))  # (intervals, 4, size)

    def cubic_pieces(self) -> CubicPieces:
        """The spline's pieces as :meth:`__call__` evaluates them (Horner, on [0, t_end])."""
        c = self._c.view()
        c.flags.writeable = False
        return CubicPieces(np.array(self._breaks), c, 0.0, self.t_end, "the task-space q1d")

    def _segment(self, t: float):
        if not 0.0 <= t <= self.t_end:
            raise TrajectoryError(self.cubic_pieces().out_of_range(t))
        i = min(max(bisect.bisect_right(self._breaks, t) - 1, 0), len(self._c) - 1)
        return self._c[i], t - self._breaks[i]

    def __call__(self, t: float):
        c, h = self._segment(float(t))
        c0, c1, c2, c3 = c
        x = ((c0 * h + c1) * h + c2) * h + c3
        dx = (3.0 * c0 * h + 2.0 * c1) * h + c2
        ddx = 6.0 * c0 * h + 2.0 * c1
        return x, dx, ddx

    def value(self, t: float) -> np.ndarray:
        return self(t)[0]

    def first(self, t: float) -> np.ndarray:
        return self(t)[1]

    def second(self, t: float) -> np.ndarray:
        return self(t)[2]


def task_space_q1d(
    constraint: Constraint,
    path: TaskSpacePath,
    duration: float,
    *,
    rest=None,
    sample_rate: float = 50.0,
    path_tolerance: float = 1e-4,
    limit_margin: float = 0.0,
    difference_step: float = 1e-3,
) -> TaskSpaceTrajectory:
    """q1d(t) on [0, ``duration``] that makes the contact point follow ``path`` on φ*.

    Args:
        constraint: the NOMINAL constraint (a plane, sphere or line on a robot frame); its
            partition says which joints are q1.
        path: the task-space path (its chart must be on this constraint).
        duration: the time span to cover (s); two more samples are added past it.
        rest: the rest posture of the redundancy resolution (default ``reference_q``).
        sample_rate: IK samples per second.
        path_tolerance: largest accepted ‖p − p_d‖ between samples (m).
        limit_margin: joints must stay this far inside their limits (rad or m).
        difference_step: step of the one-sided differences for the end derivatives (s).

    Raises:
        TrajectoryError: IK fails, the path leaves the joint limits or ``path_tolerance``, or
            the partition becomes singular along it (the message names time and joint).
    """
    if not has_contact_frame(constraint):
        raise TrajectoryError(
            f"a task-space path needs a constraint on a robot frame; {constraint!r} has none"
        )
    duration = _positive(duration, "duration")
    sample_rate = _positive(sample_rate, "sample_rate")
    robot = constraint.robot
    n = robot.nv
    part = constraint.partition
    rest = constraint.reference_q.copy() if rest is None else _vector(rest, n, "rest")
    kin = PointKinematics(constraint)
    dt = 1.0 / sample_rate
    count = math.ceil(duration * sample_rate - 1e-9) + 2
    times = np.arange(count + 1) * dt
    qs = np.empty((len(times), n))
    q = rest.copy()
    for k, t in enumerate(times):
        q = _ik(kin, path, float(t), q, rest)
        qs[k] = q
    _check_limits(robot, qs, times, limit_margin)
    h = _positive(difference_step, "difference_step")
    d0 = _one_sided(kin, path, rest, qs[0], 0.0, h)
    d1 = _one_sided(kin, path, rest, qs[-1], float(times[-1]), -h)
    q1 = qs[:, part.q1]
    spline = Spline(times, q1, bc_type=((1, d0[part.q1]), (1, d1[part.q1])))
    try:
        _check_q2(constraint, qs, times)
        report = _check_grid(constraint, kin, path, spline, times, limit_margin, path_tolerance)
    finally:
        constraint.reset_warm_start()  # the law's first ψ* starts afresh, from reference_q
    return TaskSpaceTrajectory(path, times, qs, q1, spline, report, part, robot.joint_names)


def _ik(kin, path, t, q0, rest):
    try:
        return solve_point_ik(kin, path.position(t), q0, rest)
    except TrajectoryError as exc:
        raise TrajectoryError(f"task-space path at t = {t:g} s: {exc}") from None


def _one_sided(kin, path, rest, q0, t, h):
    """dq/dt of the IK map at t by a one-sided 2nd-order difference (h < 0: backwards)."""
    qa = _ik(kin, path, t + h, q0, rest)
    qb = _ik(kin, path, t + 2 * h, qa, rest)
    return (-3.0 * q0 + 4.0 * qa - qb) / (2.0 * h)


def _check_limits(robot, qs, times, margin) -> tuple[float, str]:
    lo = robot.model.lowerPositionLimit + margin
    hi = robot.model.upperPositionLimit - margin
    names = robot.joint_names
    bad = (qs < lo) | (qs > hi)
    if bad.any():
        k, j = (int(x[0]) for x in np.nonzero(bad))
        raise TrajectoryError(
            f"the task-space path leaves the joint limits at t = {times[k]:g} s: joint "
            f"{names[j]!r} = {qs[k, j]:.4f} outside [{lo[j]:.4f}, {hi[j]:.4f}]"
            + (f" (limits less a margin of {margin:g})" if margin else "")
        )
    margins = np.minimum(qs - robot.model.lowerPositionLimit, robot.model.upperPositionLimit - qs)
    j = int(np.argmin(margins.min(axis=0)))
    return float(margins.min()), names[j]


def _check_q2(constraint, qs, times) -> None:
    """The IK's q2 is ψ*(q1, t) (the same branch the law will use)."""
    part = constraint.partition
    for q, t in zip(qs, times, strict=True):
        q2 = _psi(constraint, q[part.q1], float(t), q[part.q2])
        if np.max(np.abs(q2 - q[part.q2])) > 1e-6:
            raise TrajectoryError(
                f"at t = {t:g} s the IK posture is not on the branch ψ* of the partition "
                f"(q2 = {np.round(q[part.q2], 5).tolist()}, ψ* = {np.round(q2, 5).tolist()})"
            )


def _psi(constraint, q1, t, guess=None):
    try:
        return constraint.psi(q1, t, q2_guess=guess)
    except ConstraintError as exc:
        raise TrajectoryError(f"task-space q1d at t = {t:g} s: {exc}") from None


def _check_grid(constraint, kin, path, spline, times, margin, tolerance) -> TrajectoryReport:
    robot = constraint.robot
    part = constraint.partition
    grid = np.union1d(times, 0.5 * (times[1:] + times[:-1]))
    grid = grid[grid <= times[-1]]
    qs = np.empty((len(grid), robot.nv))
    worst_err = worst_phi = 0.0
    worst_ratio = math.inf
    constraint.reset_warm_start()
    q2 = None
    for k, t in enumerate(grid):
        t = float(t)
        q1 = spline.value(t)
        q2 = _psi(constraint, q1, t, q2)
        q = part.join(q1, q2)
        qs[k] = q
        p, _ = kin(q)
        err = float(np.linalg.norm(p - path.position(t)))
        if err > tolerance:
            raise TrajectoryError(
                f"between the IK samples the spline leaves the path by {err:.3g} m at t = "
                f"{t:g} s (tolerance {tolerance:g} m): raise sample_rate"
            )
        phi, A, _ = constraint.residual(q, t)
        s = np.linalg.svd(A[:, part.q2], compute_uv=False)
        ratio = float(s[-1] / np.linalg.norm(A, 2))
        if ratio * constraint.max_condition < 1.0:
            raise TrajectoryError(
                f"the partition q2 = {part.names(robot.joint_names)[1]} is singular along the "
                f"path at t = {t:g} s (σ_min(A2*)/‖A*‖ = {ratio:.3g})"
            )
        worst_err = max(worst_err, err)
        worst_phi = max(worst_phi, float(np.max(np.abs(phi))))
        worst_ratio = min(worst_ratio, ratio)
    margin_min, joint = _check_limits(robot, qs, grid, margin)
    return TrajectoryReport(
        worst_err, worst_phi, margin_min, joint, worst_ratio, len(times), len(grid)
    )


# --- the choice of q2 --------------------------------------------------------------------------


def partition_conditioning(
    constraint: Constraint, qs: np.ndarray, times: Sequence[float] | None = None
) -> list[tuple[tuple[str, ...], float]]:
    """Each choice of the m dependent joints q2 with its worst σ_min(A2*)/σ_max(A*) along ``qs``.

    A larger value means a better-conditioned A2* and a smaller ‖J*‖ = ‖[I; −A2*⁻¹A1*]‖
    along the motion. Sorted best first.
    """
    qs = np.atleast_2d(np.asarray(qs, dtype=float))
    ts = np.zeros(len(qs)) if times is None else np.asarray(times, dtype=float)
    names = constraint.robot.joint_names
    As = [constraint.residual(q, float(t))[1] for q, t in zip(qs, ts, strict=True)]
    norms = [np.linalg.norm(A, 2) for A in As]
    out = []
    for combo in itertools.combinations(range(constraint.n), constraint.m):
        cols = list(combo)
        worst = min(
            float(np.linalg.svd(A[:, cols], compute_uv=False)[-1] / s)
            for A, s in zip(As, norms, strict=True)
        )
        out.append((tuple(names[j] for j in combo), worst))
    out.sort(key=lambda item: -item[1])
    return out


# --- from a scenario's [desired.q1] table -----------------------------------------------------

#: The keys of a ``kind = "task_space"`` table and what each expects.
SPEC_KEYS: dict[str, str] = {
    "kind": f"'{TASK_SPACE_KIND}'",
    "path": f"one of {list(PATHS)}",
    "radius": "circle: its radius (m, > 0)",
    "width": "figure_eight: its width along the axis (m, > 0)",
    "height": "figure_eight: its height across the axis (m, > 0)",
    "length": "segment: its length (m, > 0)",
    "period": "time of one lap at full speed (s, > 0)",
    "ramp": "duration of the speed ramp from rest (s, ≥ 0; default period/4)",
    "phase": "initial phase α0 (rad, default 0)",
    "center": "the path's centre (3 numbers, m; default the contact point at rest)",
    "axis": "the path's first axis (3 numbers; projected onto the surface; default world x)",
    "rest": "the rest posture of the redundancy resolution (n numbers; default reference_q)",
    "sample_rate": "IK samples per second (default 50)",
    "duration": "time span covered (s; default the scenario's simulation.duration)",
    "path_tolerance": "largest path error between samples (m, default 1e-4)",
    "limit_margin": "distance kept from the joint limits (rad, default 0)",
}

_SHAPE_KEYS = {"circle": ("radius",), "figure_eight": ("width", "height"), "segment": ("length",)}


def is_task_space_spec(spec: Any) -> bool:
    """Whether a ``[desired.q1]`` value is a task-space table (checked by the builder)."""
    return isinstance(spec, Mapping) and spec.get("kind") == TASK_SPACE_KIND


def check_task_space_table(spec: Any) -> None:
    """Check a ``kind = "task_space"`` table without a robot (keys, path, sizes, numbers).

    The one check of the table: the scenario layer calls it when a scenario is loaded, and
    :func:`task_space_from_spec` before it builds. What needs the robot (the centre, the
    rest posture, the IK) is checked when the path is built.

    Raises:
        TrajectoryError: not such a table, an unknown or missing key, or a wrong value.
    """
    if not is_task_space_spec(spec):
        raise TrajectoryError(f"not a task-space spec (kind = '{TASK_SPACE_KIND}'): {spec!r}")
    unknown = sorted(set(spec) - set(SPEC_KEYS))
    if unknown:
        valid = ", ".join(f"{k} ({v})" for k, v in SPEC_KEYS.items())
        raise TrajectoryError(f"unknown key {unknown[0]!r} in a task-space q1d; valid: {valid}")
    kind = spec.get("path")
    if kind not in PATHS:
        raise TrajectoryError(f"key 'path': expected one of {list(PATHS)}, got {kind!r}")
    for key in ("radius", "width", "height", "length"):
        if key in spec and key not in _SHAPE_KEYS[kind]:
            raise TrajectoryError(f"key {key!r} does not apply to a {kind} path")
    for key in (*_SHAPE_KEYS[kind], "period"):
        _positive(_require(spec, key, kind), key)
    for key in ("duration", "path_tolerance", "sample_rate"):
        if key in spec:
            _positive(spec[key], key)
    for key in ("ramp", "limit_margin"):
        if key in spec:
            _nonneg(spec[key], key)
    if "phase" in spec:
        _finite(spec["phase"], "phase")
    for key in ("center", "axis"):
        if key in spec:
            _vector(spec[key], 3, key)


def task_space_from_spec(
    spec: Mapping[str, Any], constraint: Constraint, duration: float | None = None
) -> TaskSpaceTrajectory:
    """Build q1d(t) from a ``kind = "task_space"`` table (:data:`SPEC_KEYS`) on ``constraint``.

    Raises:
        TrajectoryError: an unknown or missing key, a wrong value, or a failed check.
    """
    check_task_space_table(spec)
    kind = spec["path"]
    sizes = [_positive(spec[k], k) for k in _SHAPE_KEYS[kind]]
    shape = {"circle": Circle, "figure_eight": FigureEight, "segment": Segment}[kind](*sizes)
    period = _positive(spec["period"], "period")
    phase = PhaseLaw(period, spec.get("ramp", period / 4.0), spec.get("phase", 0.0))
    n = constraint.robot.nv
    rest = _vector(spec["rest"], n, "rest") if "rest" in spec else constraint.reference_q.copy()
    if "center" in spec:
        center = _vector(spec["center"], 3, "center")
    elif has_contact_frame(constraint):
        center = PointKinematics(constraint)(rest)[0]
    else:
        raise TrajectoryError(
            f"a task-space path needs a constraint on a contact frame, not {constraint!r} "
            "(give it a frame)"
        )
    axis = _vector(spec["axis"], 3, "axis") if "axis" in spec else None
    chart = surface_chart(constraint, center, axis, rest)
    path = TaskSpacePath(chart, shape, phase)
    span = spec.get("duration", duration)
    if span is None:
        raise TrajectoryError("key 'duration': the time span to cover is required")
    return task_space_q1d(
        constraint,
        path,
        _positive(span, "duration"),
        rest=rest,
        sample_rate=spec.get("sample_rate", 50.0),
        path_tolerance=_positive(spec.get("path_tolerance", 1e-4), "path_tolerance"),
        limit_margin=_nonneg(spec.get("limit_margin", 0.0), "limit_margin"),
    )


# --- small checks ------------------------------------------------------------------------------


def _require(spec, key, kind):
    if key not in spec:
        raise TrajectoryError(f"missing key {key!r} for a {kind} path ({SPEC_KEYS[key]})")
    return spec[key]


def _finite(x, name: str) -> float:
    if isinstance(x, bool):
        raise TrajectoryError(f"key {name!r}: expected a number, got {x!r}")
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise TrajectoryError(f"key {name!r}: expected a number, got {x!r}") from None
    if not math.isfinite(v):
        raise TrajectoryError(f"key {name!r}: expected a finite number, got {x!r}")
    return v


def _positive(x, name: str) -> float:
    v = _finite(x, name)
    if not v > 0:
        raise TrajectoryError(f"key {name!r}: expected a number > 0, got {x!r}")
    return v


def _nonneg(x, name: str) -> float:
    v = _finite(x, name)
    if v < 0:
        raise TrajectoryError(f"key {name!r}: expected a number >= 0, got {x!r}")
    return v


def _vector(x, size: int, name: str) -> np.ndarray:
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise TrajectoryError(f"key {name!r}: expected {size} numbers, got {x!r}") from None
    if arr.shape != (size,) or not np.isfinite(arr).all():
        raise TrajectoryError(f"key {name!r}: expected {size} finite numbers, got {x!r}")
    return arr
