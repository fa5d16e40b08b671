"""A point of a robot frame on a straight line that may translate (m = 2).

    φ(q, t) = Nᵀ (p(q) − c − c_m(t)) ∈ R²

with u the line's unit direction, N = [n₁ n₂] two orthonormal normals (u, n₁, n₂ orthonormal,
see :func:`~holoforce.constraints.geometry.orthonormal_complement`), c a point of the line
and c_m(t) its translation (only the part orthogonal to u matters). Each row is a signed
distance, so λ ∈ R² are the normal forces along n₁, n₂ in newtons.

    A = Nᵀ J_p,   ∂φ/∂t = −Nᵀ ċ_m,   Ȧ = Nᵀ J̇_p,   drift = Nᵀ (a₀ − c̈_m).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

import numpy as np

from ..exceptions import ConstraintDefinitionError
from ..robot import Robot
from .frame_point import (
    OFFSET_KEY,
    TILT_KEYS,
    FrameConstraint,
    motion_argument,
    offset_argument,
    tilt_arguments,
)
from .geometry import (
    SurfaceGeometry,
    finite_vector,
    orthonormal_complement,
    unit_vector,
)
from .motion import surface_motion
from .table import SIGNAL, TableReader


class LineConstraint(FrameConstraint):
    """A frame point on the line {c + c_m(t) + s u, s ∈ R}.

    Args:
        robot: the robot.
        frame: the frame in contact.
        point: a point c of the line at rest (m).
        direction: the line's direction u (normalised here; zero is "singular").
        motion: c_m(t), a 3-vector :class:`Signal` (or spec) translating the line; ``None``
            for a fixed line.
        normals: the two normals N (3×2, orthonormal, orthogonal to u) that define the
            components of φ and λ (default: :func:`orthonormal_complement` of u).
        local_point: offset of the contact point in the frame.
        **kwargs: ``partition``, ``reference_q``, ``name``, ... of :class:`Constraint`.
    """

    kind = "line"
    #: The kind's record, its resolved parameters by name: the core's LineParams lists the same
    #: fields (a field it does not list sends the run to Python, by name).
    RECORD_FIELDS: ClassVar[tuple[str, ...]] = ("normals", "normal_offsets")
    NOMINAL_KEYS: ClassVar[dict[str, str]] = {
        "point": "a list of 3 numbers: a point of the line",
        "direction": "a non-zero list of 3 numbers",
        "motion": f"a 3-vector translation: {SIGNAL}",
    }
    UNCERTAINTY_KEYS: ClassVar[dict[str, str]] = {**OFFSET_KEY, **TILT_KEYS, "motion": SIGNAL}

    def __init__(
        self,
        robot: Robot,
        frame: str,
        point,
        direction,
        *,
        motion=None,
        normals=None,
        local_point=None,
        **kwargs,
    ) -> None:
        super().__init__(robot, frame, 2, local_point=local_point, **kwargs)
        self.point = finite_vector(point, 3, f"{self.name}: point")
        self.direction = unit_vector(direction, "direction", self.name)
        self.normals = self._check_normals(normals)  # N (3×2)
        self._G = np.ascontiguousarray(self.normals.T)  # Nᵀ (2×3)
        self._c = self._G @ self.point
        self.motion = surface_motion(motion, 3, f"{self.name}: motion")

    @classmethod
    def _surface_arguments(cls, reader: TableReader, table: Mapping) -> dict:
        return {
            "point": reader.vector(table, "point", 3, prefix="nominal", required=True),
            "direction": reader.direction(table, "direction", "nominal", required=True),
            "motion": reader.signal(table, "motion", 3, "nominal"),
        }

    @classmethod
    def delta_arguments(cls, reader: TableReader, table: Mapping, nominal: Mapping) -> dict:
        return {
            **offset_argument(reader, table, 3),
            **tilt_arguments(reader, table),
            **motion_argument(reader, table, 3, "uncertainty"),
        }

    @property
    def normal_offsets(self) -> np.ndarray:
        """Nᵀ c (2,): the line at rest is Nᵀ p = Nᵀ c (a read-only view)."""
        view = self._c.view()
        view.flags.writeable = False
        return view

    def _check_normals(self, normals) -> np.ndarray:
        if normals is None:
            return orthonormal_complement(self.direction)
        N = np.asarray(normals, dtype=float)
        B = np.column_stack([N, self.direction]) if N.shape == (3, 2) else None
        if B is None or not np.isfinite(B).all() or not np.allclose(B.T @ B, np.eye(3), atol=1e-9):
            raise ConstraintDefinitionError(
                f"{self.name}: normals must be a 3×2 array of orthonormal columns orthogonal "
                f"to the direction {self.direction.tolist()}, got {normals!r}"
            )
        return N.copy()

    def _residual(self, p, t):
        G = self._G
        if self.motion is None:
            return G.dot(p) - self._c, G, np.zeros(2)
        c, dc, _ = self.motion(t)
        return G.dot(p - c) - self._c, G, -G.dot(dc)

    def _h_tt(self, t):
        return None if self.motion is None else -np.dot(self._G, self.motion(t)[2])

    def line_point(self, t: float) -> np.ndarray:
        """c + c_m(t)."""
        return self.point + (0.0 if self.motion is None else self.motion(float(t))[0])

    def surface(self, t: float = 0.0) -> SurfaceGeometry:
        """The line at t, anchored at its point nearest the contact at ``reference_q``."""
        c = self.line_point(t)
        a = self._reference_contact()
        u = self.direction
        return SurfaceGeometry("line", c + (u @ (a - c)) * u, direction=u.copy())

    def perturbed(
        self,
        *,
        robot: Robot | None = None,
        offset=None,
        tilt: float = 0.0,
        axis=None,
        pivot=None,
        motion=None,
        name: str | None = None,
        **unknown,
    ) -> LineConstraint:
        """A line with parameter deltas: the "true" constraint of an uncertain one.

        Args:
            robot: the robot it lives on (e.g. with link-length errors); same joints.
            offset: Δc, a 3-vector shift of the line (m).
            tilt: rotation of the direction by this angle (rad) about ``axis`` through
                ``pivot`` (default: the line's point nearest the contact at ``reference_q``).
            axis: the tilt axis (default: one orthogonal to the direction).
            motion: Δc_m(t), added to the nominal translation.
            name: a name (default: ``"<name> (true)"``).
        """
        self._check_deltas(unknown, "a line", "robot, offset, tilt, axis, pivot, motion")
        point, u, N = self.point, self.direction, self.normals
        turn = self._tilt(tilt, axis, pivot, u, lambda a: point + (u @ (a - point)) * u)
        if turn is not None:
            R, pivot = turn
            u, N = R @ u, R @ N  # the normals turn with the line: λ keeps its meaning
            point = pivot + R @ (point - pivot)
        return LineConstraint(
            self.robot if robot is None else robot,
            self.frame,
            self._shifted(point, offset, 3),
            u,
            motion=self._combined_motion(motion, 3),
            normals=N,
            name=name or f"{self.name} (true)",
            **self._common_kwargs(),
        )
