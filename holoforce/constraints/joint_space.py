"""A linear constraint in joint space: C q = d(t) (any m < n).

    φ(q, t) = C q − d(t),   A = C,   ∂φ/∂t = −ḋ,   Ȧ = 0,   drift = −d̈.

Useful for coupled joints (C = [1 −1 0 ...]: two joints move together), a joint held on a
trajectory, or tests where ψ is known in closed form. λ is the generalised force in the
joints' units (N·m for revolute joints) per row of C.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

import numpy as np

from ..exceptions import ConstraintDefinitionError
from ..robot import Configuration, Robot
from .constraint import Constraint, ConstraintValues
from .definition import TableDefined
from .geometry import finite_vector, float_array
from .motion import surface_motion
from .table import SIGNAL, TableReader

_JOINT_SPACE = "no frame: a joint_linear constraint is in joint space"


class JointLinearConstraint(TableDefined, Constraint):
    """C q = d₀ + d(t), with C an m×n matrix of full row rank.

    Args:
        robot: the robot.
        matrix: C (m×n), or a length-n vector for m = 1.
        value: d₀ (m,) (default 0).
        motion: d(t), an m-vector :class:`Signal` (or spec) added to d₀.
        **kwargs: ``partition``, ``reference_q``, ``name``, ... of :class:`Constraint`.
    """

    # φ is linear in q: one Newton step is exact.
    curvature_bound = 0.0

    kind = "joint_linear"
    REFUSED_KEYS: ClassVar[dict[str, str]] = {"frame": _JOINT_SPACE, "local_point": _JOINT_SPACE}
    NOMINAL_KEYS: ClassVar[dict[str, str]] = {
        "matrix": "an m×n list of lists of numbers (C in C q = d)",
        "value": "a list of m numbers (d)",
        "motion": f"an m-vector d(t): {SIGNAL}",
    }
    UNCERTAINTY_KEYS: ClassVar[dict[str, str]] = {"offset": "a list of m numbers", "motion": SIGNAL}

    def __init__(self, robot: Robot, matrix, value=None, *, motion=None, **kwargs) -> None:
        C = float_array(matrix, "matrix must be an m×n array")
        if C.ndim == 1:
            C = C.reshape(1, -1)
        n = robot.nv if isinstance(robot, Robot) else -1
        if C.ndim != 2 or C.shape[1] != n or not np.isfinite(C).all():
            raise ConstraintDefinitionError(
                f"matrix must be a finite m×n array with n = {n} columns, got shape {C.shape}"
            )
        super().__init__(robot, C.shape[0], **kwargs)
        if np.linalg.matrix_rank(C) < self.m:
            raise ConstraintDefinitionError(
                f"{self.name}: matrix C must have full row rank m = {self.m} (rank "
                f"{np.linalg.matrix_rank(C)}): its rows are dependent"
            )
        C.flags.writeable = False  # shared by every ConstraintValues
        self.matrix = C
        self.d0 = (
            np.zeros(self.m)
            if value is None
            else finite_vector(value, self.m, f"{self.name}: value")
        )
        self.motion = surface_motion(motion, self.m, f"{self.name}: motion")
        self._zero = np.zeros(self.m)

    @classmethod
    def nominal_arguments(cls, reader: TableReader, data: Mapping, table: Mapping) -> dict:
        matrix = reader.matrix(table, "matrix")
        m = len(matrix)
        return {
            "matrix": matrix,
            "value": reader.vector(table, "value", m, prefix="nominal"),
            "motion": reader.signal(table, "motion", m, "nominal"),
        }

    @classmethod
    def delta_arguments(cls, reader: TableReader, table: Mapping, nominal: Mapping) -> dict:
        m = len(nominal["matrix"])
        out = {}
        if "offset" in table:
            out["offset"] = reader.vector(table, "offset", m, prefix="uncertainty")
        motion = reader.signal(table, "motion", m, "uncertainty")
        return out if motion is None else {**out, "motion": motion}

    def _d(self, t):
        if self.motion is None:
            return self.d0, self._zero, self._zero
        d, dd, ddd = self.motion(t)
        return self.d0 + d, np.atleast_1d(dd), np.atleast_1d(ddd)

    def value(self, q, t: float) -> np.ndarray:
        return self.matrix @ self.robot.check_q(q) - self._d(float(t))[0]

    def jacobian(self, q, t: float) -> np.ndarray:
        return self.matrix.copy()

    def time_derivative(self, q, t: float) -> np.ndarray:
        return -self._d(float(t))[1]

    def drift(self, q, dq, t: float) -> np.ndarray:
        return -self._d(float(t))[2]

    def jacobian_dot(self, q, dq, t: float, h: float | None = None) -> np.ndarray:
        return np.zeros_like(self.matrix)

    def residual(self, q, t):
        d, dd, _ = self._d(t)
        return self.matrix @ q - d, self.matrix, -dd

    def evaluate(self, config: Configuration, t: float, need_rates: bool = True):
        d, dd, ddd = self._d(t)
        phi = self.matrix @ config.q - d
        if not need_rates or config.dq is None:
            return ConstraintValues(phi, self.matrix, -dd, None, None)
        return ConstraintValues(phi, self.matrix, -dd, np.zeros_like(self.matrix), -ddd)

    def perturbed(self, *, robot=None, offset=None, motion=None, name=None, **unknown):
        """C q = d₀ + Δd₀ + d(t) + Δd(t) (``offset`` = Δd₀, ``motion`` = Δd(t))."""
        self._check_deltas(unknown, "a joint-space constraint", "robot, offset, motion")
        return JointLinearConstraint(
            self.robot if robot is None else robot,
            self.matrix.copy(),
            self._shifted(self.d0, offset, self.m),
            motion=self._combined_motion(motion, self.m),
            name=name or f"{self.name} (true)",
            **self._common_kwargs(),
        )
