"""The constrained state: every quantity of docs/theory.md#constrained-dynamics at one (q, q̇, t),
computed once.

With the partition q = (q1, q2), A1 = A E1, A2 = A E2 (m×m, invertible by Assumption 2):

* J  = E1 − E2 A2⁻¹ A1              (n×(n−m)), so that A J = 0               (eq. (2))
* v  = −E2 A2⁻¹ ∂φ/∂t               (n,),     so that A v + ∂φ/∂t = 0
* J̇  = −E2 A2⁻¹ Ȧ J                  (from d/dt(A J) = 0 and E1ᵀ J̇ = 0)
* v̇  = −E2 A2⁻¹ (Ȧ v + d/dt ∂φ/∂t),  d/dt ∂φ/∂t = drift − Ȧ q̇
* L  = [J  E2]                       (n×n, invertible)                       (eq. (4))

These are evaluated at the *measured* q (which a real robot never holds exactly on φ = 0);
on the manifold they are the paper's J = [I; ∂ψ/∂q1], v = [0; ∂ψ/∂t]. J̇ and v̇ are the total
time derivatives of J(q(t), t) and v(q(t), t) along the motion q̇, which on the manifold
(q̇ = J q̇1 + v) are the paper's J̇ = ∂J/∂q1 q̇1 + ∂J/∂t and v̇ = ∂v/∂q1 q̇1 + ∂v/∂t.
"""

from __future__ import annotations

import math
from operator import attrgetter
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..exceptions import ConstraintError, SingularPartitionError
from .linalg import condition, inverse_small
from .partition import Partition, choose_partition

if TYPE_CHECKING:
    from ..robot import Configuration
    from .constraint import Constraint, ConstraintValues


