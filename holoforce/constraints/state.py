"""The constrained state: every quantity of PAPER_MATH.md §1 at one (q, q̇, t), computed once.

With the partition q = (q1, q2), A1 = A E1, A2 = A E2 (m×m, invertible by Assumption 2):

* J  = E1 − E2 A2⁻¹ A1              (n×(n−m)), so that A J = 0               (eq. (2))
* v  = −E2 A2⁻¹ ∂φ/∂t               (n,),     so that A v + ∂φ/∂t = 0
* J̇  = −E2 A2⁻¹ Ȧ J                  (from d/dt(A J) = 0 and E1ᵀ J̇ = 0)
* v̇  = −E2 A2⁻¹ (Ȧ v + d/dt ∂φ/∂t),  d/dt ∂φ/∂t = drift − Ȧ q̇
* L  = [J  E2]                       (n×n, invertible)                       (eq. (4))

These are evaluated at the *measured* q (which a real robot never holds exactly on φ = 0);
on the manifold they are the paper's J = [I; ∂ψ/∂q1], v = [0; ∂ψ/∂t].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..exceptions import SingularPartitionError
from ..robot import Configuration
from .constraint import Constraint, ConstraintValues
from .partition import Partition, choose_partition


def _solve_small(A2: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A2⁻¹ B for a small square A2 (m ≤ 3 in practice): closed form for m = 1."""
    if A2.shape[0] == 1:
        return B / A2[0, 0]
    return np.linalg.solve(A2, B)


@dataclass
class ConstrainedState:
    """A constraint evaluated at one (q, q̇, t), with the paper's derived quantities.

    Attributes mirror the paper's symbols; all arrays are in the user's joint order.
    """

    constraint: Constraint
    config: Configuration
    t: float
    values: ConstraintValues
    partition: Partition
    A2_inv_A1: np.ndarray = field(repr=False)
    J: np.ndarray = field(repr=False)  #: n×(n−m)
    v: np.ndarray = field(repr=False)  #: n
    A2_cond: float = 1.0

    @classmethod
    def from_values(
        cls, constraint: Constraint, values: ConstraintValues, config: Configuration, t: float
    ) -> ConstrainedState:
        part = constraint.partition
        A = values.A
        A1 = A[:, part.q1]
        A2 = A[:, part.q2]
        cond = _condition(A, A2)
        if not cond < constraint.max_condition:
            better = choose_partition(A)
            names = constraint.robot.joint_names
            raise SingularPartitionError(
                f"{constraint.name}: A2 = ∂φ/∂q2 is ill-conditioned at the partition "
                f"q2 = {[names[i] for i in part.q2]} (condition number {cond:.3g} ≥ "
                f"{constraint.max_condition:.3g}) at q = {np.round(config.q, 4).tolist()}; "
                f"try partition q2 = {[names[i] for i in better.q2]}"
            )
        G = _solve_small(A2, np.column_stack([A1, values.phi_t]))
        A2_inv_A1, A2_inv_phit = G[:, :-1], G[:, -1]
        n, nm = constraint.n, constraint.n - constraint.m
        J = np.zeros((n, nm))
        J[part.q1, np.arange(nm)] = 1.0
        J[part.q2, :] = -A2_inv_A1
        v = np.zeros(n)
        v[part.q2] = -A2_inv_phit
        return cls(constraint, config, t, values, part, A2_inv_A1, J, v, cond)

    # --- the paper's symbols -----------------------------------------------------------------

    @property
    def q(self) -> np.ndarray:
        return self.config.q

    @property
    def dq(self) -> np.ndarray | None:
        return self.config.dq

    @property
    def phi(self) -> np.ndarray:
        """φ(q, t)."""
        return self.values.phi

    @property
    def A(self) -> np.ndarray:
        """A = ∂φ/∂q."""
        return self.values.A

    @property
    def A2(self) -> np.ndarray:
        """A2 = A E2 (m×m)."""
        return self.values.A[:, self.partition.q2]

    @property
    def E1(self) -> np.ndarray:
        return self.partition.E1

    @property
    def E2(self) -> np.ndarray:
        return self.partition.E2

    @property
    def L(self) -> np.ndarray:
        """L = [J  E2] (eq. (4))."""
        return np.hstack([self.J, self.E2])

    @property
    def q1(self) -> np.ndarray:
        return self.config.q[self.partition.q1]

    @property
    def dq1(self) -> np.ndarray:
        return self._need_dq()[self.partition.q1]

    def _need_dq(self) -> np.ndarray:
        if self.config.dq is None:
            raise ValueError("this ConstrainedState was built without q̇")
        return self.config.dq

    @property
    def J_dot(self) -> np.ndarray:
        """J̇ = −E2 A2⁻¹ Ȧ J along the motion (n×(n−m))."""
        if "_J_dot" not in self.__dict__:
            self._need_dq()
            Jd = np.zeros_like(self.J)
            Jd[self.partition.q2, :] = -_solve_small(self.A2, self.values.A_dot @ self.J)
            self.__dict__["_J_dot"] = Jd
        return self.__dict__["_J_dot"]

    @property
    def v_dot(self) -> np.ndarray:
        """v̇ = −E2 A2⁻¹ (Ȧ v + d/dt ∂φ/∂t), with d/dt ∂φ/∂t = drift − Ȧ q̇."""
        if "_v_dot" not in self.__dict__:
            dq = self._need_dq()
            A_dot = self.values.A_dot
            rhs = A_dot @ self.v + self.values.drift - A_dot @ dq
            vd = np.zeros(self.constraint.n)
            vd[self.partition.q2] = -_solve_small(self.A2, rhs)
            self.__dict__["_v_dot"] = vd
        return self.__dict__["_v_dot"]

    def phi_dot(self) -> np.ndarray:
        """φ̇ = A q̇ + ∂φ/∂t."""
        return self.values.A @ self._need_dq() + self.values.phi_t


def _condition(A: np.ndarray, A2: np.ndarray) -> float:
    """σmax(A) / σmin(A2): how well q2 absorbs the constraint (∞ when A2 is singular)."""
    if A2.shape[0] == 1:
        a2 = abs(A2[0, 0])
        return float(np.sqrt(A[0] @ A[0]) / a2) if a2 > 0 else np.inf
    smin = np.linalg.svd(A2, compute_uv=False)[-1]
    return float(np.linalg.norm(A, 2) / smin) if smin > 0 else np.inf
