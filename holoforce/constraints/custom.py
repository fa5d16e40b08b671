"""A constraint from user callables φ(q, t), with optional derivatives (finite differences else).

Give as many of A(q, t), ∂φ/∂t(q, t), drift(q, q̇, t) and Ȧ(q, q̇, t) as you can: each one
that is missing is computed by central differences, which costs 2n (A), 2 (∂φ/∂t) or 3–4
(drift) more evaluations of φ per call and is accurate to about 1e-10 (first derivatives) or
1e-8 (the drift from second differences). :attr:`CustomConstraint.uses_finite_differences`
says whether any is used: such a constraint is correct but slow, so prefer a ready-made kind
or exact callables in a control loop.

The finite differences are along the motion where they can be: the drift is
d²/ds² φ(q + s q̇, t + s) at s = 0 (that is (∂A/∂q·q̇)q̇ + 2(∂A/∂t)q̇ + ∂²φ/∂t²), or, when
A and ∂φ/∂t are exact callables, ``d/ds [A q̇ + ∂φ/∂t](q + s q̇, t + s)``, one order more accurate.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..exceptions import ConstraintDefinitionError, DimensionError
from ..robot import Robot
from ..robot.validation import as_matrix, as_vector
from .constraint import Constraint
from .geometry import finite_vector

#: Step of the first-order central differences (A, ∂φ/∂t, Ȧ, drift from φ̇).
H_FIRST = 1e-6
#: Step of the second-order central difference (drift from φ).
H_SECOND = 1e-4


def describe_callable(fn: Callable) -> str:
    """``name() at file:line`` of a user's function (its name alone for other callables)."""
    name = getattr(fn, "__qualname__", None) or type(fn).__name__
    code = getattr(fn, "__code__", None)
    where = f" at {code.co_filename}:{code.co_firstlineno}" if code is not None else ""
    return f"{name}(){where}"


