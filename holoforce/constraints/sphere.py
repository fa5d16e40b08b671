"""A point of a robot frame on a sphere whose centre may move (m = 1).

    φ(q, t) = ‖e‖ − r,   e = p(q) − c(t),   c(t) = c + c_m(t)

φ is the signed distance to the sphere (not ½(‖e‖² − r²)): its gradient n̂ = e/‖e‖ is a unit
vector, so λ is the normal force in newtons, as for the plane and the line, and the gains of
a force loop do not depend on the radius. It is smooth everywhere except at the centre,
which a contact point on the sphere never reaches. With ė = ṗ − ċ and
ṅ = (I − n̂n̂ᵀ) ė / ‖e‖:

    A = n̂ᵀ J_p,   ∂φ/∂t = −n̂ᵀ ċ,   Ȧ = n̂ᵀ J̇_p + ṅᵀ J_p,
    drift = φ̈ − A q̈ = n̂ᵀ (a₀ − c̈) + ṅᵀ ė = n̂ᵀ (a₀ − c̈) + (‖ė‖² − (n̂ᵀė)²) / ‖e‖.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import ClassVar

import numpy as np

from ..exceptions import ConstraintDefinitionError, ConstraintError
from ..robot import Robot
from .frame_point import OFFSET_KEY, FrameConstraint, motion_argument, offset_argument
from .geometry import SurfaceGeometry, finite_scalar, finite_vector
from .motion import surface_motion
from .table import SIGNAL, TableReader

#: Distance to the centre below which the sphere's normal is undefined.
MIN_DISTANCE = 1e-9


class SphereConstraint(FrameConstraint):
    """A frame point on the sphere ‖x − c(t)‖ = r.

    Args:
        robot: the robot.
        frame: the frame in contact.
        center: the centre c at rest (m).
        radius: r > 0 (m).
        motion: c_m(t), a 3-vector :class:`Signal` (or spec) moving the centre.
        local_point: offset of the contact point in the frame.
        **kwargs: ``partition``, ``reference_q``, ``name``, ... of :class:`Constraint`.
    """

    kind = "sphere"
    #: The kind's record, its resolved parameters by name: the core's SphereParams lists the same
    #: fields (a field it does not list sends the run to Python, by name).
    RECORD_FIELDS: ClassVar[tuple[str, ...]] = ("center", "radius", "min_distance")
    #: :data:`MIN_DISTANCE`, a field of the record (the compiled core receives it).
    min_distance: ClassVar[float] = MIN_DISTANCE
    NOMINAL_KEYS: ClassVar[dict[str, str]] = {
        "center": "a list of 3 numbers",
        "radius": "a positive number (m)",
        "motion": f"a 3-vector motion of the centre: {SIGNAL}",
    }
    UNCERTAINTY_KEYS: ClassVar[dict[str, str]] = {
        **OFFSET_KEY,
        "radius": "a number (m)",
        "motion": SIGNAL,
    }

    def __init__(
        self,
        robot: Robot,
        frame: str,
        center,
        radius: float,
        *,
        motion=None,
        local_point=None,
        **kwargs,
    ) -> None:
        super().__init__(robot, frame, 1, local_point=local_point, **kwargs)
        self.center = finite_vector(center, 3, f"{self.name}: center")
        self.radius = finite_scalar(radius, f"{self.name}: radius")
        if not self.radius > 0:
            raise ConstraintDefinitionError(
                f"{self.name}: radius must be > 0 (m), got {self.radius}"
            )
        self.motion = surface_motion(motion, 3, f"{self.name}: motion")
        # d²‖e‖ = n̂ᵀ∂²p + ‖(I − n̂n̂ᵀ)∂p‖²/‖e‖ with ‖∂p δ‖ ≤ reach ‖δ‖₁: valid while ‖e‖ ≥ r/2,
        # which holds for the tiny steps where Newton uses the bound (|φ| ≪ r).
        if self.reach is not None:
            self.curvature_bound = self.reach + 2.0 * self.reach**2 / self.radius

    @classmethod
    def _surface_arguments(cls, reader: TableReader, table: Mapping) -> dict:
        radius = reader.number(table, "radius", "nominal", required=True)
        if not radius > 0:
            reader.fail("nominal.radius", "a positive number (m)", radius)
        return {
            "center": reader.vector(table, "center", 3, prefix="nominal", required=True),
            "radius": radius,
            "motion": reader.signal(table, "motion", 3, "nominal"),
        }

    @classmethod
    def delta_arguments(cls, reader: TableReader, table: Mapping, nominal: Mapping) -> dict:
        radius = reader.number(table, "radius", "uncertainty")
        return {
            **offset_argument(reader, table, 3),
            **({} if radius is None else {"radius": radius}),
            **motion_argument(reader, table, 3, "uncertainty"),
        }

    def _centre(self, t):
        if self.motion is None:
            return self.center, None, None
        c, dc, ddc = self.motion(t)
        return self.center + c, dc, ddc

    def _residual(self, p, t):
        c, dc, _ = self._centre(t)
        e = p - c
        dist = math.sqrt(float(e @ e))
        if dist < self.min_distance:
            raise ConstraintError(
                f"{self.name}: the contact point is at the sphere's centre {c.tolist()}, "
                "where its normal is undefined"
            )
        n = e / dist
        phi_t = np.zeros(1) if dc is None else np.array([-(n @ dc)])
        return np.array([dist - self.radius]), n.reshape(1, 3), phi_t

    def _rates(self, p, Jp, Jdp, dq, G, t):
        """Ȧ = n̂ᵀJ̇_p + ṅᵀJ_p, drift = n̂ᵀ(a₀ − c̈) + ṅᵀė (module docstring)."""
        c, dc, ddc = self._centre(t)
        e = p - c
        dist = math.sqrt(float(e @ e))
        n = G[0]
        edot = np.dot(Jp, dq) if dc is None else np.dot(Jp, dq) - dc
        ndot = (edot - (n @ edot) * n) / dist
        a0 = np.dot(Jdp, dq) if ddc is None else np.dot(Jdp, dq) - ddc
        A_dot = (np.dot(n, Jdp) + np.dot(ndot, Jp)).reshape(1, -1)
        return A_dot, np.array([n @ a0 + ndot @ edot])

    def sphere_center(self, t: float) -> np.ndarray:
        """c + c_m(t)."""
        return self._centre(float(t))[0].copy()

    def surface(self, t: float = 0.0) -> SurfaceGeometry:
        return SurfaceGeometry("sphere", self.sphere_center(t), radius=self.radius)

    def perturbed(
        self,
        *,
        robot: Robot | None = None,
        offset=None,
        radius: float = 0.0,
        motion=None,
        name: str | None = None,
        **unknown,
    ) -> SphereConstraint:
        """A sphere with parameter deltas: the "true" constraint of an uncertain one.

        Args:
            robot: the robot it lives on (e.g. with link-length errors); same joints.
            offset: Δc, a 3-vector shift of the centre (m).
            radius: Δr (m).
            motion: Δc_m(t), added to the nominal centre motion.
            name: a name (default: ``"<name> (true)"``).
        """
        self._check_deltas(
            unknown, "a sphere", "robot, offset, radius, motion",
            why="a tilt does not apply to a sphere",
        )  # fmt: skip
        return SphereConstraint(
            self.robot if robot is None else robot,
            self.frame,
            self._shifted(self.center, offset, 3),
            self.radius + finite_scalar(radius, f"{self.name}: radius delta"),
            motion=self._combined_motion(motion, 3),
            name=name or f"{self.name} (true)",
            **self._common_kwargs(),
        )
