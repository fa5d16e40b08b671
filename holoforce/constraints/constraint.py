"""The holonomic constraint φ(q, t) = 0 and everything the paper derives from it.

A subclass implements four small methods (like pink's and mink's ``Task``):

* :meth:`Constraint.value` — φ(q, t) ∈ Rᵐ,
* :meth:`Constraint.jacobian` — A = ∂φ/∂q ∈ Rᵐˣⁿ,
* :meth:`Constraint.time_derivative` — ∂φ/∂t ∈ Rᵐ,
* :meth:`Constraint.drift` — the acceleration-level term with φ̈ = A q̈ + drift, i.e.
  drift = (∂A/∂q · q̇) q̇ + 2 (∂A/∂t) q̇ + ∂²φ/∂t²,

and optionally :meth:`Constraint.jacobian_dot` (Ȧ along the motion, default: a directional
central difference of :meth:`jacobian`) and :meth:`Constraint.evaluate` (all of the above from
one cached :class:`~holoforce.robot.Configuration`, for speed).

From these the base class derives, generically in n and m (PAPER_MATH.md §1, eqs. (1), (2),
(4)): the partition q = (q1, q2), ψ with q2 = ψ(q1, t) (warm-started Newton), the velocity map
q̇ = J q̇1 + v with J = [I; −A2⁻¹A1] and v = [0; −A2⁻¹ ∂φ/∂t], and J̇, v̇ along the motion.
Per control step these are computed once into a :class:`~holoforce.constraints.state.
ConstrainedState` (see :meth:`Constraint.state`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..exceptions import (
    ConstraintDefinitionError,
    ProjectionError,
    SingularPartitionError,
)
from ..robot import Configuration, Robot
from ..robot.validation import as_time, as_vector
from .partition import Partition, choose_partition

#: Condition number of A2 beyond which a partition is refused.
DEFAULT_MAX_CONDITION = 1e8


@dataclass(frozen=True)
class ConstraintValues:
    """Everything a constraint gives at one state (q, q̇, t), in the user's joint order."""

    phi: np.ndarray  #: φ (m,)
    A: np.ndarray  #: A = ∂φ/∂q (m, n)
    phi_t: np.ndarray  #: ∂φ/∂t (m,)
    A_dot: np.ndarray | None  #: Ȧ = ∂A/∂q·q̇ + ∂A/∂t (m, n); None without q̇
    drift: np.ndarray | None  #: φ̈ − A q̈ (m,); None without q̇