class CustomConstraint(Constraint):
    """φ(q, t) from a callable, with optional exact derivatives.

    Args:
        robot: the robot.
        m: number of scalar constraints (the size of ``phi``'s output).
        phi: φ(q, t) → (m,).
        jacobian: A(q, t) → (m, n), optional.
        time_derivative: ∂φ/∂t(q, t) → (m,), optional (``time_invariant=True`` means 0).
        drift: (q, q̇, t) → (m,), optional: φ̈ − A q̈.
        jacobian_dot: (q, q̇, t) → (m, n), optional: Ȧ along the motion.
        time_invariant: φ does not depend on t (then ∂φ/∂t = 0 exactly).
        frame: the robot frame in contact, if φ holds a point of it on a surface (optional:
            the 3-D view then draws the contact path and the force Gᵀλ at that point).
        local_point: the contact point in ``frame`` (default: its origin).
        **kwargs: ``partition``, ``reference_q``, ``name``, ... of :class:`Constraint`.
    """

    def __init__(
        self,
        robot: Robot,
        m: int,
        phi: Callable,
        *,
        jacobian: Callable | None = None,
        time_derivative: Callable | None = None,
        drift: Callable | None = None,
        jacobian_dot: Callable | None = None,
        time_invariant: bool = False,
        frame: str | None = None,
        local_point=None,
        **kwargs,
    ) -> None:
        for label, fn in [
            ("phi", phi),
            ("jacobian", jacobian),
            ("time_derivative", time_derivative),
            ("drift", drift),
            ("jacobian_dot", jacobian_dot),
        ]:
            if fn is not None and not callable(fn):
                raise ConstraintDefinitionError(f"{label} must be callable, got {fn!r}")
        super().__init__(robot, m, **kwargs)
        if frame is None and local_point is not None:
            raise ConstraintDefinitionError(f"{self.name}: local_point needs a frame")
        if frame is not None:
            self.frame_id = robot.frame_id(frame)  # UnknownFrameError listing the frames
            self.frame = frame
        self.local_point = finite_vector(
            np.zeros(3) if local_point is None else local_point, 3, f"{self.name}: local_point"
        )
        self._phi = phi
        self._jac = jacobian
        self._phit = time_derivative
        self._drift = drift
        self._jdot = jacobian_dot
        self.time_invariant = bool(time_invariant)
        self.uses_finite_differences = (
            jacobian is None
            or (time_derivative is None and not time_invariant)
            or drift is None
            or jacobian_dot is None
        )
        # Evaluate once at the reference so that a wrong output size fails at construction.
        self.value(self.reference_q, 0.0)

    def contact_point(self, q) -> np.ndarray | None:
        """World position of the contact point (``None`` without a frame)."""
        if self.frame is None:
            return None
        q = self.robot.check_q(q)
        p = self.robot.frame_position(q, self.frame)
        if not np.any(self.local_point):
            return p
        return p + self.robot.frame_rotation(q, self.frame) @ self.local_point

    # --- checked calls to the user functions ------------------------------------------------

    def _user(self, fn: Callable, role: str, *args):
        """``fn(*args)``; a ``None`` (a function without ``return``) named, not a NaN."""
        value = fn(*args)
        if value is None:
            raise DimensionError(
                f"{self.name}: {role} {describe_callable(fn)} returned None; it must return "
                "an array (is a return statement missing?)"
            )
        return value

    def _call_phi(self, q, t) -> np.ndarray:
        return as_vector(self._user(self._phi, "phi", q, t), self.m, f"{self.name}: phi(q, t)")

    def value(self, q, t: float) -> np.ndarray:
        return self._call_phi(self.robot.check_q(q), float(t))

    def jacobian(self, q, t: float) -> np.ndarray:
        q, t = self.robot.check_q(q), float(t)
        if self._jac is not None:
            return as_matrix(
                self._user(self._jac, "jacobian", q, t),
                (self.m, self.n),
                f"{self.name}: jacobian(q, t)",
            )
        A = np.empty((self.m, self.n))
        for j in range(self.n):
            e = np.zeros(self.n)
            e[j] = H_FIRST
            A[:, j] = (self._call_phi(q + e, t) - self._call_phi(q - e, t)) / (2 * H_FIRST)
        return A

    def time_derivative(self, q, t: float) -> np.ndarray:
        q, t = self.robot.check_q(q), float(t)
        if self.time_invariant:
            return np.zeros(self.m)
        if self._phit is not None:
            return as_vector(
                self._user(self._phit, "time_derivative", q, t),
                self.m,
                f"{self.name}: time_derivative(q, t)",
            )
        h = H_FIRST
        return (self._call_phi(q, t + h) - self._call_phi(q, t - h)) / (2 * h)

    def _phi_dot(self, q, dq, t) -> np.ndarray:
        return self.jacobian(q, t) @ dq + self.time_derivative(q, t)

    def drift(self, q, dq, t: float) -> np.ndarray:
        q, dq, t = self.robot.check_q(q), self.robot.check_dq(dq), float(t)
        if self._drift is not None:
            return as_vector(
                self._user(self._drift, "drift", q, dq, t),
                self.m,
                f"{self.name}: drift(q, dq, t)",
            )
        ht = 0.0 if self.time_invariant else 1.0
        if self._jac is not None and (self._phit is not None or self.time_invariant):
            h = H_FIRST
            plus = self._phi_dot(q + h * dq, dq, t + ht * h)
            minus = self._phi_dot(q - h * dq, dq, t - ht * h)
            return (plus - minus) / (2 * h)
        h = H_SECOND
        return (
            self._call_phi(q + h * dq, t + ht * h)
            - 2.0 * self._call_phi(q, t)
            + self._call_phi(q - h * dq, t - ht * h)
        ) / (h * h)

    def jacobian_dot(self, q, dq, t: float, h: float = H_FIRST) -> np.ndarray:
        q, dq, t = self.robot.check_q(q), self.robot.check_dq(dq), float(t)
        if self._jdot is not None:
            return as_matrix(
                self._user(self._jdot, "jacobian_dot", q, dq, t),
                (self.m, self.n),
                f"{self.name}: jacobian_dot(q, dq, t)",
            )
        if self._jac is None:
            h = max(h, 1e-4)  # a difference of differences: a larger step against round-off
        ht = 0.0 if self.time_invariant else 1.0
        return (self.jacobian(q + h * dq, t + ht * h) - self.jacobian(q - h * dq, t - ht * h)) / (
            2 * h
        )

    def perturbed(self, **deltas):
        raise ConstraintDefinitionError(
            f"{self.name}: a custom constraint has no parameters; build the true one with "
            "AdditiveUncertainty (a Δφ callable) or as another CustomConstraint"
        )
