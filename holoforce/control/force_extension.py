"""Extensions of the force loop beyond the paper: integral action, composite and normal adaptation.

The paper's force loop is the filter (5), ė_f = λ̃ − (1 + γ²)Λf e_f, fed back as −A*ᵀ kf e_f in
(9). Along the normal the closed loop reads (21): λ̃ = −kf e_f + z, where z collects the
normal-direction model error (A2⁻ᵀ E2ᵀ of the parametric error −Y θ̃, of w and of the motion
terms). With a = (1 + γ²)Λf, λ̃ = (D + a)(D + a + kf)⁻¹ z: a *proportional* correction whose
static gain a/(a + kf) leaves most of a slowly varying z in λ̃ (Lemma 3 bounds λ̃; it does not
make it vanish). Three options remove that bias; ``force_extension = "none"`` is the paper's law.

**Integral** (:class:`ForceIntegral`): a state η ∈ Rᵐ (N) added to the commanded normal force,

    τ = Y θ̂ − A*ᵀ (λd + kf e_f + η) + E1 (K s + v_a),    η̇ = Proj_η(η, ki_f λ̃),

with the anti-windup Proj_η the Pomet–Praly projection (11) on η with bound L
(``integral_limit``) and ε = L/10: |η_i(t)| < 1.1 L whatever λ̃ does, and η̇ is Lipschitz
(a smooth clamp / conditional integration; Åström & Hägglund's anti-windup by integrator
clamping). Along the normal, with z held constant: λ̃ = z − kf e_f − η, so

    d/dt [e_f; η] = [[−(a + kf), −1], [−ki_f kf, −ki_f]] [e_f; η] + [1; ki_f] z,

whose characteristic polynomial s² + (a + kf + ki_f) s + a ki_f has both roots in the open left
half-plane for every ki_f > 0, and whose static gain from z to λ̃ is 0.

* Proven: (a) |η_i| < 1.1 L (property (a) of the projection, for any λ̃); (b) the motion
  channel keeps Lemma 1: η enters (20) only through −Jᵀ ΔAᵀ η, a bounded disturbance
  (‖ΔA J‖ · 1.1 L) that adds to b1 and so to d1 of (8); (c) for a constant z the force loop
  above is exponentially stable and λ̃ → 0 (a static offset of the normal-direction model
  error is rejected exactly), with slow pole ≈ ki_f a/(a + kf) for small ki_f.
* Only measured: rejection of a *time-varying* z (z changes with the arm's configuration;
  λ̃ ≈ ż/(ki_f a/(a + kf)) at low frequency), the transient, and the effect of measured-force
  noise (ki_f integrates it).

**Composite** (:class:`CompositeAdaptation`): the update (10) is also driven by the measured
normal-direction prediction error z = λ̃ + kf e_f, through the normal regressor
Y_n = A2*⁻ᵀ E2ᵀ Y (m×r, the E2 rows of (21)), normalised (Slotine & Li's composite adaptation):

    θ̂̇ = Proj(θ̂, ρ + ρ_c),   ρ = Γ Yᵀ J* s  (10),   ρ_c = −kc Γ Y_nᵀ z / (1 + ‖Y_n‖²),

and the projection (11) stays in force. By (21), z = −Y_n θ̃ + r, where r holds the motion terms
A2⁻ᵀE2ᵀ(M̄E1ṡ + C̄E1 s), kf ΔAᵀe_f, the non-parametric w and the A2/A2* mismatch.

* Proven: (a) |θ̂_i| < M_i + ε (property (a) of (11) holds for any ρ); (b) property (c) with
  ρ + ρ_c adds to V̇ (17) the term kc θ̃ᵀY_nᵀz/N (N = 1 + ‖Y_n‖²) =
  −kc ‖Y_n θ̃‖²/N + kc (Y_n θ̃)ᵀ r/N ≤ −(kc/2)‖Y_n θ̃‖²/N + (kc/2)‖r‖²: a new negative term in
  the normal-direction estimation error, plus (kc/2)‖r‖². Once the motion has converged
  (s, ṡ, e_m → 0) r is the non-parametric normal error, and Y_n θ̃ is driven to its size, so
  λ̃ → −kf e_f + r: the *parametric* part of the normal model error is learned.
* Not proven: r contains s, ṡ and e_f, so closing the loop needs kc small against the margins
  β1…β3 of (19); that bound is not computed here. Only measured: the convergence rate, the
  final λ̃ and stability over the swept uncertainty set (rfc/0015-force-extensions.md).

* Where the argument breaks (rfc/0015): r contains M̄E1ṡ, and by (20) ṡ contains
  M_r⁻¹JᵀYθ̃, K s and v_a (whose gains grow with ‖Y2‖² and ‖e_m‖²). So (kc/2)‖r‖²/N adds to V̇
  positive terms in ‖s‖² with state-dependent gains that (19)'s −β1‖s‖² must dominate: a bound
  kc < β1/(…) exists only on a bounded set of states, and on the Panda plane (19) has no
  computed β1 to spend. The measured cost is in motion: the learning moves θ̂ along Y_nᵀ, in
  directions that J*ᵀY (the motion rows) also see.

**Normal adaptive** (:class:`NormalAdaptation`): the composite's learning, but in an estimate
θ̂_n of its own that only the normal rows use. The feedforward of the normal rows is Y_n θ̂_n
instead of Y_n θ̂; the motion rows keep Y θ̂ of (10):

    τ = Y θ̂ − A*ᵀ (λd + kf e_f + η) + E1 (K s + v_a),   η = −Y_n (θ̂_n − θ̂),
    θ̂̇_n = Proj(θ̂_n, −kc Γ Y_nᵀ z_n / (1 + ‖Y_n‖²)),   z_n = λ̃ + kf e_f,   θ̂_n(t0) = θ̂(t0),

with x_c = [θ̂; e_f; θ̂_n]. The added torque −A*ᵀη = Π Y(θ̂_n − θ̂), Π = A*ᵀA2*⁻ᵀE2ᵀ, is the
model's torque change projected onto the normal: J*ᵀΠ = 0 where J* and A* are taken at one
point, so the motion rows J*ᵀτ are those of the paper's law (the tangent error cannot see what
θ̂_n learns); in the plant's (20) it appears as −JᵀΔAᵀη (JᵀA*ᵀ = −JᵀΔAᵀ). By (21) with this
torque, z_n = −Y_n θ̃_n + r (θ̃_n = θ − θ̂_n, r as above): a static linear error model in θ̃_n
alone.

* Proven: (a) |θ̂_i|, |θ̂_n,i| < M_i + ε (property (a) of (11)); (b) with V_n = ½θ̃_nᵀ(kcΓ)⁻¹θ̃_n
  and property (c), V̇_n ≤ −‖Y_nθ̃_n‖²/N + (Y_nθ̃_n)ᵀr/N ≤ −½‖Y_nθ̃_n‖²/N + ½‖r‖²/N, so
  ∫‖Y_nθ̃_n‖²/N dt ≤ θ̃_n(t0)ᵀ(kcΓ)⁻¹θ̃_n(t0) + ∫‖r‖²/N dt for every kc > 0, whatever the
  motion does (a normalised-gradient estimator, independent of V); (c) with A* = A the
  motion channel (20) and V of Lemma 1 are the paper's exactly: (17)–(19) and the L2
  criterion (24) hold as proven, the new λ̃ entering d as in the paper. So the closed loop is a
  cascade, stable for every kc > 0: the Lyapunov argument sets no bound on kc. With ΔA ≠ 0
  (20) gets −JᵀΔAᵀη, ‖η‖ ≤ ‖Y_n‖·‖θ̂_n − θ̂‖ ≤ 2‖Y_n‖·‖M + ε‖ whatever kc; by Young
  (≤ ‖ΔAJ‖²‖s‖² + ¼‖η‖²) a further ‖ΔAJ‖² in (14) and ¼ sup‖η‖² in d1², bounded wherever
  Y_n is (bounded references and errors), as for the integral's η; (d) the force loop is the
  paper's, fed by z_n: λ̃ = (D + a)(D + a + kf)⁻¹z_n, a filter of gain ≤ 1 at every frequency,
  so ‖λ̃‖_L2 ≤ ‖z_n‖_L2 + a transient.
* Only measured: whether Y_nθ̃_n becomes small pointwise (not only in L2; this needs r small
  and the arm's motion to excite Y_n), the size of r (friction, motion terms, constraint
  error), and the discrete-time limit: explicit RK4 with step h needs the estimator's rate,
  at most kc λmax(Γ), below ≈ 2.78/h.

The classes are used by :class:`~holoforce.control.law.RobustAdaptiveController` when its
``LawOptions.force_extension`` says so; with ``"none"`` (default) the law is the paper's.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import GainError
from .operator import GainOperator
from .projection import Projection

#: The force-loop variants of ``controller.force_extension``: the paper's law, or one extension.
FORCE_EXTENSIONS = ("none", "integral", "composite", "normal_adaptive")

#: ε of the integral's anti-windup projection, as a fraction of ``integral_limit``.
INTEGRAL_EPSILON = 0.1


class ForceIntegral:
    """η̇ = Proj_η(η, ki_f λ̃): integral force action with the projection as anti-windup.

    Args:
        ki_f: integral gain ki_f > 0 (1/s: η is a force, λ̃ a force).
        limit: L > 0, the bound of the anti-windup (|η_i| < (1 + :data:`INTEGRAL_EPSILON`) L).
        m: the number of constraints (size of η).

    See the module docstring for what is proven and what is only measured.
    """

    def __init__(self, ki_f: float, limit: float, m: int) -> None:
        if not (np.isfinite(ki_f) and ki_f > 0):
            raise GainError(f"gain ki_f (integral force gain) must be finite and > 0, got {ki_f}")
        if not (np.isfinite(limit) and limit > 0):
            raise GainError(f"gain integral_limit must be finite and > 0, got {limit}")
        self.ki_f = float(ki_f)
        self.limit = float(limit)
        self.m = int(m)
        self._clamp = Projection(
            "pomet_praly", np.full(self.m, self.limit), INTEGRAL_EPSILON * self.limit
        )

    def initial_state(self) -> np.ndarray:
        """η(t0) = 0."""
        return np.zeros(self.m)

    def rate(self, eta: np.ndarray, lam_tilde: np.ndarray) -> np.ndarray:
        """η̇ = Proj_η(η, ki_f λ̃) (the projection (11) with M = L, ε = L/10)."""
        return self._clamp(eta, self.ki_f * lam_tilde)

    @property
    def clamp(self) -> Projection:
        """Proj_η: the projection (11) with M_i = L, ε = :data:`INTEGRAL_EPSILON` L."""
        return self._clamp

    @property
    def bound(self) -> float:
        """The guaranteed bound on |η_i|: L (1 + ε/L)."""
        return float(self._clamp.bound[0])

    def __repr__(self) -> str:
        return f"ForceIntegral(ki_f={self.ki_f:g}, limit={self.limit:g}, m={self.m})"


def normal_regressor(Y: np.ndarray, A: np.ndarray, q2_index: np.ndarray) -> np.ndarray:
    """Y_n = A2*⁻ᵀ E2ᵀ Y (m×r): the regressor of the normal-direction row (21).

    Args:
        Y: the law's regressor Y(q, q̇, u, u̇) (n×r).
        A: the nominal constraint Jacobian A* (m×n).
        q2_index: the dependent joints q2 (m indices), so that A2* = A* E2 and E2ᵀY = Y[q2].
    """
    return normal_rows_regressor(Y[q2_index], A, q2_index)


def normal_rows_regressor(rows: np.ndarray, A: np.ndarray, q2_index: np.ndarray) -> np.ndarray:
    """:func:`normal_regressor` of the rows E2ᵀY (m×r) alone (the law's recursive products)."""
    return np.linalg.solve(A[:, q2_index].T, rows)


class CompositeAdaptation:
    """ρ_c = −kc Γ Y_nᵀ z / (1 + ‖Y_n‖²): the force-driven part of the composite update.

    Args:
        kc: composite gain kc > 0 (dimensionless: it weighs the normal prediction error z
            against Yᵀ J* s in the update).
        Gamma: the adaptation gain Γ (r×r) of (10), or its :class:`GainOperator`.

    z = λ̃ + kf e_f is the measured normal-direction prediction error of (21). The update stays
    inside the projection (11): the law applies Proj(θ̂, ρ + ρ_c). See the module docstring for
    what is proven and what is only measured.
    """

    def __init__(self, kc: float, Gamma: np.ndarray | GainOperator) -> None:
        if not (np.isfinite(kc) and kc > 0):
            raise GainError(f"gain kc (composite adaptation gain) must be finite and > 0, got {kc}")
        self.kc = float(kc)
        self._Gamma = Gamma if isinstance(Gamma, GainOperator) else GainOperator(Gamma)

    @property
    def Gamma(self) -> GainOperator:
        """Γ of (10), as the update's GainOperator."""
        return self._Gamma

    def rate(self, Y_n: np.ndarray, z: np.ndarray) -> np.ndarray:
        """ρ_c = −kc Γ Y_nᵀ z / (1 + ‖Y_n‖²_F) (r,)."""
        norm = 1.0 + float(np.sum(Y_n * Y_n))
        return self._Gamma(Y_n.T.dot(z)) * (-self.kc / norm)

    def __repr__(self) -> str:
        return f"CompositeAdaptation(kc={self.kc:g})"


class NormalAdaptation:
    """θ̂̇_n = Proj(θ̂_n, −kc Γ Y_nᵀ z_n / (1 + ‖Y_n‖²)) and η = −Y_n (θ̂_n − θ̂).

    Args:
        kc: the estimator's gain kc > 0 (its rate is at most kc λmax(Γ)).
        Gamma: the adaptation gain Γ (r×r) of (10), or its :class:`GainOperator`.
        projection: the projection (11) of the law (the same bounds M, ε bound θ̂_n).

    θ̂_n is an estimate of θ that only the normal rows of the torque use, through the commanded
    normal force η; z_n = λ̃ + kf e_f is its prediction error (z_n = −Y_n θ̃_n + r). See the
    module docstring for what is proven and what is only measured.
    """

    def __init__(self, kc: float, Gamma: np.ndarray | GainOperator, projection: Projection) -> None:
        self._gradient = CompositeAdaptation(kc, Gamma)  # the same normalised gradient
        self.kc = self._gradient.kc
        self.projection = projection

    def force(self, Y_n: np.ndarray, theta_n: np.ndarray, theta_hat: np.ndarray) -> np.ndarray:
        """η = −Y_n (θ̂_n − θ̂) (m,): the normal force that makes the normal rows Y_n θ̂_n."""
        return Y_n.dot(theta_hat - theta_n)

    def rate(self, theta_n: np.ndarray, Y_n: np.ndarray, z_n: np.ndarray) -> np.ndarray:
        """θ̂̇_n = Proj(θ̂_n, −kc Γ Y_nᵀ z_n / (1 + ‖Y_n‖²_F)) (r,)."""
        return self.projection(theta_n, self._gradient.rate(Y_n, z_n))

    def __repr__(self) -> str:
        return f"NormalAdaptation(kc={self.kc:g})"
