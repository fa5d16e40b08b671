"""Uncertain constraints: a nominal φ* (what the controller knows) and the true φ (the plant's).

docs/theory.md#constrained-dynamics: φ = φ* + Δφ, A = A* + ΔA, ψ = ψ* + Δψ, J = J* + E2 ΔJ2 with
ΔJ2 = ∂Δψ/∂q1 and ‖ΔJ2‖ ≤ δ. Both parts are full :class:`Constraint` objects in the same joint
vector q (the true one may live on a perturbed copy of the robot: same joints, other link
lengths), so the controller is given ``nominal`` and the simulated plant ``true``.

The true constraint is built in one of two ways:

* parameter deltas of a ready-made kind (:meth:`UncertainConstraint.from_parameters`): an
  offset, a tilt of the normal or direction, extra surface motion d(t), and the robot's own
  link-length error (the same kind on ``robot.perturbed(...)``), as in the paper;
* an additive Δφ(q, t) (:class:`AdditiveUncertainty`, :meth:`UncertainConstraint.additive`)
  from a callable, with optional derivative callables (finite differences otherwise).

The bound δ of ‖ΔJ2‖ that the robust term (13) needs is estimated by sampling with
:meth:`UncertainConstraint.delta_J2_bound`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import (
    ConstraintDefinitionError,
    ConstraintError,
    ProjectionError,
    SingularPartitionError,
)
from ..robot import Configuration
from ..robot.validation import as_time, as_vector
from .constraint import Constraint, ConstraintValues
from .custom import CustomConstraint


class AdditiveUncertainty(Constraint):
    """The true constraint φ(q, t) = φ*(q, t) + Δφ(q, t), on the nominal robot.

    Args:
        nominal: φ*.
        delta_phi: Δφ(q, t) → (m,).
        delta_jacobian: ΔA(q, t) → (m, n), optional (central differences otherwise).
        delta_time_derivative: ∂Δφ/∂t(q, t) → (m,), optional.
        delta_drift: (q, q̇, t) → (m,), optional: the drift of Δφ.
        delta_jacobian_dot: (q, q̇, t) → (m, n), optional: the Ȧ of Δφ.
        name: a name (default ``"<nominal> (true)"``).

    The partition, reference configuration and Newton settings are the nominal's.
    """

    def __init__(
        self,
        nominal: Constraint,
        delta_phi: Callable,
        *,
        delta_jacobian: Callable | None = None,
        delta_time_derivative: Callable | None = None,
        delta_drift: Callable | None = None,
        delta_jacobian_dot: Callable | None = None,
        name: str | None = None,
    ) -> None:
        if not isinstance(nominal, Constraint):
            raise ConstraintDefinitionError(f"nominal must be a Constraint, got {nominal!r}")
        super().__init__(
            nominal.robot,
            nominal.m,
            partition=nominal.partition,
            reference_q=nominal.reference_q,
            name=name or f"{nominal.name} (true)",
            max_condition=nominal.max_condition,
            newton_tol=nominal.newton_tol,
            newton_max_iter=nominal.newton_max_iter,
        )
        self.nominal = nominal
        self.delta = CustomConstraint(
            nominal.robot,
            nominal.m,
            delta_phi,
            jacobian=delta_jacobian,
            time_derivative=delta_time_derivative,
            drift=delta_drift,
            jacobian_dot=delta_jacobian_dot,
            partition=nominal.partition,
            reference_q=nominal.reference_q,
            name=f"Δφ of {nominal.name}",
        )
        self.frame = nominal.frame
        self.uses_finite_differences = (
            nominal.uses_finite_differences or self.delta.uses_finite_differences
        )

    def value(self, q, t: float) -> np.ndarray:
        return self.nominal.value(q, t) + self.delta.value(q, t)

    def jacobian(self, q, t: float) -> np.ndarray:
        return self.nominal.jacobian(q, t) + self.delta.jacobian(q, t)

    def time_derivative(self, q, t: float) -> np.ndarray:
        return self.nominal.time_derivative(q, t) + self.delta.time_derivative(q, t)

    def drift(self, q, dq, t: float) -> np.ndarray:
        return self.nominal.drift(q, dq, t) + self.delta.drift(q, dq, t)

    def jacobian_dot(self, q, dq, t: float, h: float = 1e-6) -> np.ndarray:
        return self.nominal.jacobian_dot(q, dq, t) + self.delta.jacobian_dot(q, dq, t)

    def residual(self, q, t):
        phi, A, phi_t = self.nominal.residual(q, t)
        d = self.delta
        return phi + d.value(q, t), A + d.jacobian(q, t), phi_t + d.time_derivative(q, t)

    def evaluate(self, config: Configuration, t: float, need_rates: bool = True):
        base = self.nominal.evaluate(config, t, need_rates)
        q, dq, d = config.q, config.dq, self.delta
        rates = base.A_dot is not None
        return ConstraintValues(
            base.phi + d.value(q, t),
            base.A + d.jacobian(q, t),
            base.phi_t + d.time_derivative(q, t),
            base.A_dot + d.jacobian_dot(q, dq, t) if rates else None,
            base.drift + d.drift(q, dq, t) if rates else None,
        )


@dataclass(frozen=True)
class DeltaBound:
    """A sampled estimate of sup ‖X(q1, t)‖ over a region (X = ΔJ2, or ΔA J).

    Attributes:
        value: the largest norm found (spectral norm; a lower estimate of the true sup, see
            rfc/0002-constraint-api.md: multiply by a margin for a guaranteed δ).
        q1: where it was reached.
        t: when it was reached.
        sampled: the largest norm over the random samples alone (before refinement).
        n_samples: samples evaluated.
        n_failed: samples skipped because ψ or ψ* does not exist there (out of reach).
    """

    value: float
    q1: np.ndarray
    t: float
    sampled: float
    n_samples: int
    n_failed: int
    norms: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))

    def __float__(self) -> float:
        return self.value


class UncertainConstraint:
    """A nominal constraint φ* and the true one φ in the same joint coordinates.

    Args:
        nominal: what the controller is given.
        true: what the plant enforces (same joints and m; possibly on a perturbed robot).
        name: a name (default: the nominal's).
        meta: plain data describing the definition (the loader stores the file's content).

    Raises:
        ConstraintDefinitionError: different n, m, joints or partition.
    """

    def __init__(
        self, nominal: Constraint, true: Constraint, *, name: str | None = None, meta=None
    ) -> None:
        for label, c in (("nominal", nominal), ("true", true)):
            if not isinstance(c, Constraint):
                raise ConstraintDefinitionError(f"{label} must be a Constraint, got {c!r}")
        if (nominal.n, nominal.m) != (true.n, true.m):
            raise ConstraintDefinitionError(
                f"nominal and true constraints differ in size: (n, m) = "
                f"{(nominal.n, nominal.m)} vs {(true.n, true.m)}"
            )
        if nominal.robot.joint_names != true.robot.joint_names:
            raise ConstraintDefinitionError(
                f"nominal and true robots have different joints: {nominal.robot.joint_names} vs "
                f"{true.robot.joint_names}"
            )
        if nominal.partition != true.partition:
            raise ConstraintDefinitionError(
                f"nominal and true constraints use different partitions (q2 = "
                f"{nominal.partition.q2.tolist()} vs {true.partition.q2.tolist()}): "
                "Δψ is only defined at the same q1; give the same partition"
            )
        self.nominal = nominal
        self.true = true
        self.name = name or nominal.name
        self.meta = {} if meta is None else meta

    # --- builders -----------------------------------------------------------------------

    @classmethod
    def exact(cls, constraint: Constraint) -> UncertainConstraint:
        """No uncertainty: nominal and true are the same object."""
        return cls(constraint, constraint)

    @classmethod
    def from_parameters(cls, nominal: Constraint, **deltas) -> UncertainConstraint:
        """True = the same kind with parameter deltas: ``nominal.perturbed(**deltas)``.

        ``deltas`` depend on the kind (see each kind's ``perturbed``): ``offset``, ``tilt``
        (rad) with ``axis`` and ``pivot``, ``motion`` (Δd(t)), ``radius``, and ``robot`` (a
        perturbed robot: the link-length error).
        """
        perturb = getattr(nominal, "perturbed", None)
        if perturb is None:
            raise ConstraintDefinitionError(
                f"{nominal.name}: {type(nominal).__name__} has no parameters; use "
                "UncertainConstraint.additive with a Δφ callable"
            )
        return cls(nominal, perturb(**deltas))

    @classmethod
    def additive(cls, nominal: Constraint, delta_phi: Callable, **derivatives):
        """True = φ* + Δφ(q, t) (:class:`AdditiveUncertainty`; ``delta_jacobian=``, ...)."""
        return cls(nominal, AdditiveUncertainty(nominal, delta_phi, **derivatives))

    # --- the paper's Δ quantities -------------------------------------------------------

    @property
    def m(self) -> int:
        return self.nominal.m

    @property
    def n(self) -> int:
        return self.nominal.n

    @property
    def partition(self):
        return self.nominal.partition

    def delta_phi(self, q, t: float) -> np.ndarray:
        """Δφ = φ − φ* at the same (q, t)."""
        return self.true.value(q, t) - self.nominal.value(q, t)

    def delta_A(self, q, t: float) -> np.ndarray:
        """ΔA = A − A* at the same (q, t)."""
        return self.true.jacobian(q, t) - self.nominal.jacobian(q, t)

    def delta_psi(self, q1, t: float) -> np.ndarray:
        """Δψ = ψ(q1, t) − ψ*(q1, t) (the paper's ΔΩ)."""
        q2_nom = self.nominal.psi(q1, t)
        return self.true.psi(q1, t, q2_guess=q2_nom) - q2_nom

    def delta_J2(self, q1, t: float) -> np.ndarray:
        """ΔJ2 = ∂ψ/∂q1 − ∂ψ*/∂q1 at the same (q1, t) (m×(n−m))."""
        return self._delta_J2(as_vector(q1, self.n - self.m, "q1"), as_time(t))

    def _delta_J2(self, q1: np.ndarray, t: float, q2_guess=None) -> np.ndarray:
        q2 = self.partition.q2
        J_nom, _ = self.nominal.velocity_map(q1, t, q2_guess)
        q2_nom = self.nominal._q2_last
        J_true, _ = self.true.velocity_map(q1, t, q2_nom)
        return J_true[q2] - J_nom[q2]

    def _delta_AJ(self, q1: np.ndarray, t: float, q2_guess=None) -> np.ndarray:
        q2_nom = self.nominal.psi(q1, t, q2_guess)
        q = self.true.on_manifold(q1, t, q2_nom)
        J = self.true.state(q, None, t).J
        return (self.true.jacobian(q, t) - self.nominal.jacobian(q, t)) @ J

    def delta_J2_bound(self, region=None, **sampling) -> DeltaBound:
        """Estimate δ = sup ‖ΔJ2(q1, t)‖ (spectral norm) by sampling.

        Args (all but ``region`` by keyword; the defaults are :meth:`_sup`'s):
            region: ``(low, high)``: a box of q1 (scalars or (n−m,) vectors) sampled
                uniformly. Give either ``region`` or ``q1_samples``.
            q1_samples: explicit samples (N, n−m), e.g. along a desired trajectory.
            t_range: ``(t0, t1)``: times are drawn uniformly in it (one per sample).
            t_samples: explicit times, one per ``q1_samples`` row (instead of ``t_range``).
            n_samples: number of random samples in ``region`` (default 200).
            rng: a NumPy generator or seed (default: seed 0, reproducible).
            refine: with a region, polish the best sample by a bounded Nelder–Mead ascent
                (default true).

        Returns:
            A :class:`DeltaBound`: the largest value found and where. Samples where ψ or ψ*
            does not exist (the surface is out of reach) are skipped and counted.

        Raises:
            ProjectionError: no sample could be evaluated.
        """
        return self._sup(self._delta_J2, region, **sampling)

    def delta_AJ_bound(self, region=None, **sampling) -> DeltaBound:
        """Estimate sup ‖ΔA J‖ on the true manifold (the kf‖ΔAJ‖² of condition (14)).

        Same arguments as :meth:`delta_J2_bound`.
        """
        return self._sup(self._delta_AJ, region, **sampling)

    # --- sampling -----------------------------------------------------------------------

    def _sup(
        self,
        fn,
        region=None,
        *,
        q1_samples=None,
        t_range=(0.0, 0.0),
        t_samples=None,
        n_samples: int = 200,
        rng: np.random.Generator | int | None = None,
        refine: bool = True,
    ) -> DeltaBound:
        """sup ‖fn(q1, t)‖ over the samples the arguments of :meth:`delta_J2_bound` give."""
        k = self.n - self.m
        rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng or 0)
        t0, t1 = (float(x) for x in _pair(t_range, "t_range"))
        if (region is None) == (q1_samples is None):
            raise ConstraintError("give exactly one of region=(low, high) or q1_samples")
        if region is not None:
            low, high = (np.broadcast_to(as_vector_any(x, k, "region"), (k,)) for x in region)
            if np.any(high < low):
                raise ConstraintError(f"region low {low} must not exceed high {high}")
            if n_samples < 1:
                raise ConstraintError(f"n_samples must be >= 1, got {n_samples}")
            Q1 = rng.uniform(low, high, size=(int(n_samples), k))
            Q1[0] = 0.5 * (low + high)
        else:
            Q1 = np.asarray(q1_samples, dtype=float).reshape(-1, k)
            if not np.isfinite(Q1).all():
                raise ConstraintError("q1_samples contain NaN or infinity")
        if t_samples is not None:
            T = np.asarray(t_samples, dtype=float).ravel()
            if T.shape != (len(Q1),):
                raise ConstraintError(f"t_samples must have {len(Q1)} entries, got {T.shape}")
        else:
            T = rng.uniform(t0, t1, size=len(Q1)) if t1 > t0 else np.full(len(Q1), t0)
        saved = _save_warm(self.nominal), _save_warm(self.true)
        try:
            return self._sample(fn, Q1, T, region, (t0, t1), refine)
        finally:
            _restore_warm(self.nominal, saved[0])
            _restore_warm(self.true, saved[1])

    def _sample(self, fn, Q1, T, region, t_range, refine) -> DeltaBound:
        order = _nearest_neighbour_order(Q1, self.nominal.reference_q[self.partition.q1])
        norms = np.full(len(Q1), np.nan)
        q2_at = {}
        self.nominal.reset_warm_start()
        for i in order:
            try:
                norms[i] = np.linalg.norm(fn(Q1[i], float(T[i])), 2)
                q2_at[i] = self.nominal._q2_last.copy()
            except (ProjectionError, SingularPartitionError):
                self.nominal.reset_warm_start()
        ok = np.isfinite(norms)
        if not ok.any():
            raise ProjectionError(
                f"{self.name}: ψ or ψ* exists at none of the {len(Q1)} samples (is the "
                "region within reach?)"
            )
        best = int(np.nanargmax(norms))
        value, q1_best, t_best = float(norms[best]), Q1[best].copy(), float(T[best])
        sampled = value
        if refine and region is not None:
            value, q1_best, t_best = self._refine(
                fn, region, t_range, q1_best, t_best, value, q2_at[best]
            )
        return DeltaBound(value, q1_best, t_best, sampled, int(ok.sum()), int((~ok).sum()), norms)

    def _refine(self, fn, region, t_range, q1, t, value, guess):
        k = self.n - self.m
        low, high = (np.broadcast_to(as_vector_any(x, k, "region"), (k,)) for x in region)
        use_t = t_range[1] > t_range[0]
        x0 = np.append(q1, t) if use_t else q1.copy()
        bounds = list(zip(low, high, strict=True)) + ([t_range] if use_t else [])

        def negative(x):
            tt = float(x[-1]) if use_t else t
            try:
                return -float(np.linalg.norm(fn(x[:k], tt, guess), 2))
            except (ProjectionError, SingularPartitionError):
                return 0.0

        from scipy.optimize import minimize  # here: a slow import, for δ's search only

        res = minimize(
            negative,
            x0,
            method="Nelder-Mead",
            bounds=bounds,
            options={"maxfev": 60 * len(x0), "xatol": 1e-6, "fatol": 1e-10},
        )
        if -res.fun > value:
            x = res.x
            return float(-res.fun), x[:k].copy(), float(x[-1]) if use_t else t
        return value, q1, t

    def __repr__(self) -> str:
        return f"UncertainConstraint({self.name!r}, nominal={self.nominal!r}, true={self.true!r})"


def as_vector_any(x, k: int, name: str) -> np.ndarray:
    """A scalar (broadcast) or a (k,) vector, finite."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0:
        arr = np.full(k, float(arr))
    return as_vector(arr, k, name)


def _pair(x, name: str):
    try:
        a, b = x
    except (TypeError, ValueError):
        raise ConstraintError(f"{name} must be a pair (start, end), got {x!r}") from None
    a, b = as_time(a, name), as_time(b, name)
    if b < a:
        raise ConstraintError(f"{name} must have start <= end, got {x!r}")
    return a, b


def _nearest_neighbour_order(Q: np.ndarray, start: np.ndarray) -> list[int]:
    """A greedy path through the samples from ``start``, so that ψ's warm start stays close."""
    n = len(Q)
    left = np.ones(n, dtype=bool)
    order = []
    here = start
    for _ in range(n):
        d = np.sum((Q - here) ** 2, axis=1)
        d[~left] = np.inf
        i = int(np.argmin(d))
        order.append(i)
        left[i] = False
        here = Q[i]
    return order


def _save_warm(c: Constraint):
    return c._q2_last, c._tangent


def _restore_warm(c: Constraint, saved) -> None:
    c._q2_last, c._tangent = saved
