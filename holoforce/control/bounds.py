"""Sampled estimates of the bounds k̄ (14), d̄3 (15), sup d4 and δ (docs/theory.md#eq-7,
docs/theory.md#lemma-1).

The paper's gain conditions need the bounding functions of Property 5 and the appendix:

    ‖ΔM_r + JᵀM*ΔJ‖ ≤ b_m,     ‖ΔC_r + Jᵀ(M*ΔJ̇ + C*ΔJ)‖ ≤ b_c1 + b_c2 ‖q̇1‖,
    ‖ΔF_r‖ ≤ b_f1 (+ b_f2 ‖q̇1‖),    ‖ΔJ2‖ ≤ δ,

with ΔM = M − M*, ΔC = C − C*, ΔF = F − F*, ΔJ = J − J*, ΔA = A − A* (true minus nominal),
M_r = JᵀMJ, ΔM_r = JᵀΔMJ, ΔC_r = Jᵀ(ΔM J̇ + ΔC J) and ΔF_r = Jᵀ(ΔF + M v̇ + C v). From
them (docs/theory.md#eq-7, with ρ̄1 = sup‖q̇1d‖, ρ̄2 = sup‖q̈1d‖ and λ = ‖Λm‖ = λmax(Λm))

    b2 = b_m λ + b_c2 ρ̄1 + b_f2,  b3 = b_c2 λ,  b4 = b_m λ² + b_c1 λ + 2 b_c2 ρ̄1 λ + b_f2 λ,
    b5 = b_c2 λ²,  d2 = ¼ + b2 + ½(b3+b4+b5),  d3 = ½(b4+b5),  d4 = ½(b3+b5),

and k̄ = sup (d2 + kf ‖ΔA J‖²), d̄3 = sup d3, km ≥ sup d4.

:func:`estimate_bounds` evaluates all of this at sampled states of the *true* constrained
system: (q1, t) from a Latin hypercube over a box of q1 and an interval of t, plus (for
n − m ≤ 3) the box's vertices at 8 times, q on the true constraint
(q2 = ψ(q1, t)), and q̇1 = 0 plus random velocities of norm up to ``dq1_max``; J*, J̇* are
the paper's J*(q1) on the nominal constraint (as the law's default) and A*, M*, C*, F* are
taken at the true state. At each
(q1, t): b_m exactly; b_c1 = ‖G_c(0)‖ and b_c2 = max_k ‖G_c(q̇1_k) − G_c(0)‖ / ‖q̇1_k‖ (G_c is
affine in q̇1, so this is exact along the sampled directions); b_f1 = max_k ‖ΔF_r(q̇1_k)‖ over
the velocity samples and b_f2 = 0 (ΔF_r holds friction, sign(q̇) and disturbances, which are
not affine; the bound is then valid within ‖q̇1‖ ≤ dq1_max). d2, d3, d4 are evaluated per
sample and their maxima taken.

How conservative: the sampled maxima *under*-estimate the true suprema (by how much depends on
the sample count and the region), while the chain of triangle and Young inequalities of (8)
*over*-estimates V̇'s actual disturbance term, typically by an order of magnitude (the λ² factors
in b4, b5). ``safety`` multiplies the final k̄, d̄3, d4 and δ to cover the first effect.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ..exceptions import ConstraintError, ControlError, DimensionError
from ..signals import Signal


class DynamicsModel(Protocol):
    """M(q), C(q, q̇) (Christoffel) and F(q, q̇, t) (gravity + friction + disturbance)."""

    def mass(self, q: np.ndarray) -> np.ndarray: ...

    def coriolis(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray: ...

    def forces(self, q: np.ndarray, dq: np.ndarray, t: float) -> np.ndarray: ...


class RegressorDynamics:
    """M*, C*, F* from a parameterisation and θ: Y(q, q̇, u, u̇) θ = M* u̇ + C* u + F*.

    Y is linear in (u, u̇), so M* e_i = Y(q, 0, 0, e_i)θ − Y(q, 0, 0, 0)θ,
    C* e_i = Y(q, q̇, e_i, 0)θ − Y(q, q̇, 0, 0)θ and F* = Y(q, q̇, 0, 0)θ.
    """

    def __init__(self, parameterization: Any, theta=None) -> None:
        self.parameterization = parameterization
        self.theta = np.asarray(
            parameterization.parameters() if theta is None else theta, dtype=float
        )
        if self.theta.shape != (parameterization.size,):
            raise DimensionError(
                f"theta must have {parameterization.size} entries, got {self.theta.shape}"
            )
        self.n = parameterization.nv

    def _Y(self, q, dq, u, du) -> np.ndarray:
        return self.parameterization.regressor(q, dq, u, du) @ self.theta

    def mass(self, q):
        z = np.zeros(self.n)
        base = self._Y(q, z, z, z)
        return np.column_stack([self._Y(q, z, z, e) - base for e in np.eye(self.n)])

    def coriolis(self, q, dq):
        z = np.zeros(self.n)
        base = self._Y(q, dq, z, z)
        return np.column_stack([self._Y(q, dq, e, z) - base for e in np.eye(self.n)])

    def forces(self, q, dq, t):
        z = np.zeros(self.n)
        return self._Y(q, dq, z, z)


class RobotDynamics:
    """M, C, g of a Pinocchio robot, plus optional extra forces f(q, q̇, t) (friction, ...).

    F = g(q) + extra(q, q̇, t), with the paper's sign: M q̈ + C q̇ + F = τ + Aᵀλ.
    """

    def __init__(self, robot: Any, extra: Callable[..., np.ndarray] | None = None) -> None:
        self.robot = robot
        self.extra = extra

    def mass(self, q):
        return self.robot.mass_matrix(q)

    def coriolis(self, q, dq):
        return self.robot.coriolis_matrix(q, dq)

    def forces(self, q, dq, t):
        f = self.robot.gravity(q)
        if self.extra is not None:
            f = f + np.asarray(self.extra(q, dq, t), dtype=float)
        return f


@dataclass(frozen=True)
class BoundEstimate:
    """Sampled bounds for the gain design (see the module docstring).

    Attributes:
        k_bar: k̄ = sup(d2 + kf‖ΔAJ‖²) of (14).
        d3_bar: d̄3 = sup d3 of (15).
        d4_bar: sup d4 (km must be ≥ this).
        d1_sq: sup d1² = sup b1² (enters the disturbance d² of (18)).
        delta: sup‖ΔJ2‖ (the δ of (13)).
        b: the sampled suprema of b_m, b_c1, b_c2, b_f1, b_f2 and ‖ΔAJ‖.
        rho1, rho2: sup‖q̇1d‖, sup‖q̈1d‖ used.
        lam: λmax(Λm) used.
        samples: (q1, t) samples used; rejected: samples where ψ(q1, t) did not exist.
        safety: the factor applied.
    """

    k_bar: float
    d3_bar: float
    d4_bar: float
    d1_sq: float
    delta: float
    b: dict[str, float]
    rho1: float
    rho2: float
    lam: float
    samples: int
    rejected: int
    safety: float

    def __str__(self) -> str:
        bs = ", ".join(f"{k} = {v:.4g}" for k, v in self.b.items())
        return (
            f"k̄ = {self.k_bar:.4g}, d̄3 = {self.d3_bar:.4g}, sup d4 = {self.d4_bar:.4g}, "
            f"δ = {self.delta:.4g} (from {self.samples} samples, {self.rejected} rejected, "
            f"safety ×{self.safety:g}; {bs})"
        )


def _sup_norm(signal: Signal | None, which: str, t0: float, t1: float, n: int = 400) -> float:
    if signal is None:
        return 0.0
    ts = np.linspace(t0, t1, n)
    get = signal.first if which == "first" else signal.value if which == "value" else signal.second
    return float(max(np.linalg.norm(get(float(t))) for t in ts))


def _sample_points(lo, hi, t0, t1, n, rng):
    """(q1, t) samples: a Latin hypercube of the box, then (n − m ≤ 3) its vertices × 8 times.

    Suprema often sit on the boundary of the region (e.g. ‖ΔJ2‖ at the largest q1), where
    interior samples come close only slowly; the vertices cover the corners exactly.
    """
    from scipy.stats import qmc  # here: scipy.stats is a slow import, for the bound only

    n1 = len(lo)
    unit = qmc.LatinHypercube(n1 + 1, seed=rng).random(n)
    for u in unit:
        yield lo + u[:n1] * (hi - lo), t0 + float(u[n1]) * (t1 - t0)
    if n1 <= 3 and np.any(hi > lo):
        times = np.linspace(t0, t1, 8) if t1 > t0 else [t0]
        for corner in itertools.product(*zip(lo, hi, strict=True)):
            for t in times:
                yield np.array(corner, dtype=float), float(t)


def estimate_bounds(
    nominal: DynamicsModel,
    true: DynamicsModel,
    nominal_constraint: Any,
    true_constraint: Any,
    *,
    q1_low,
    q1_high,
    t_range: tuple[float, float] = (0.0, 0.0),
    Lambda_m: Any = 10.0,
    kf: float = 20.0,
    q1d: Signal | None = None,
    lambda_d: Signal | None = None,
    rho1: float | None = None,
    rho2: float | None = None,
    lambda_d_max: float | None = None,
    dq1_max: float | None = None,
    n_samples: int = 200,
    n_velocities: int = 6,
    seed: int = 0,
    safety: float = 1.0,
    jacobian_at: str = "nominal_manifold",
) -> BoundEstimate:
    """Estimate k̄, d̄3, sup d4, d1² and δ by sampling the true constrained system.

    Args:
        nominal, true: the controller's model (M*, C*, F*; e.g. :class:`RegressorDynamics`)
            and the plant's (M, C, F; e.g. :class:`RobotDynamics` with friction).
        nominal_constraint, true_constraint: φ* and φ (same joints and partition).
        q1_low, q1_high: the box of q1 (n − m) sampled.
        t_range: times sampled (matters for moving constraints and disturbances).
        Lambda_m, kf: the gains that enter the bounds.
        q1d, lambda_d: desired signals for ρ̄1 = sup‖q̇1d‖, ρ̄2 = sup‖q̈1d‖ and sup‖λd‖ over
            ``t_range``; or give ``rho1``, ``rho2``, ``lambda_d_max``.
        dq1_max: radius of the sampled q̇1 ball (default 2ρ̄1, at least 1 rad/s).
        n_samples: number of (q1, t) samples; n_velocities: velocity samples at each.
        seed: RNG seed.
        safety: factor ≥ 1 applied to the results.
        jacobian_at: where J*, J̇* are taken, as the law's option of that name:
            ``"nominal_manifold"`` (the paper's J*(q1) at q2 = ψ*(q1, t), default) or
            ``"measured"`` (J*(q) at the true state). A* is always at the true state.
    """
    if jacobian_at not in ("nominal_manifold", "measured"):
        raise ControlError(
            f"jacobian_at must be 'nominal_manifold' or 'measured', got {jacobian_at!r}"
        )
    nominal_constraint = getattr(nominal_constraint, "nominal", nominal_constraint)
    true_constraint = getattr(true_constraint, "true", true_constraint)
    part = true_constraint.partition
    n, m = true_constraint.n, true_constraint.m
    n1 = n - m
    if nominal_constraint.n != n or nominal_constraint.m != m:
        raise DimensionError("the nominal and true constraints must have the same n and m")
    if not np.array_equal(nominal_constraint.partition.q2, part.q2):
        raise ControlError("the nominal and true constraints must use the same partition")
    lo = np.asarray(q1_low, dtype=float).reshape(-1)
    hi = np.asarray(q1_high, dtype=float).reshape(-1)
    if lo.shape != (n1,) or hi.shape != (n1,) or np.any(hi < lo):
        raise DimensionError(f"q1_low ≤ q1_high must both have n − m = {n1} entries")
    if not safety >= 1.0:
        raise ControlError(f"safety must be ≥ 1, got {safety}")
    if isinstance(n_samples, bool) or int(n_samples) != n_samples or n_samples < 1:
        raise ControlError(
            f"the number of (q1, t) samples must be an integer ≥ 1, got {n_samples!r}"
        )
    t0, t1 = (float(t_range[0]), float(t_range[1]))
    Lm = np.asarray(Lambda_m, dtype=float)
    lam = float(Lm) if Lm.ndim == 0 else float(np.linalg.norm(np.atleast_2d(Lm), 2))
    r1 = _sup_norm(q1d, "first", t0, t1) if rho1 is None else float(rho1)
    r2 = _sup_norm(q1d, "second", t0, t1) if rho2 is None else float(rho2)
    ld = _sup_norm(lambda_d, "value", t0, t1) if lambda_d_max is None else float(lambda_d_max)
    vmax = max(2.0 * r1, 1.0) if dq1_max is None else float(dq1_max)
    rng = np.random.default_rng(seed)
    spec = lambda A: float(np.linalg.norm(A, 2)) if A.size else 0.0  # noqa: E731

    sup = dict.fromkeys(("b_m", "b_c1", "b_c2", "b_f1", "b_f2", "dAJ"), 0.0)
    best = {"d2": 0.0, "d3": 0.0, "d4": 0.0, "d1_sq": 0.0, "delta": 0.0, "k": 0.0}
    rejected = checked = 0
    for q1, t in _sample_points(lo, hi, t0, t1, int(n_samples), rng):
        checked += 1
        try:
            q = true_constraint.on_manifold(q1, t)
            st0 = true_constraint.state(q, None, t)
            q_n = (
                q
                if jacobian_at == "measured"
                else nominal_constraint.on_manifold(q1, t, q2_guess=q[part.q2])
            )
            nom0 = nominal_constraint.state(q_n, None, t)
            A_n = nominal_constraint.jacobian(q, t)
        except ConstraintError:
            rejected += 1
            continue
        J, v = st0.J, st0.v
        Jn, vn = nom0.J, nom0.v
        dJ = J - Jn
        dA = st0.values.A - A_n
        Mt, Mn = true.mass(q), nominal.mass(q)
        dM = Mt - Mn
        b_m = spec(J.T @ dM @ J + J.T @ Mn @ dJ)
        dAJ = spec(dA @ J)
        delta = spec(dJ[part.q2])
        JdA = spec(J.T @ dA.T)
        vels = [np.zeros(n1)]
        for _ in range(int(n_velocities)):
            d = rng.standard_normal(n1)
            vels.append(d / np.linalg.norm(d) * vmax * rng.uniform(0.05, 1.0))
        Gc = []
        Ff = []
        for dq1 in vels:
            dq = J @ dq1 + v
            st = true_constraint.state(q, dq, t)
            dq_n = dq if jacobian_at == "measured" else Jn @ dq1 + vn
            nom = nominal_constraint.state(q_n, dq_n, t)
            Ct, Cn = true.coriolis(q, dq), nominal.coriolis(q, dq)
            dC = Ct - Cn
            dJd = st.J_dot - nom.J_dot
            Gc.append(J.T @ (dM @ st.J_dot + dC @ J) + J.T @ (Mn @ dJd + Cn @ dJ))
            dF = true.forces(q, dq, t) - nominal.forces(q, dq, t)
            Ff.append(J.T @ (dF + Mt @ st.v_dot + Ct @ v))
        b_c1 = spec(Gc[0])
        b_c2 = max(
            (spec(G - Gc[0]) / np.linalg.norm(u) for G, u in zip(Gc[1:], vels[1:], strict=True)),
            default=0.0,
        )
        b_f1 = max(float(np.linalg.norm(f)) for f in Ff)
        b_f2 = 0.0
        b1 = b_m * r2 + b_c1 * r1 + b_c2 * r1**2 + b_f1 + b_f2 * r1 + JdA * ld
        b2 = b_m * lam + b_c2 * r1 + b_f2
        b3 = b_c2 * lam
        b4 = b_m * lam**2 + b_c1 * lam + 2 * b_c2 * r1 * lam + b_f2 * lam
        b5 = b_c2 * lam**2
        d2 = 0.25 + b2 + 0.5 * (b3 + b4 + b5)
        d3 = 0.5 * (b4 + b5)
        d4 = 0.5 * (b3 + b5)
        for key, val in (
            ("b_m", b_m),
            ("b_c1", b_c1),
            ("b_c2", b_c2),
            ("b_f1", b_f1),
            ("b_f2", b_f2),
            ("dAJ", dAJ),
        ):
            sup[key] = max(sup[key], val)
        for key, val in (
            ("d2", d2),
            ("d3", d3),
            ("d4", d4),
            ("d1_sq", b1**2),
            ("delta", delta),
            ("k", d2 + float(kf) * dAJ**2),
        ):
            best[key] = max(best[key], val)
    used = checked - rejected
    if used == 0:
        raise ControlError(
            f"estimate_bounds: ψ(q1, t) exists at none of the {checked} samples of the box "
            f"q1 ∈ [{lo.tolist()}, {hi.tolist()}]; choose a region on the constraint"
        )
    s = float(safety)
    return BoundEstimate(
        k_bar=s * best["k"],
        d3_bar=s * best["d3"],
        d4_bar=s * best["d4"],
        d1_sq=s * best["d1_sq"],
        delta=s * best["delta"],
        b=sup,
        rho1=r1,
        rho2=r2,
        lam=lam,
        samples=used,
        rejected=rejected,
        safety=s,
    )