class ConstrainedState:
    """A constraint evaluated at one (q, q̇, t), with the paper's derived quantities.

    Build it with :meth:`Constraint.state` (or :meth:`from_values`). Attributes mirror the
    paper's symbols; all arrays are in the user's joint order. ``J``, ``v`` are computed at
    construction, ``J_dot``, ``v_dot``, ``L`` on first access (then cached).

    Attributes:
        constraint: the constraint.
        config: the robot configuration (kinematics of q, q̇), shared with other consumers.
        t: the time.
        values: φ, A, ∂φ/∂t, Ȧ, drift (:class:`ConstraintValues`).
        partition: the partition (q1, q2 index arrays).
        A2_inv: A2⁻¹ (m×m).
        A2_inv_A1: A2⁻¹ A1 (m×(n−m)).
        J: the velocity map (n×(n−m)).
        v: the velocity induced by the moving constraint (n,).
        A2_cond: condition number σmax(A)/σmin(A2).
    """

    __slots__ = (
        "A2_cond",
        "J",
        "_A2_inv",
        "_A2_inv_A1",
        "_J_dot",
        "_L",
        "_inv_a2",
        "_v_dot",
        "config",
        "constraint",
        "partition",
        "t",
        "v",
        "values",
    )

    def __init__(
        self,
        constraint: Constraint,
        config: Configuration,
        t: float,
        values: ConstraintValues,
        partition: Partition,
        A2_inv: np.ndarray,
        A2_inv_A1: np.ndarray,
        J: np.ndarray,
        v: np.ndarray,
        A2_cond: float = 1.0,
        inv_a2: float | None = None,
    ) -> None:
        self.constraint = constraint
        self.config = config
        self.t = t
        self.values = values
        self.partition = partition
        self._A2_inv = A2_inv
        self._inv_a2 = inv_a2  # 1/a2 as a float when m = 1 (then A2_inv is built on demand)
        self._A2_inv_A1 = A2_inv_A1
        self.J = J
        self.v = v
        self.A2_cond = A2_cond
        self._J_dot = None
        self._v_dot = None
        self._L = None

    @classmethod
    def from_values(
        cls, constraint: Constraint, values: ConstraintValues, config: Configuration, t: float
    ) -> ConstrainedState:
        """Derive J, v (eq. (2)) from the constraint values; checks the conditioning of A2."""
        vm = velocity_map(constraint, values.A, values.phi_t, config.q)
        part = constraint.partition
        if part.single_q2 is not None:  # m = 1: A2⁻¹ kept as the float 1/a2
            return cls(
                constraint, config, t, values, part, None, None, vm.J, vm.v, vm.cond, vm.A2_inv
            )
        A2_inv_A1 = -vm.J[part.q2]
        return cls(constraint, config, t, values, part, vm.A2_inv, A2_inv_A1, vm.J, vm.v, vm.cond)

    # --- the paper's symbols -----------------------------------------------------------------

    # those its configuration, values and partition hold, read through
    q = property(attrgetter("config.q"), doc="q (n,).")
    dq = property(attrgetter("config.dq"), doc="q̇ (n,), or ``None`` when built without it.")
    phi = property(attrgetter("values.phi"), doc="φ(q, t).")
    A = property(attrgetter("values.A"), doc="A = ∂φ/∂q.")
    phi_t = property(attrgetter("values.phi_t"), doc="∂φ/∂t.")
    E1 = property(attrgetter("partition.E1"), doc="E1 (n×(n−m)): q = E1 q1 + E2 q2.")
    E2 = property(attrgetter("partition.E2"), doc="E2 (n×m).")

    @property
    def A2(self) -> np.ndarray:
        """A2 = A E2 (m×m)."""
        return self.values.A[:, self.partition.q2]

    @property
    def A2_inv(self) -> np.ndarray:
        """A2⁻¹ (m×m)."""
        if self._A2_inv is None:
            self._A2_inv = np.array([[self._inv_a2]])
        return self._A2_inv

    @property
    def A2_inv_A1(self) -> np.ndarray:
        """A2⁻¹ A1 (m×(n−m)) = −(the q2 rows of J)."""
        if self._A2_inv_A1 is None:
            self._A2_inv_A1 = -self.J[self.partition.q2]
        return self._A2_inv_A1

    @property
    def A1(self) -> np.ndarray:
        """A1 = A E1 (m×(n−m))."""
        return self.values.A[:, self.partition.q1]

    @property
    def L(self) -> np.ndarray:
        """L = [J  E2] (eq. (4))."""
        if self._L is None:
            self._L = np.hstack([self.J, self.partition.E2])
        return self._L

    @property
    def q1(self) -> np.ndarray:
        return self.config.q[self.partition.q1]

    @property
    def q2(self) -> np.ndarray:
        return self.config.q[self.partition.q2]

    @property
    def dq1(self) -> np.ndarray:
        return self._need_dq()[self.partition.q1]

    def _need_dq(self) -> np.ndarray:
        if self.config.dq is None:
            raise ConstraintError(
                f"{self.constraint.name}: this ConstrainedState was built without q̇; pass dq "
                "to Constraint.state for J_dot, v_dot, dq1"
            )
        return self.config.dq

    @property
    def J_dot(self) -> np.ndarray:
        """J̇ = −E2 A2⁻¹ Ȧ J along the motion (n×(n−m))."""
        if self._J_dot is None:
            self._need_dq()
            A_dot = self.values.A_dot
            self._J_dot = velocity_map_rate(self.partition, self._inverse(), A_dot, self.J)
        return self._J_dot

    @property
    def v_dot(self) -> np.ndarray:
        """v̇ = −E2 A2⁻¹ (Ȧ v + d/dt ∂φ/∂t), with d/dt ∂φ/∂t = drift − Ȧ q̇."""
        if self._v_dot is None:
            dq = self._need_dq()
            vals = self.values
            self._v_dot = velocity_drift_rate(
                self.partition, self._inverse(), vals.A_dot, self.v, dq, vals.drift
            )
        return self._v_dot

    def _inverse(self):
        """A2⁻¹ as :func:`velocity_map` gives it (the float 1/a2 when m = 1)."""
        return self._inv_a2 if self._inv_a2 is not None else self._A2_inv

    def phi_dot(self) -> np.ndarray:
        """φ̇ = A q̇ + ∂φ/∂t."""
        return self.values.A.dot(self._need_dq()) + self.values.phi_t

    def __repr__(self) -> str:
        return (
            f"ConstrainedState({self.constraint.name!r}, t={self.t:g}, "
            f"‖φ‖={float(np.linalg.norm(self.phi)):.3g}, cond(A2)={self.A2_cond:.3g})"
        )


class VelocityMap(NamedTuple):
    """J, v of eq. (2) at one q, with the A2⁻¹ they were built from."""

    J: np.ndarray  #: J = E1 − E2 A2⁻¹ A1 (n×(n−m))
    v: np.ndarray  #: v = −E2 A2⁻¹ ∂φ/∂t (n,)
    A2_inv: np.ndarray | float  #: A2⁻¹ (m×m), or the float 1/a2 when m = 1
    cond: float  #: σmax(A)/σmin(A2)


