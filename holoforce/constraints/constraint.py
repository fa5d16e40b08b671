"""The holonomic constraint φ(q, t) = 0 and everything the paper derives from it.

A subclass implements four small methods (like pink's and mink's ``Task``):

* :meth:`Constraint.value` — φ(q, t) ∈ Rᵐ,
* :meth:`Constraint.jacobian` — A = ∂φ/∂q ∈ Rᵐˣⁿ,
* :meth:`Constraint.time_derivative` — ∂φ/∂t ∈ Rᵐ,
* :meth:`Constraint.drift` — the acceleration-level term with φ̈ = A q̈ + drift, i.e.
  drift = (∂A/∂q · q̇) q̇ + 2 (∂A/∂t) q̇ + ∂²φ/∂t²,

and optionally :meth:`Constraint.jacobian_dot` (Ȧ along the motion, default: a directional
central difference of :meth:`jacobian`), :meth:`Constraint.evaluate` (all of the above from
one cached :class:`~holoforce.robot.Configuration`, for speed) and :meth:`Constraint.residual`
(φ, A, ∂φ/∂t from one kinematics pass, used by ψ's Newton iteration).

From these the base class derives, generically in n and m (eqs. (1), (2), (4)): the partition
q = (q1, q2), the velocity map q̇ = J q̇1 + v with J = [I; −A2⁻¹A1] and v = [0; −A2⁻¹ ∂φ/∂t],
and J̇, v̇ along the motion. Per control step these are computed once into a
:class:`~holoforce.constraints.state.ConstrainedState` (see :meth:`Constraint.state`). ψ with
q2 = ψ(q1, t) (warm-started Newton) and the projection onto φ = 0 are the solver of
:mod:`holoforce.constraints.psi`, which the base class inherits.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..exceptions import (
    ConstraintDefinitionError,
    format_choices,
)
from ..robot import Configuration, Robot
from ..robot.validation import as_time, as_vector
from .geometry import finite_vector
from .motion import Motion
from .partition import Partition, choose_partition
from .psi import ManifoldSolver
from .state import ConstrainedState

if TYPE_CHECKING:  # pragma: no cover
    from .geometry import SurfaceGeometry

#: Condition number of A2 beyond which a partition is refused.
DEFAULT_MAX_CONDITION = 1e8


@dataclass(slots=True)
class ConstraintValues:
    """Everything a constraint gives at one state (q, q̇, t), in the user's joint order."""

    phi: np.ndarray  #: φ (m,)
    A: np.ndarray  #: A = ∂φ/∂q (m, n)
    phi_t: np.ndarray  #: ∂φ/∂t (m,)
    A_dot: np.ndarray | None  #: Ȧ = ∂A/∂q·q̇ + ∂A/∂t (m, n); None without q̇
    drift: np.ndarray | None  #: φ̈ − A q̈ (m,); None without q̇