class Constraint(ABC):
    """A holonomic constraint φ(q, t) = 0 on a robot, φ: Rⁿ × R → Rᵐ.

    Args:
        robot: the robot whose joint coordinates q the constraint is written in.
        m: number of scalar constraints.
        partition: indices (or joint names) of the m dependent joints q2; ``None`` chooses
            them by pivoted QR of A at ``reference_q`` (see :func:`choose_partition`).
        reference_q: configuration where the automatic partition is chosen and where ψ's
            Newton iteration starts the first time (default: the robot's neutral q).
        name: a label for messages.
        max_condition: largest condition number of A2 accepted by :meth:`state`.
        newton_tol: tolerance on ‖φ‖ for :meth:`psi`.
        newton_max_iter: iteration cap for :meth:`psi`.
    """

    def __init__(
        self,
        robot: Robot,
        m: int,
        *,
        partition: Sequence[int] | Sequence[str] | Partition | None = None,
        reference_q: np.ndarray | None = None,
        name: str = "",
        max_condition: float = DEFAULT_MAX_CONDITION,
        newton_tol: float = 1e-12,
        newton_max_iter: int = 50,
    ) -> None:
        if not isinstance(robot, Robot):
            raise ConstraintDefinitionError(f"robot must be a holoforce Robot, got {robot!r}")
        if not 1 <= int(m) < robot.nv:
            raise ConstraintDefinitionError(
                f"m must satisfy 1 <= m < n = {robot.nv} (a constraint must leave motion), got {m}"
            )
        if newton_tol <= 0 or newton_max_iter < 1:
            raise ConstraintDefinitionError("newton_tol must be > 0 and newton_max_iter >= 1")
        self.robot = robot
        self.m = int(m)
        self.n = robot.nv
        self.name = name or type(self).__name__
        self.max_condition = float(max_condition)
        self.newton_tol = float(newton_tol)
        self.newton_max_iter = int(newton_max_iter)
        self.reference_q = (
            robot.neutral() if reference_q is None else robot.check_q(reference_q)
        )
        self._partition_spec = partition
        self._partition: Partition | None = None
        self._q2_last: np.ndarray | None = None  # warm start of psi

    # --- what a subclass implements ---------------------------------------------------------

    @abstractmethod
    def value(self, q: np.ndarray, t: float) -> np.ndarray:
        """φ(q, t) (m,)."""

    @abstractmethod
    def jacobian(self, q: np.ndarray, t: float) -> np.ndarray:
        """A(q, t) = ∂φ/∂q (m, n)."""

    @abstractmethod
    def time_derivative(self, q: np.ndarray, t: float) -> np.ndarray:
        """∂φ/∂t (m,)."""

    @abstractmethod
    def drift(self, q: np.ndarray, dq: np.ndarray, t: float) -> np.ndarray:
        """φ̈ − A q̈ = (∂A/∂q·q̇) q̇ + 2 (∂A/∂t) q̇ + ∂²φ/∂t² (m,)."""

    def jacobian_dot(self, q: np.ndarray, dq: np.ndarray, t: float, h: float = 1e-6):
        """Ȧ = ∂A/∂q·q̇ + ∂A/∂t along the motion (m, n).

        Default: central difference of :meth:`jacobian` along (q̇, 1); ready-made kinds
        override it with the exact expression.
        """
        return (self.jacobian(q + h * dq, t + h) - self.jacobian(q - h * dq, t - h)) / (2 * h)

    def evaluate(self, config: Configuration, t: float, need_rates: bool = True):
        """All constraint values at a cached configuration (override to share kinematics)."""
        q, dq = config.q, config.dq
        rates = need_rates and dq is not None
        return ConstraintValues(
            phi=self.value(q, t),
            A=self.jacobian(q, t),
            phi_t=self.time_derivative(q, t),
            A_dot=self.jacobian_dot(q, dq, t) if rates else None,
            drift=self.drift(q, dq, t) if rates else None,
        )

    # --- partition q = (q1, q2) -------------------------------------------------------------

    @property
    def partition(self) -> Partition:
        """Indices of q1 (independent, n − m) and q2 (dependent, m) in the user's joint order."""
        if self._partition is None:
            self._partition = self._resolve_partition(self._partition_spec)
        return self._partition

    def _resolve_partition(self, spec) -> Partition:
        if isinstance(spec, Partition):
            part = spec
        elif spec is None:
            A = self.jacobian(self.reference_q, 0.0)
            part = choose_partition(A)
        else:
            idx = [self.robot.joint_names.index(s) if isinstance(s, str) else int(s) for s in spec]
            part = Partition.from_q2(idx, self.n)
        if len(part.q2) != self.m:
            raise ConstraintDefinitionError(
                f"{self.name}: the partition must name m = {self.m} dependent joints q2, "
                f"got {list(part.q2)}"
            )
        return part

    # --- derived quantities -----------------------------------------------------------------

    def state(self, q, dq, t: float, check: bool = True, config: Configuration | None = None):
        """The constrained state at measured (q, q̇, t): A, A2⁻¹, J, v, J̇, v̇, E1, E2, L.

        Computed once; controllers, plants and plots share it (PAPER_MATH.md §1).
        """
        from .state import ConstrainedState  # local: state imports this module

        if config is None:
            config = Configuration(self.robot, q, dq, check=check)
        return ConstrainedState.from_values(self, self.evaluate(config, t), config, t)

    def psi(self, q1, t: float, q2_guess=None) -> np.ndarray:
        """q2 = ψ(q1, t), the dependent joints that put the robot on the constraint.

        Newton's method on φ(q1, q2, t) = 0 in q2, warm-started from the last solution (or
        ``q2_guess``), with a backtracking step so that ‖φ‖ decreases.

        Raises:
            ProjectionError: no solution within ``newton_max_iter`` iterations (typically the
                surface is out of reach from this q1).
            SingularPartitionError: A2 became singular on the way.
        """
        part = self.partition
        t = as_time(t)
        q1 = as_vector(q1, self.n - self.m, "q1")
        if q2_guess is None:
            q2_guess = self._q2_last if self._q2_last is not None else self.reference_q[part.q2]
        q = part.join(q1, as_vector(q2_guess, self.m, "q2_guess"))
        q = self._newton(q, t, part.q2, f"q2 = psi(q1={q1}, t={t:g})")
        self._q2_last = q[part.q2].copy()
        return q[part.q2].copy()

    def project(self, q, t: float, joints: Sequence[int] | None = None) -> np.ndarray:
        """The configuration on φ(·, t) = 0 nearest ``q`` in the given joints (default: q2).

        Gauss–Newton in the selected joints (least-norm steps when there are more than m).
        """
        q = self.robot.check_q(q).copy()
        idx = np.asarray(self.partition.q2 if joints is None else joints, dtype=int)
        return self._newton(q, as_time(t), idx, f"projection of q={q}")

    def _newton(self, q: np.ndarray, t: float, idx: np.ndarray, what: str) -> np.ndarray:
        q = q.copy()
        phi = self.value(q, t)
        err = float(np.linalg.norm(phi))
        for _ in range(self.newton_max_iter):
            if err <= self.newton_tol:
                return q
            A = self.jacobian(q, t)[:, idx]
            step, *_ = np.linalg.lstsq(A, -phi, rcond=None)
            if not np.isfinite(step).all():
                raise SingularPartitionError(f"{self.name}: A2 is singular during {what}")
            alpha = 1.0
            while alpha > 1e-4:
                trial = q.copy()
                trial[idx] += alpha * step
                phi_trial = self.value(trial, t)
                err_trial = float(np.linalg.norm(phi_trial))
                if err_trial < err or err_trial <= self.newton_tol:
                    break
                alpha *= 0.5
            else:
                break
            q, phi, err = trial, phi_trial, err_trial
        if err <= max(self.newton_tol, 1e-10):
            return q
        raise ProjectionError(
            f"{self.name}: no solution for {what}: ‖φ‖ = {err:.3g} after "
            f"{self.newton_max_iter} Newton iterations (is the surface within reach?)"
        )

    def on_manifold(self, q1, t: float) -> np.ndarray:
        """q = (q1, ψ(q1, t)) in the user's joint order (eq. (1))."""
        part = self.partition
        q1 = as_vector(q1, self.n - self.m, "q1")
        return part.join(q1, self.psi(q1, t))

    def velocity_map(self, q1, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(J, v) of eq. (2) at q = (q1, ψ(q1, t)): q̇ = J q̇1 + v, with AJ = 0, Av + ∂φ/∂t = 0."""
        q = self.on_manifold(q1, t)
        st = self.state(q, None, t)
        return st.J, st.v

    def check_lambda(self, lam) -> np.ndarray:
        """λ as a finite vector of size m (a wrong size names this constraint)."""
        return as_vector(lam, self.m, f"lambda for constraint {self.name!r} (m={self.m})")

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, m={self.m}, robot={self.robot.name!r})"