def velocity_map(constraint: Constraint, A: np.ndarray, phi_t: np.ndarray, q) -> VelocityMap:
    """J = E1 − E2 A2⁻¹ A1 and v = −E2 A2⁻¹ ∂φ/∂t (eq. (2)) from A and ∂φ/∂t at q.

    For m = 1 everything is scalar (A2⁻¹ = 1/a2, no LAPACK, no 1×1 matrices).

    Raises:
        SingularPartitionError: A2 is singular or its condition number reaches the
            constraint's ``max_condition`` (naming a better partition when there is one).
    """
    part = constraint.partition
    J = part.J_template.copy()  # E1: identity rows at q1, zeros at q2
    v = np.zeros(constraint.n)
    k = part.single_q2
    if k is not None:
        a2 = A.item(k)
        row = A[0]
        cond = math.sqrt(row.dot(row)) / abs(a2) if a2 != 0.0 else math.inf
        if not cond < constraint.max_condition:
            raise _singular(constraint, part, A, cond, q)
        inv = 1.0 / a2
        np.multiply(row.take(part.q1), -inv, out=J[k])  # row k of J: −a1/a2
        v[k] = -(inv * phi_t.item(0))
        return VelocityMap(J, v, inv, cond)
    A2 = A[:, part.q2]
    inv = inverse_small(A2)
    cond = math.inf if inv is None else condition(A, A2)
    if not cond < constraint.max_condition:
        raise _singular(constraint, part, A, cond, q)
    J[part.q2] = -(inv.dot(A[:, part.q1]))
    v[part.q2] = -(inv.dot(phi_t))
    return VelocityMap(J, v, inv, cond)


def velocity_map_rate(
    part: Partition, A2_inv: np.ndarray | float, A_dot: np.ndarray, J: np.ndarray
) -> np.ndarray:
    """J̇ = −E2 A2⁻¹ Ȧ J (from d/dt(A J) = 0 and E1ᵀ J̇ = 0), A2⁻¹ as :func:`velocity_map`."""
    Jd = np.zeros(J.shape)
    k = part.single_q2
    if k is not None:
        np.multiply(A_dot[0].dot(J), -A2_inv, out=Jd[k])  # row k of J̇
    else:
        Jd[part.q2] = -(A2_inv.dot(A_dot.dot(J)))
    return Jd


def velocity_drift_rate(
    part: Partition,
    A2_inv: np.ndarray | float,
    A_dot: np.ndarray,
    v: np.ndarray,
    dq: np.ndarray,
    drift: np.ndarray,
) -> np.ndarray:
    """v̇ = −E2 A2⁻¹ (Ȧ (v − q̇) + drift) = −E2 A2⁻¹ (Ȧ v + d/dt ∂φ/∂t)."""
    vd = np.zeros(v.shape[0])
    k = part.single_q2
    if k is not None:
        vd[k] = -(A2_inv * (A_dot[0].dot(v - dq) + drift.item(0)))
    else:
        vd[part.q2] = -(A2_inv.dot(A_dot.dot(v - dq) + drift))
    return vd


def _singular(constraint, part: Partition, A: np.ndarray, cond: float, q):
    """The error for an ill-conditioned A2, with a better partition when there is one."""
    names = constraint.robot.joint_names
    current = [names[i] for i in part.q2]
    suggestion = ""
    if np.isfinite(A).all() and np.linalg.matrix_rank(A) == A.shape[0]:
        better = choose_partition(A)
        if better != part:
            better_cond = condition(A, A[:, better.q2])
            suggestion = (
                f"; try partition q2 = {[names[i] for i in better.q2]} "
                f"(condition number {better_cond:.3g} there)"
            )
        else:
            suggestion = "; no other partition is better conditioned here"
    else:
        suggestion = "; A itself is rank-deficient here (a singular configuration)"
    return SingularPartitionError(
        f"{constraint.name}: A2 = ∂φ/∂q2 is ill-conditioned at the partition q2 = {current} "
        f"(condition number {cond:.3g} ≥ {constraint.max_condition:.3g}) at q = "
        f"{np.round(np.asarray(q, dtype=float), 4).tolist()}{suggestion}"
    )
