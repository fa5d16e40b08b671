"""A point of a robot frame held at a (possibly moving) point in space (m = 3).

    φ(q, t) = p(q) − c − c_m(t) ∈ R³

λ ∈ R³ is the world-frame force on the point in newtons.

    A = J_p,   ∂φ/∂t = −ċ_m,   Ȧ = J̇_p,   drift = a₀ − c̈_m.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

import numpy as np

from ..robot import Robot
from .frame_point import OFFSET_KEY, FrameConstraint, motion_argument, offset_argument
from .geometry import SurfaceGeometry, finite_vector
from .motion import surface_motion
from .table import SIGNAL, TableReader

_I3 = np.eye(3)
_I3.flags.writeable = False


class PointConstraint(FrameConstraint):
    """A frame point at the point c + c_m(t) (a spherical joint with the world).

    Args:
        robot: the robot (n > 3 joints: the constraint must leave motion).
        frame: the frame in contact.
        point: the point c at rest (m).
        motion: c_m(t), a 3-vector :class:`Signal` (or spec).
        local_point: offset of the contact point in the frame.
        **kwargs: ``partition``, ``reference_q``, ``name``, ... of :class:`Constraint`.
    """

    kind = "point"
    #: The kind's record, its resolved parameters by name: the core's PointParams lists the same
    #: fields (a field it does not list sends the run to Python, by name).
    RECORD_FIELDS: ClassVar[tuple[str, ...]] = ("point",)
    NOMINAL_KEYS: ClassVar[dict[str, str]] = {
        "point": "a list of 3 numbers",
        "motion": f"a 3-vector motion: {SIGNAL}",
    }
    UNCERTAINTY_KEYS: ClassVar[dict[str, str]] = {**OFFSET_KEY, "motion": SIGNAL}

    def __init__(
        self, robot: Robot, frame: str, point, *, motion=None, local_point=None, **kwargs
    ) -> None:
        super().__init__(robot, frame, 3, local_point=local_point, **kwargs)
        self.point = finite_vector(point, 3, f"{self.name}: point")
        self.motion = surface_motion(motion, 3, f"{self.name}: motion")

    @classmethod
    def _surface_arguments(cls, reader: TableReader, table: Mapping) -> dict:
        return {
            "point": reader.vector(table, "point", 3, prefix="nominal", required=True),
            "motion": reader.signal(table, "motion", 3, "nominal"),
        }

    @classmethod
    def delta_arguments(cls, reader: TableReader, table: Mapping, nominal: Mapping) -> dict:
        return {
            **offset_argument(reader, table, 3),
            **motion_argument(reader, table, 3, "uncertainty"),
        }

    def _residual(self, p, t):
        if self.motion is None:
            return p - self.point, _I3, np.zeros(3)
        c, dc, _ = self.motion(t)
        return p - self.point - c, _I3, -dc

    def _h_tt(self, t):
        return None if self.motion is None else -self.motion(t)[2]

    def target(self, t: float) -> np.ndarray:
        """c + c_m(t)."""
        return self.point + (0.0 if self.motion is None else self.motion(float(t))[0])

    def surface(self, t: float = 0.0) -> SurfaceGeometry:
        return SurfaceGeometry("point", self.target(t))

    def perturbed(
        self, *, robot: Robot | None = None, offset=None, motion=None, name=None, **unknown
    ) -> PointConstraint:
        """A point with parameter deltas: ``offset`` (Δc, 3-vector), ``motion`` (Δc_m(t))."""
        self._check_deltas(unknown, "a point", "robot, offset, motion")
        return PointConstraint(
            self.robot if robot is None else robot,
            self.frame,
            self._shifted(self.point, offset, 3),
            motion=self._combined_motion(motion, 3),
            name=name or f"{self.name} (true)",
            **self._common_kwargs(),
        )