class Constraint(ManifoldSolver, ABC):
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

    Attributes:
        uses_finite_differences: True when some derivative is computed by finite
            differences (slower and less accurate; see :class:`CustomConstraint`).
        frame: name of the robot frame in contact (``None`` for joint-space constraints).
        curvature_bound: L with |φᵢ(q + δ) − φᵢ(q) − A δ| ≤ ½ L ‖δ‖² for steps δ in q2, or
            ``None`` when unknown. With it, Newton accepts a step without evaluating φ again
            once √m ½ L ‖δ‖² ≤ newton_tol/10 (Kantorovich: the step's residual is then
            certified below the tolerance); ready-made kinds set it from the robot's reach.
    """

    uses_finite_differences: bool = False
    frame: str | None = None
    curvature_bound: float | None = None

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
        if not newton_tol > 0 or newton_max_iter < 1:
            raise ConstraintDefinitionError("newton_tol must be > 0 and newton_max_iter >= 1")
        if not max_condition > 1:
            raise ConstraintDefinitionError(f"max_condition must be > 1, got {max_condition}")
        self.robot = robot
        self.m = int(m)
        self.n = robot.nv
        self.name = name or type(self).__name__
        self.max_condition = float(max_condition)
        self.newton_tol = float(newton_tol)
        self.newton_max_iter = int(newton_max_iter)
        try:
            self.reference_q = (
                robot.neutral() if reference_q is None else robot.check_q(reference_q).copy()
            )
        except (ValueError, TypeError) as exc:
            raise ConstraintDefinitionError(f"{self.name}: reference_q: {exc}") from None
        self._partition_spec = partition
        self._partition: Partition | None = None
        self._init_solver()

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

    def jacobian_dot(
        self, q: np.ndarray, dq: np.ndarray, t: float, h: float = 1e-6
    ) -> np.ndarray:
        """Ȧ = ∂A/∂q·q̇ + ∂A/∂t along the motion (m, n).

        Default: central difference of :meth:`jacobian` along (q̇, 1), accurate to about
        1e-8 relative; ready-made kinds override it with the exact expression.
        """
        return (self.jacobian(q + h * dq, t + h) - self.jacobian(q - h * dq, t - h)) / (2 * h)

    def residual(self, q: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(φ, A, ∂φ/∂t) at (q, t), for Newton. Override to share one kinematics pass.

        ``q`` is trusted (finite, right size): this is the inner loop of :meth:`psi`.
        """
        return self.value(q, t), self.jacobian(q, t), self.time_derivative(q, t)

    def evaluate(
        self, config: Configuration, t: float, need_rates: bool = True
    ) -> ConstraintValues:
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

    def surface(self, t: float = 0.0) -> SurfaceGeometry | None:
        """The surface to draw at time t (:class:`SurfaceGeometry`), ``None`` if not geometric."""
        return None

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
            if isinstance(spec, str | int):
                spec = [spec]
            names = self.robot.joint_names
            idx = []
            for s in spec:
                if isinstance(s, str):
                    if s not in names:
                        raise ConstraintDefinitionError(
                            f"{self.name}: partition names joint {s!r}, which robot "
                            f"{self.robot.name!r} does not have; its joints are "
                            f"{format_choices(names)}"
                        )
                    idx.append(names.index(s))
                else:
                    idx.append(int(s))
            part = Partition.from_q2(idx, self.n)
        if part.n != self.n or len(part.q2) != self.m:
            raise ConstraintDefinitionError(
                f"{self.name}: the partition must name m = {self.m} dependent joints q2 "
                f"out of n = {self.n}, got {list(part.q2)}"
            )
        return part

    # --- derived quantities -----------------------------------------------------------------

    def state(
        self,
        q: np.ndarray,
        dq: np.ndarray | None,
        t: float,
        check: bool = True,
        config: Configuration | None = None,
    ) -> ConstrainedState:
        """The constrained state at measured (q, q̇, t): A, A2⁻¹, J, v, J̇, v̇, E1, E2, L.

        Computed once; controllers, plants and plots share it (docs/theory.md#constrained-dynamics).

        Raises:
            NonFiniteError, DimensionError: bad q, q̇ or t (when ``check``).
            SingularPartitionError: A2 is singular or ill-conditioned at q.
        """
        if config is None:
            if check:
                q, dq, t = self._check_state(q, dq, t)
            config = Configuration(self.robot, q, dq, check=False)
        return ConstrainedState.from_values(self, self.evaluate(config, t), config, t)

    def _check_state(self, q, dq, t):
        """Validated (q, q̇, t); float64 arrays of the right size pass with one sum test."""
        n = self.n
        if (
            type(q) is np.ndarray
            and q.dtype == np.float64
            and q.shape == (n,)
            and (dq is None or _is_float_vector(dq, n))
            and isinstance(t, float | int)
        ):
            # A NaN or an infinity makes the sum non-finite (tolist + sum beats ndarray.sum
            # on vectors this small).
            total = sum(q.tolist()) + (0.0 if dq is None else sum(dq.tolist())) + t
            if math.isfinite(total):
                return q, dq, float(t)
        q = self.robot.check_q(q)
        dq = None if dq is None else self.robot.check_dq(dq)
        return q, dq, as_time(t)

    def check_lambda(self, lam) -> np.ndarray:
        """λ as a finite vector of size m (a wrong size names this constraint)."""
        return as_vector(lam, self.m, f"lambda for constraint {self.name!r} (m={self.m})")

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, m={self.m}, robot={self.robot.name!r})"

    # --- for the ``perturbed`` copies of a kind (the true constraint of an uncertain one) ---

    def _check_deltas(self, unknown: Mapping, what: str, expected: str, why: str = "") -> None:
        """Refuse the deltas ``unknown`` that ``what`` (e.g. "a plane") has not, naming the
        ones it has (``expected``); ``why`` a parenthesis on why not."""
        if unknown:
            why = f" ({why})" if why else ""
            raise ConstraintDefinitionError(
                f"{self.name}: {what} has no parameter(s) {sorted(unknown)} to perturb{why}; "
                f"expected {expected}"
            )

    def _shifted(self, value: np.ndarray, offset, size: int) -> np.ndarray:
        """A copy of ``value`` plus the ``offset`` delta (``size`` numbers; none: a copy)."""
        if offset is None:
            return value.copy()
        return value + finite_vector(offset, size, f"{self.name}: offset delta")

    def _combined_motion(self, delta, size: int):
        """The signal of the nominal motion plus ``delta`` (``None`` when both are absent)."""
        own = getattr(self, "motion", None)
        if delta is None:
            return None if own is None else own.signal
        extra = Motion(delta, size, f"{self.name}: motion delta")
        return extra.signal if own is None else (own + extra).signal

    def _common_kwargs(self) -> dict:
        """Constructor arguments a perturbed copy keeps (partition, reference q, Newton's)."""
        return {
            "partition": self.partition,
            "reference_q": self.reference_q.copy(),
            "max_condition": self.max_condition,
            "newton_tol": self.newton_tol,
            "newton_max_iter": self.newton_max_iter,
        }


def _is_float_vector(x, n: int) -> bool:
    return type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (n,)
