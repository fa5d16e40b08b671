"""A point of a robot frame held on a surface: the base of the ready-made geometric kinds.

The constrained point is p(q) = p_f(q) + R_f(q) o, the origin of frame f moved by the fixed
offset o given in that frame. With J_f = [J_v; J_ω] the frame Jacobian (LOCAL_WORLD_ALIGNED,
linear rows first) and r = R_f o:

    ṗ  = J_p q̇,           J_p = J_v − [r]× J_ω
    p̈  = J_p q̈ + a₀,      a₀ = J̇_p q̇,   J̇_p = J̇_v − [ṙ]× J_ω − [r]× J̇_ω,   ṙ = ω × r.

A surface is φ(q, t) = h(p(q), t) ∈ Rᵐ with G = ∂h/∂p (m×3). Then
(docs/theory.md#constrained-dynamics)

    A = G J_p,   ∂φ/∂t = ∂h/∂t,   Ȧ = G J̇_p + Ġ J_p,   drift = φ̈ − A q̈ = G a₀ + (curvature terms).

A subclass implements :meth:`FrameConstraint._residual` (h, G, ∂h/∂t at p), and either
:meth:`FrameConstraint._h_tt` (∂²h/∂t² when G is constant: planes, lines, points) or
:meth:`FrameConstraint._rates` (Ȧ and the drift, when G varies: spheres), plus
:meth:`surface` and :meth:`perturbed`. All of φ, A, ∂φ/∂t, Ȧ and the drift then come from one cached
:class:`~holoforce.robot.Configuration`.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from collections.abc import Mapping
from typing import ClassVar

import numpy as np
import pinocchio as pin

from ..exceptions import ConstraintDefinitionError
from ..robot import Configuration, Robot
from .constraint import Constraint, ConstraintValues
from .definition import TableDefined
from .geometry import (
    finite_scalar,
    finite_vector,
    point_transform,
    rotation_about,
    skew,
    tilt_axis,
)
from .table import TableReader

#: The [uncertainty] key of a shift of a line, a sphere's centre or a point (offset_argument).
OFFSET_KEY = {"offset": "a list of 3 numbers (m)"}

#: The [uncertainty] keys of a tilt (planes and lines).
TILT_KEYS = {
    "tilt_deg": "a number (degrees)",
    "tilt_axis": "a non-zero list of 3 numbers",
    "tilt_pivot": "a list of 3 numbers",
}

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_frame_jacobian = pin.computeFrameJacobian


class FrameConstraint(TableDefined, Constraint):
    """φ(q, t) = h(p(q), t) for the point p of a robot frame (plus an offset in that frame).

    Args:
        robot: the robot.
        frame: name of the frame in contact (:class:`~holoforce.exceptions.UnknownFrameError`
            lists the valid names).
        m: number of scalar constraints.
        local_point: offset o of the contact point in the frame (default: the origin).
        **kwargs: ``partition``, ``reference_q``, ``name``, ... of :class:`Constraint`.

    In a definition table a kind also has ``frame`` and ``local_point`` at the top.
    """

    TABLE_KEYS: ClassVar[dict[str, str]] = {
        "frame": "a frame name (string)",
        "local_point": "a list of 3 numbers (m, in the frame)",
    }

    def __init__(self, robot: Robot, frame: str, m: int, *, local_point=None, **kwargs) -> None:
        super().__init__(robot, m, **kwargs)
        self.frame_id = robot.frame_id(frame)  # UnknownFrameError listing the frames
        self.frame = frame
        lp = np.zeros(3) if local_point is None else local_point
        self.local_point = finite_vector(lp, 3, f"{self.name}: local_point")
        self._has_offset = bool(np.any(self.local_point))
        self._constant_gradient = type(self)._rates is FrameConstraint._rates
        self._reference_point: np.ndarray | None = None
        self.reach = reach_bound(robot, self.frame_id, self.local_point)
        # Rows of G have unit norm and ‖∂²p/∂q2²‖ ≤ reach per pair of joints, so a step δ in
        # the m joints q2 has |φᵢ − linear| ≤ ½ (m · reach) ‖δ‖² (a kind may override).
        self.curvature_bound = None if self.reach is None else self.m * self.reach

    @property
    def has_offset(self) -> bool:
        """Whether the contact point is offset from the frame's origin (o ≠ 0)."""
        return self._has_offset

    # --- what a kind implements -------------------------------------------------------------

    @abstractmethod
    def _residual(self, p: np.ndarray, t: float):
        """(h, G, ∂h/∂t) at the point p and time t: shapes (m,), (m, 3), (m,)."""

    def _h_tt(self, t: float):
        """∂²h/∂t² at t (m,), or ``None`` when zero (a surface at rest)."""
        return None

    def _rates(self, p, Jp, Jdp, dq, G, t: float):
        """(Ȧ, drift) for a constant G: Ȧ = G J̇_p, drift = Ȧ q̇ + ∂²h/∂t².

        A kind whose G depends on p overrides this (adding Ġ J_p and the curvature term).
        """
        A_dot = G.dot(Jdp)
        drift = A_dot.dot(dq)
        h_tt = self._h_tt(t)
        return A_dot, (drift if h_tt is None else drift + h_tt)

    @classmethod
    def _surface_arguments(cls, reader: TableReader, table: Mapping) -> dict:
        """The constructor's surface arguments read from [nominal] (each kind)."""
        raise NotImplementedError

    @classmethod
    def nominal_arguments(cls, reader: TableReader, data: Mapping, table: Mapping) -> dict:
        return {
            "frame": reader.frame(data),
            "local_point": reader.vector(data, "local_point", 3),
            **cls._surface_arguments(reader, table),
        }

    def perturbed(self, **deltas) -> FrameConstraint:
        """The same kind with parameter deltas (see each kind); used for the true constraint."""
        raise ConstraintDefinitionError(f"{type(self).__name__} has no parameters to perturb")

    # --- point kinematics -------------------------------------------------------------------

    def contact_point(self, q) -> np.ndarray:
        """World position of the constrained point p(q) (3,)."""
        config = Configuration(self.robot, q, None)
        return self._point(config, False)[0].copy()

    def _point(self, config: Configuration, rates: bool):
        """(p, J_p, J̇_p or None) from a cached configuration."""
        fid = self.frame_id
        Jf = config.frame_jacobian(fid)
        p = config.frame_position(fid)
        if not self._has_offset:
            return p, Jf[:3], (config.frame_jacobian_dot(fid)[:3] if rates else None)
        r = config.frame_rotation(fid).dot(self.local_point)
        B = point_transform(r)  # [I  −[r]×]: J_p = B J_f
        Jp = B.dot(Jf)
        if not rates:
            return p + r, Jp, None
        Jw = Jf[3:]
        rdot = B[:, 3:].dot(Jw.dot(config.dq))  # ṙ = ω × r = −[r]× ω
        # J̇_p = B J̇_f − [ṙ]× J_ω
        Jdp = B.dot(config.frame_jacobian_dot(fid)) - skew(rdot).dot(Jw)
        return p + r, Jp, Jdp

    # --- the Constraint interface -----------------------------------------------------------

    def evaluate(self, config: Configuration, t: float, need_rates: bool = True):
        """φ, A, ∂φ/∂t, Ȧ and drift, all from one configuration (no finite differences)."""
        dq = config.dq
        rates = need_rates and dq is not None
        if self._has_offset:
            p, Jp, Jdp = self._point(config, rates)
        else:  # the hot path, inlined
            fid = self.frame_id
            p = config.frame_position(fid)
            Jp = config.frame_jacobian(fid)[:3]
            Jdp = config.frame_jacobian_dot(fid)[:3] if rates else None
        phi, G, phi_t = self._residual(p, t)
        A = G.dot(Jp)
        if not rates:
            return ConstraintValues(phi, A, phi_t, None, None)
        if self._constant_gradient:  # Ȧ = G J̇_p
            A_dot = G.dot(Jdp)
            drift = A_dot.dot(dq)
            h_tt = self._h_tt(t)
            if h_tt is not None:
                drift += h_tt
            return ConstraintValues(phi, A, phi_t, A_dot, drift)
        A_dot, drift = self._rates(p, Jp, Jdp, dq, G, t)
        return ConstraintValues(phi, A, phi_t, A_dot, drift)

    def residual(self, q: np.ndarray, t: float):
        """(φ, A, ∂φ/∂t) from one ``computeFrameJacobian`` (the inner loop of ψ's Newton)."""
        robot = self.robot
        Jf = _frame_jacobian(robot.model, robot.data, q, self.frame_id, _LWA)
        translation, rotation = robot._frame_views(self.frame_id)  # views into data.oMf
        if self._has_offset:
            r = rotation.dot(self.local_point)
            p = translation + r
            phi, G, phi_t = self._residual(p, t)
            return phi, G.dot(point_transform(r)).dot(Jf), phi_t  # G J_p = (G B) J_f
        phi, G, phi_t = self._residual(translation, t)  # the view is used at once
        return phi, G.dot(Jf[:3]), phi_t

    def value(self, q, t: float) -> np.ndarray:
        return self.residual(self.robot.check_q(q), float(t))[0]

    def jacobian(self, q, t: float) -> np.ndarray:
        return self.residual(self.robot.check_q(q), float(t))[1]

    def time_derivative(self, q, t: float) -> np.ndarray:
        return self.residual(self.robot.check_q(q), float(t))[2]

    def drift(self, q, dq, t: float) -> np.ndarray:
        return self.evaluate(Configuration(self.robot, q, dq), float(t)).drift

    def jacobian_dot(self, q, dq, t: float, h: float | None = None) -> np.ndarray:
        """Ȧ = G J̇_p + Ġ J_p, exact (``h`` is ignored: no finite differences)."""
        return self.evaluate(Configuration(self.robot, q, dq), float(t)).A_dot

    def _reference_contact(self) -> np.ndarray:
        """The constrained point at ``reference_q`` (where surfaces are drawn and tilted)."""
        if self._reference_point is None:
            self._reference_point = self.contact_point(self.reference_q)
        return self._reference_point.copy()

    def _tilt(self, tilt, axis, pivot, vector: np.ndarray, nearest):
        """The ``(R, pivot)`` of a tilt delta, ``None`` for none: R turns ``vector`` (a
        normal, a direction) by ``tilt`` (rad) about ``axis`` (default: one orthogonal to
        it) through ``pivot`` (default: ``nearest(a)``, the surface's point nearest the
        contact a at ``reference_q``, so that the tilt does not also shift the contact)."""
        tilt = finite_scalar(tilt, f"{self.name}: tilt")
        if tilt == 0.0:
            return None
        k = tilt_axis(vector, axis)
        if pivot is None:
            pivot = nearest(self._reference_contact())
        else:
            pivot = finite_vector(pivot, 3, f"{self.name}: pivot")
        return rotation_about(k, tilt), pivot

    def _common_kwargs(self) -> dict:
        """Constructor arguments shared by a perturbed copy (same frame point, partition, ...)."""
        return {"local_point": self.local_point.copy(), **super()._common_kwargs()}


