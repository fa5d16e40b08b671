"""The L2 performance criterion (6)/(24) of Chiu, Lian & Wu (2004) along a logged run.

Lemma 2 (docs/theory.md#eq-22) promises, for gains that satisfy the LMI (22),

    γ² ∫_{t0}^{T} eᵀQe dt ≤ V(t0) + ∫_{t0}^{T} ( (1/kθ)‖θ̃‖² + ‖d‖² ) dt   for all T,    (24)
    e = [sᵀ e_mᵀ e_fᵀ γe_fᵀ]ᵀ,   d² = d1² + ‖λ̃‖² / (4 ρ4 γ²),                          (18)
    V = ½ sᵀM_r s + e_mᵀPm e_m + ½ e_fᵀe_f + ½ θ̃ᵀΓ⁻¹θ̃,   M_r = JᵀMJ (true M, true J),

with θ̃ = θ − θ̂. Everything in (24) is measurable in simulation except d1: d1² = b1² bounds
the disturbance part of sᵀE1ᵀw (8) through a-priori bounds b_m, b_c, b_f of Property 5 that the
paper does not print. So this module computes (on the log's time grid, trapezoidal rule):

* ``lhs(T) = γ² ∫ eᵀQe`` and the measurable right-hand side
  ``rhs(T) = V(t0) + ∫ (1/kθ)‖θ̃‖² + ∫ ‖λ̃‖²/(4ρ4γ²)`` **with d1 = 0** (or a given constant
  d1). With d1 = 0 the right-hand side is the smallest the paper allows, so
  ``min_T (rhs − lhs) ≥ 0`` shows that (24) holds along the run for *any* d1 ≥ 0;
* the integrated dissipation inequality (23), which keeps V(T):
  ``V(T) − V(t0) + lhs(T) − ∫(1/kθ)‖θ̃‖² − ∫‖λ̃‖²/(4ρ4γ²) ≤ ∫ d1²``. Its left side, where
  positive, is the disturbance energy ∫d1² the run needed;
* pointwise, r(t) = V̇ + γ²eᵀQe − (1/kθ)‖θ̃‖² − ‖λ̃‖²/(4ρ4γ²) (V̇ by finite differences of
  V): (23) needs d1(t)² ≥ r(t). ``d1_needed = sqrt(max(0, max r))`` is the smallest constant
  d1 for which (23) holds at every logged time.

θ, the true parameter vector, is a modelling choice when the nominal model is not the plant's
structure (the paper's κ = 4/5): :func:`true_parameters` gives the *printed* θ (Y θ = κ-model
of the true arm; the rest is the unstructured ΔM = ¼M* inside w, as in the paper's proof) or
the *ideal* θ (Y θ = the true arm itself; (5/4)θ for the inertial part).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..constraints.state import velocity_map
from ..exceptions import DimensionError, GainError, LogError, NonFiniteError, ParameterizationError
from .rebuild import simulation_of

#: Conventions for the true θ of :func:`true_parameters`.
THETA_CONVENTIONS = ("printed", "ideal")


def _cumtrapz(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    """∫_{t0}^{t_k} y dt for every k (trapezoidal; 0 at t0)."""
    out = np.zeros_like(t, dtype=float)
    if len(t) > 1:
        out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))
    return out


def _rows(x, n: int, name: str, width: int | None = None) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 1:
        arr = arr.reshape(n, -1) if arr.size else arr.reshape(n, 0)
    if arr.ndim != 2 or arr.shape[0] != n or (width is not None and arr.shape[1] != width):
        expected = f"({n}, {width})" if width is not None else f"({n}, k)"
        raise DimensionError(f"criterion input {name!r} has shape {arr.shape}, expected {expected}")
    if not np.isfinite(arr).all():
        raise NonFiniteError(f"criterion input {name!r} contains NaN or infinity")
    return arr


def criterion_error(s, e_m, e_f, gamma: float) -> np.ndarray:
    """e = [s, e_m, e_f, γ e_f] per time (N × (2(n−m) + 2m)), the error of criterion (6)."""
    s, e_m, e_f = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (s, e_m, e_f))
    return np.hstack([s, e_m, e_f, gamma * e_f])


@dataclass(frozen=True)
class L2Criterion:
    """Both sides of (24) along a run, as cumulative integrals on the log's grid.

    Attributes:
        t: times (N,).
        lhs: γ² ∫ eᵀQe (N,).
        V: V(t) of Lemma 1 (N,).
        theta_term: ∫ (1/kθ)‖θ̃‖² (N,).
        force_term: ∫ ‖λ̃‖² / (4ρ4γ²) (N,).
        d1_term: ∫ d1² for the constant d1 given (N,; zero by default).
        residual: r(t) = V̇ + γ²eᵀQe − (1/kθ)‖θ̃‖² − ‖λ̃‖²/(4ρ4γ²) (N,).
        gamma, k_theta, rho4, d1: the constants used.
    """

    t: np.ndarray
    lhs: np.ndarray
    V: np.ndarray
    theta_term: np.ndarray
    force_term: np.ndarray
    d1_term: np.ndarray
    residual: np.ndarray
    gamma: float
    k_theta: float
    rho4: float
    d1: float

    @property
    def rhs(self) -> np.ndarray:
        """V(t0) + ∫((1/kθ)‖θ̃‖² + ‖d‖²) (N,)."""
        return self.V[0] + self.theta_term + self.force_term + self.d1_term

    @property
    def margin(self) -> np.ndarray:
        """rhs − lhs of (24) (N,)."""
        return self.rhs - self.lhs

    @property
    def min_margin(self) -> float:
        """min over T of rhs(T) − lhs(T): (24) holds along the run iff it is ≥ 0."""
        return float(np.min(self.margin))

    @property
    def holds(self) -> bool:
        return self.min_margin >= 0.0

    @property
    def dissipation(self) -> np.ndarray:
        """V(T) − V(t0) + lhs − ∫(1/kθ)‖θ̃‖² − ∫‖λ̃‖²/(4ρ4γ²): what ∫d1² must cover by (23).

        ``summary()["dissipation_max"]`` is its largest value over T > t0 (at t0 it is 0).
        """
        return self.V - self.V[0] + self.lhs - self.theta_term - self.force_term

    @property
    def d1_needed(self) -> float:
        """The smallest constant d1 with which (23) holds at every logged time."""
        return float(math.sqrt(max(0.0, float(np.max(self.residual)))))

    def summary(self) -> dict[str, Any]:
        """The final values and the margins (JSON-able)."""
        T = float(self.t[-1] - self.t[0])
        return {
            "gamma": self.gamma,
            "k_theta": self.k_theta,
            "rho4": self.rho4,
            "d1": self.d1,
            "duration": T,
            "lhs": float(self.lhs[-1]),
            "V0": float(self.V[0]),
            "V_final": float(self.V[-1]),
            "theta_term": float(self.theta_term[-1]),
            "force_term": float(self.force_term[-1]),
            "d1_term": float(self.d1_term[-1]),
            "rhs": float(self.rhs[-1]),
            "margin": float(self.margin[-1]),
            "min_margin": self.min_margin,
            "ratio": float(self.lhs[-1] / self.rhs[-1]) if self.rhs[-1] > 0 else math.inf,
            "holds": self.holds,
            "dissipation_final": float(self.dissipation[-1]),
            "dissipation_max": float(np.max(self.dissipation[1:])),
            "d1_needed": self.d1_needed,
            "fraction_d1_needed": float(np.mean(self.residual > 0.0)),
        }


def l2_criterion(
    t,
    s,
    e_m,
    e_f,
    theta_hat,
    theta,
    lam_tilde,
    M_r,
    *,
    Pm,
    Gamma,
    gamma: float,
    k_theta: float,
    rho4: float,
    Q=None,
    d1: float = 0.0,
) -> L2Criterion:
    """Both sides of the L2 criterion (24) along sampled signals.

    Args:
        t: times (N,), strictly increasing.
        s, e_m: (N, n−m); e_f, lam_tilde: (N, m); theta_hat: (N, r); theta: the true θ (r,).
        M_r: the true reduced inertia JᵀMJ at each time (N, n−m, n−m) (or (N,) for n−m = 1).
        Pm, Gamma: Pm ((n−m)×(n−m)) and Γ (r×r) of V.
        gamma, k_theta, rho4: γ, kθ and ρ4 of (6) and (18).
        Q: Q of (6) (size 2(n−m)+2m; default the identity, the paper's Q = I4).
        d1: a constant bound d1 (default 0: the strictest check).

    Raises:
        DimensionError: inconsistent sizes. NonFiniteError: NaN or infinity in the data.
        LogError: fewer than 2 or non-increasing times. GainError: γ, kθ, ρ4 ≤ 0 or d1 < 0.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    N = len(t)
    if N < 2 or not np.isfinite(t).all() or np.any(np.diff(t) <= 0):
        raise LogError("the criterion needs at least 2 strictly increasing, finite times")
    s = _rows(s, N, "s")
    n1 = s.shape[1]
    e_m = _rows(e_m, N, "e_m", n1)
    e_f = _rows(e_f, N, "e_f")
    m = e_f.shape[1]
    lam_tilde = _rows(lam_tilde, N, "lam_tilde", m)
    theta_hat = _rows(theta_hat, N, "theta_hat")
    r = theta_hat.shape[1]
    theta = np.asarray(theta, dtype=float).reshape(-1)
    if theta.shape != (r,):
        raise DimensionError(f"theta has {theta.size} entries, theta_hat has {r} columns")
    M_r = np.asarray(M_r, dtype=float).reshape(N, n1, n1)
    Pm = np.asarray(Pm, dtype=float).reshape(n1, n1)
    Gamma = np.asarray(Gamma, dtype=float).reshape(r, r)
    for name, value in (("gamma", gamma), ("k_theta", k_theta), ("rho4", rho4)):
        if not (math.isfinite(value) and value > 0):
            raise GainError(f"criterion constant {name} must be finite and > 0, got {value}")
    if not (math.isfinite(d1) and d1 >= 0):
        raise GainError(f"d1 must be finite and >= 0, got {d1}")
    size = 2 * n1 + 2 * m
    Q = np.eye(size) if Q is None else np.asarray(Q, dtype=float)
    if Q.ndim == 0:
        Q = float(Q) * np.eye(size)
    if Q.shape != (size, size):
        raise DimensionError(f"Q must be {size}×{size} for e = [s, e_m, e_f, γe_f], got {Q.shape}")

    e = criterion_error(s, e_m, e_f, gamma)
    eQe = np.einsum("ni,ij,nj->n", e, Q, e)
    th = theta[None, :] - theta_hat  # θ̃ = θ − θ̂
    Ginv_th = np.linalg.solve(Gamma, th.T).T
    V = (
        0.5 * np.einsum("ni,nij,nj->n", s, M_r, s)
        + np.einsum("ni,ij,nj->n", e_m, Pm, e_m)
        + 0.5 * np.sum(e_f * e_f, axis=1)
        + 0.5 * np.sum(th * Ginv_th, axis=1)
    )
    theta_rate = np.sum(th * th, axis=1) / k_theta
    force_rate = np.sum(lam_tilde * lam_tilde, axis=1) / (4.0 * rho4 * gamma**2)
    lhs_rate = gamma**2 * eQe
    V_dot = np.gradient(V, t)
    residual = V_dot + lhs_rate - theta_rate - force_rate
    return L2Criterion(
        t=t,
        lhs=_cumtrapz(lhs_rate, t),
        V=V,
        theta_term=_cumtrapz(theta_rate, t),
        force_term=_cumtrapz(force_rate, t),
        d1_term=d1 * d1 * (t - t[0]),
        residual=residual,
        gamma=float(gamma),
        k_theta=float(k_theta),
        rho4=float(rho4),
        d1=float(d1),
    )


# --- from a run ---------------------------------------------------------------------------------


def reduced_inertia_along(log, plant) -> np.ndarray:
    """M_r(t) = JᵀMJ with the true plant's M(q) and the true constraint's J at (q(t), t).

    Only what M_r needs, at each logged sample: the constraint's A (its ``residual``, one
    kinematics pass) and J of eq. (2) from it (:func:`~holoforce.constraints.state.
    velocity_map`, the J of ``Constraint.state``), and M(q); then JᵀMJ for every sample at once.

    Raises:
        SingularPartitionError: A2 is ill-conditioned at a logged sample (as ``state`` would).
    """
    c = plant.constraint
    q = np.asarray(log.q, dtype=float)
    times = np.asarray(log.t, dtype=float).reshape(-1)
    if q.ndim != 2 or q.shape != (len(times), c.n) or not np.isfinite(q).all():
        raise LogError(f"log q has shape {q.shape} or non-finite values; expected "
                       f"({len(times)}, {c.n}) finite, for the constraint {c.name!r}")  # fmt: skip
    J = np.empty((len(times), c.n, c.n - c.m))
    M = np.empty((len(times), c.n, c.n))
    for k, t in enumerate(times.tolist()):
        qk = q[k]
        _, A, phi_t = c.residual(qk, t)
        J[k] = velocity_map(c, A, phi_t, qk).J
        M[k] = plant.mass_matrix(qk)
    return np.einsum("nji,njk,nkl->nil", J, M, J)


def true_parameters(
    parameterization,
    true_robot,
    friction=None,
    convention: str = "printed",
    samples: int = 64,
    seed: int = 0,
) -> tuple[np.ndarray, float]:
    """The true θ of a parameterisation on the plant's robot, by least squares at random states.

    ``"printed"``: Y θ = κ (M u̇ + C u + g)_true + F_v q̇ + F_c sign q̇ (the paper's M* = κ M(θ):
    the unstructured (1 − κ) part stays in w, as in its proof). ``"ideal"``: Y θ = (M u̇ + C u +
    g)_true + friction, the θ̂ that would cancel the true arm. κ is the parameterisation's
    ``kappa`` (1 for the standard ones). Friction: the plant's viscous and Coulomb joint
    friction (``friction.viscous``, ``friction.coulomb``; Stribeck is non-parametric).

    Returns:
        (θ, relative residual of the fit): a residual near round-off means the parameterisation
        represents the true structure exactly.
    """
    if convention not in THETA_CONVENTIONS:
        raise ParameterizationError(
            f"convention must be one of {list(THETA_CONVENTIONS)}, got {convention!r}"
        )
    kappa = float(getattr(parameterization, "kappa", 1.0)) if convention == "printed" else 1.0
    n = true_robot.nv
    viscous = np.zeros(n) if friction is None else np.asarray(friction.viscous, dtype=float)
    coulomb = np.zeros(n) if friction is None else np.asarray(friction.coulomb, dtype=float)
    rng = np.random.default_rng(seed)
    rows, target = [], []
    for _ in range(samples):
        q = true_robot.random_configuration(rng)
        dq, u, du = (rng.uniform(-2.0, 2.0, size=n) for _ in range(3))
        Y = parameterization.regressor(q, dq, u, du)
        M = true_robot.mass_matrix(q)
        C = true_robot.coriolis_matrix(q, dq)
        g = true_robot.gravity(q)
        rows.append(Y)
        target.append(kappa * (M @ du + C @ u + g) + viscous * dq + coulomb * np.sign(dq))
    Ymat, b = np.vstack(rows), np.concatenate(target)
    theta, *_ = np.linalg.lstsq(Ymat, b, rcond=None)
    resid = float(np.linalg.norm(Ymat @ theta - b) / max(np.linalg.norm(b), 1e-300))
    return theta, resid


def l2_criterion_of_run(
    log,
    simulation=None,
    theta=None,
    convention: str = "printed",
    d1: float = 0.0,
    M_r=None,
    gamma: float | None = None,
) -> L2Criterion:
    """The criterion (24) of a logged run of the paper's law.

    Args:
        log: a :class:`~holoforce.simulation.Log` with ``s``, ``e_m``, ``e_f``, ``theta_hat``.
        simulation: the :class:`~holoforce.simulation.Simulation` the log came from (default:
            rebuilt from ``log.meta["scenario"]``): gives the true plant (M_r), the gains and
            the parameterisation.
        theta: the true θ (default :func:`true_parameters` with ``convention``).
        convention: ``"printed"`` or ``"ideal"`` (see :func:`true_parameters`).
        d1: a constant bound d1 (default 0).
        M_r: the true reduced inertia along the log (default :func:`reduced_inertia_along`).
        gamma: evaluate the criterion for this γ instead of the designed one (the run itself
            used the designed γ in its filter (5)).

    Raises:
        LogError: the run is not of the paper's law (or a baseline derived from it: θ̂ and
            e_f logged), or the log has no scenario to rebuild it from.
    """
    from ..control import RobustAdaptiveController

    if simulation is None:
        simulation = simulation_of(log)
    theta_hat = np.asarray(log.theta_hat, dtype=float)
    e_f = np.asarray(log.e_f, dtype=float)
    if not isinstance(simulation.controller, RobustAdaptiveController) or not (
        theta_hat.shape[1] and e_f.shape[1]
    ):
        raise LogError(
            "the L2 criterion needs a log of the paper's law (θ̂ and e_f of (10), (5)); got "
            f"controller {type(simulation.controller).__name__}"
        )
    g = simulation.controller.gains
    if theta is None:
        theta, _ = true_parameters(
            simulation.parameterization,
            simulation.plant.robot,
            simulation.plant.friction,
            convention=convention,
        )
    return l2_criterion(
        log.t,
        log.s,
        log.e_m,
        e_f,
        theta_hat,
        theta,
        np.asarray(log.lam_d) - np.asarray(log.lam),
        reduced_inertia_along(log, simulation.plant) if M_r is None else M_r,
        Pm=g.Pm,
        Gamma=g.Gamma,
        gamma=g.gamma if gamma is None else gamma,
        k_theta=g.k_theta,
        rho4=g.rho4,
        Q=g.Q,
        d1=d1,
    )


def largest_gamma_of_run(
    log,
    simulation=None,
    theta=None,
    d1: float = 0.0,
    upper: float = 1e3,
    rtol: float = 1e-4,
) -> float:
    """The largest γ for which the logged run satisfies (24) for every T (bisection).

    The run is fixed (its filter used the designed γ); only the criterion's γ varies. A larger
    γ weighs γ²∫eᵀQe more and ∫‖λ̃‖²/(4ρ4γ²) less, so the margin falls with γ. Returns
    ``upper`` if the criterion still holds there, 0 if it fails for every γ tried.
    """
    if simulation is None:
        simulation = simulation_of(log)
    M_r = reduced_inertia_along(log, simulation.plant)
    if theta is None:
        theta, _ = true_parameters(
            simulation.parameterization, simulation.plant.robot, simulation.plant.friction
        )

    def holds(gamma: float) -> bool:
        return l2_criterion_of_run(log, simulation, theta, d1=d1, M_r=M_r, gamma=gamma).holds

    if holds(upper):
        return float(upper)
    lo, hi = 0.0, float(upper)
    while hi - lo > rtol * max(hi, 1e-12):
        mid = 0.5 * (lo + hi)
        if mid > 0 and holds(mid):
            lo = mid
        else:
            hi = mid
    return lo
