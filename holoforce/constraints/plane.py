"""A point of a robot frame on a plane that may move along its normal (m = 1).

    φ(q, t) = nᵀ p(q) − (c + d(t))

with n the unit normal, c the offset (the plane is nᵀx = c at rest) and d(t) the motion along
n. φ is the signed distance, so λ is the normal force in newtons
(docs/theory.md#constrained-dynamics: the force
on the robot is Aᵀλ = J_pᵀ n λ, λ > 0 pushing along +n). The paper's docs/example.md#geometry wall
x = 1 + 0.01 sin 3t
is n = (1, 0, 0), c = 1, d(t) = 0.01 sin 3t.

    A = nᵀ J_p,   ∂φ/∂t = −ḋ,   Ȧ = nᵀ J̇_p,   drift = nᵀ a₀ − d̈.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

import numpy as np

from ..exceptions import ConstraintDefinitionError
from ..robot import Robot
from .frame_point import TILT_KEYS, FrameConstraint, motion_argument, tilt_arguments
from .geometry import (
    SurfaceGeometry,
    finite_scalar,
    finite_vector,
    unit_vector,
)
from .motion import surface_motion
from .table import SIGNAL, TableReader

_ZERO1 = np.zeros(1)
_ZERO1.flags.writeable = False


class PlaneConstraint(FrameConstraint):
    """A frame point on the plane nᵀx = offset + d(t).

    Args:
        robot: the robot.
        frame: the frame in contact.
        normal: the plane's normal (normalised here; a zero vector is "singular").
        offset: c in nᵀx = c (m). Give either ``offset`` or ``point``.
        point: a point of the plane at rest (then c = nᵀ point).
        motion: d(t), the plane's displacement along n (a scalar :class:`Signal` or spec);
            ``None`` for a fixed plane.
        local_point: offset of the contact point in the frame.
        **kwargs: ``partition``, ``reference_q``, ``name``, ... of :class:`Constraint`.
    """

    kind = "plane"
    #: The kind's record, its resolved parameters by name: the core's PlaneParams lists the same
    #: fields (a field it does not list sends the run to Python, by name).
    RECORD_FIELDS: ClassVar[tuple[str, ...]] = ("normal", "offset")
    NOMINAL_KEYS: ClassVar[dict[str, str]] = {
        "normal": "a non-zero list of 3 numbers",
        "offset": "a number (m): the plane is normal·x = offset",
        "point": "a list of 3 numbers: a point of the plane",
        "motion": f"the motion along the normal (m): {SIGNAL}",
    }
    UNCERTAINTY_KEYS: ClassVar[dict[str, str]] = {
        "offset": "a number (m)",
        **TILT_KEYS,
        "motion": SIGNAL,
    }

    def __init__(
        self,
        robot: Robot,
        frame: str,
        normal,
        offset: float | None = None,
        *,
        point=None,
        motion=None,
        local_point=None,
        **kwargs,
    ) -> None:
        super().__init__(robot, frame, 1, local_point=local_point, **kwargs)
        self.normal = unit_vector(normal, "normal", self.name)
        if offset is not None and point is not None:
            raise ConstraintDefinitionError(
                f"{self.name}: give the plane's offset or a point, not both"
            )
        if point is not None:
            self._offset = float(self.normal @ finite_vector(point, 3, f"{self.name}: point"))
        else:
            self._offset = finite_scalar(0.0 if offset is None else offset, f"{self.name}: offset")
        self.motion = surface_motion(motion, 1, f"{self.name}: motion")
        # c as a 1-vector: nᵀp − c is then an array−array subtraction (the same number, about
        # half the cost of NumPy's array−float one on a vector this small)
        self._offset_row = np.array([self._offset])
        self._offset_row.flags.writeable = False
        self._memo = None
        self._G = self.normal.reshape(1, 3).copy()
        self._G.flags.writeable = False

    @property
    def offset(self) -> float:
        """c in nᵀx = c + d(t) (m), read only."""
        return self._offset

    @classmethod
    def _surface_arguments(cls, reader: TableReader, table: Mapping) -> dict:
        normal = reader.direction(table, "normal", "nominal", required=True)
        if ("offset" in table) == ("point" in table):
            reader.fail(
                "nominal.offset",
                "exactly one of 'offset' (a number) or 'point' (3 numbers)",
                {k: table[k] for k in ("offset", "point") if k in table} or "neither",
            )
        return {
            "normal": normal,
            "offset": reader.number(table, "offset", "nominal"),
            "point": reader.vector(table, "point", 3, prefix="nominal"),
            "motion": reader.signal(table, "motion", 1, "nominal"),
        }

    @classmethod
    def delta_arguments(cls, reader: TableReader, table: Mapping, nominal: Mapping) -> dict:
        offset = reader.number(table, "offset", "uncertainty")
        out = {} if offset is None else {"offset": offset}
        return {
            **out,
            **tilt_arguments(reader, table),
            **motion_argument(reader, table, 1, "uncertainty"),
        }

    # --- the surface h(p, t) ----------------------------------------------------------------

    def _residual(self, p, t):
        G = self._G
        if self.motion is None:
            return G.dot(p) - self._offset_row, G, _ZERO1
        c, phi_t, _ = self._at(t)
        return G.dot(p) - c, G, phi_t

    def _h_tt(self, t):
        return None if self.motion is None else self._at(t)[2]

    def _at(self, t):
        """([c + d(t)], ∂φ/∂t = [−ḋ], ∂²φ/∂t² = [−d̈]) at t (1-vectors), once per instant."""
        memo = self._memo
        if memo is None or memo[0] != t:
            d, dd, ddd = self.motion(t)
            memo = self._memo = (t, np.array([self.offset + d]), np.array([-dd]), np.array([-ddd]))
        return memo[1:]

    # --- geometry and uncertainty -----------------------------------------------------------

    def plane_offset(self, t: float) -> float:
        """c + d(t): the plane is nᵀx = plane_offset(t)."""
        return self.offset + (0.0 if self.motion is None else self.motion(float(t))[0])

    def surface(self, t: float = 0.0) -> SurfaceGeometry:
        """The plane at t, anchored at the point nearest the contact at ``reference_q``."""
        a = self._reference_contact()
        point = a - (self.normal @ a - self.plane_offset(t)) * self.normal
        return SurfaceGeometry("plane", point, normal=self.normal.copy())

    def perturbed(
        self,
        *,
        robot: Robot | None = None,
        offset: float = 0.0,
        tilt: float = 0.0,
        axis=None,
        pivot=None,
        motion=None,
        name: str | None = None,
        **unknown,
    ) -> PlaneConstraint:
        """A plane with parameter deltas: the "true" constraint of an uncertain one.

        Args:
            robot: the robot it lives on (e.g. a copy with link-length errors); same joints.
            offset: Δc, a shift along the (tilted) normal (m).
            tilt: rotation of the normal by this angle (rad) about ``axis`` through ``pivot``.
            axis: the tilt axis (default: an axis orthogonal to n).
            pivot: a point that stays on the plane (default: the point of the plane
                nearest the contact at ``reference_q``, so that a tilt does not also shift
                the contact point there).
            motion: Δd(t), added to the nominal motion.
            name: a name (default: ``"<name> (true)"``).
        """
        self._check_deltas(unknown, "a plane", "robot, offset, tilt, axis, pivot, motion")
        normal, c = self.normal, self.offset
        turn = self._tilt(tilt, axis, pivot, normal, lambda a: a - (normal @ a - c) * normal)
        if turn is not None:
            R, pivot = turn
            normal = R @ normal
            c = float(normal @ pivot)
        true_motion = self._combined_motion(motion, 1)
        return PlaneConstraint(
            self.robot if robot is None else robot,
            self.frame,
            normal,
            c + finite_scalar(offset, f"{self.name}: offset delta"),
            motion=true_motion,
            name=name or f"{self.name} (true)",
            **self._common_kwargs(),
        )