def tilt_arguments(reader: TableReader, table: Mapping) -> dict:
    """``tilt`` (rad), ``axis``, ``pivot`` of ``perturbed`` from [uncertainty] (TILT_KEYS)."""
    tilt = reader.number(table, "tilt_deg", "uncertainty")
    axis = reader.direction(table, "tilt_axis", "uncertainty")
    pivot = reader.vector(table, "tilt_pivot", 3, prefix="uncertainty")
    if tilt is None and (axis is not None or pivot is not None):
        reader.fail("uncertainty.tilt_deg", "a tilt angle when tilt_axis or tilt_pivot is set")
    return {} if tilt is None else {"tilt": math.radians(tilt), "axis": axis, "pivot": pivot}


def motion_argument(reader: TableReader, table: Mapping, size: int, prefix: str) -> dict:
    """``{"motion": signal}`` from a ``motion`` key of ``size`` entries ({} when absent)."""
    motion = reader.signal(table, "motion", size, prefix)
    return {} if motion is None else {"motion": motion}


def offset_argument(reader: TableReader, table: Mapping, size: int) -> dict:
    """``{"offset": vector}`` from [uncertainty].offset of ``size`` numbers ({} when absent)."""
    offset = reader.vector(table, "offset", size, prefix="uncertainty")
    return {} if offset is None else {"offset": offset}


_REVOLUTE = {"RX", "RY", "RZ", "RevoluteUnaligned", "RUBX", "RUBY", "RUBZ"}
_REVOLUTE |= {"RevoluteUnboundedUnaligned"}
_PRISMATIC = {"PX", "PY", "PZ", "PrismaticUnaligned"}


def reach_bound(robot: Robot, frame_id: int, local_point: np.ndarray) -> float | None:
    """An upper bound of the distance from any joint axis to the contact point, any q.

    The sum of every joint placement's translation, the frame's placement and the local
    point (plus each prismatic joint's largest travel). It bounds ‖∂²p/∂qᵢ∂qₖ‖ for revolute
    joints (‖ωᵢ × (ωₖ × r)‖ ≤ ‖r‖) and prismatic ones (≤ 1 m, covered by the +1 below).
    ``None`` for other joint types or unbounded prismatic joints.
    """
    model = robot.model
    total = float(np.linalg.norm(model.frames[frame_id].placement.translation))
    total += float(np.linalg.norm(local_point))
    prismatic = False
    for j in range(1, model.njoints):
        kind = model.joints[j].shortname().removeprefix("JointModel")
        total += float(np.linalg.norm(model.jointPlacements[j].translation))
        if kind in _PRISMATIC:
            idx = model.joints[j].idx_q
            travel = max(abs(model.lowerPositionLimit[idx]), abs(model.upperPositionLimit[idx]))
            if not np.isfinite(travel) or travel > 1e3:
                return None
            total += float(travel)
            prismatic = True
        elif kind not in _REVOLUTE:
            return None
    return total + (1.0 if prismatic else 0.0)
