"""The true constrained plant: M(q)q̈ + C(q, q̇)q̇ + F(q, q̇, t) = τ + Aᵀλ (docs/theory.md#eq-3).

The plant is what the controller does not know: the true robot (a perturbed copy of the
nominal URDF, with optional unstructured scalings), the true constraint φ(q, t) = 0, and
F = g + joint friction + friction on the surface + disturbance.

Constrained dynamics (index-1 form with Baumgarte stabilisation, docs/example.md#integration):

    [ M  −Aᵀ ] [ q̈ ]   [ τ − C q̇ − F                         ]
    [ A    0 ] [ λ ] = [ −drift − 2α φ̇ − β² φ                   ],   φ̇ = A q̇ + ∂φ/∂t,

solved by the Schur complement (M⁻¹[b, Aᵀ] in one solve, then the m×m system
A M⁻¹ Aᵀ λ = γ − A M⁻¹ b). On the manifold (φ = φ̇ = 0) this is exact: φ̈ = 0. λ is returned
in the paper's sign convention: it multiplies +Aᵀ with A = ∂φ/∂q. The same solve is also
available through Pinocchio's constrained ``forwardDynamics`` (``solver="pinocchio"``),
whose multiplier has the same sign (Pinocchio solves M q̈ = τ − b + Jᵀλ, J q̈ = −γ).

After a step, :meth:`TruePlant.project` moves (q, q̇) back onto the manifold: the nearest q
on φ(·, t) = 0 (least-norm Gauss–Newton in all joints) and q̇ ← q̇ − A⁺(A q̇ + ∂φ/∂t).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np
import pinocchio as pin
import scipy.linalg.lapack

from ..constraints import Constraint
from ..exceptions import ConstraintError, ProjectionError, SimulationError
from ..robot import Configuration, Kinematics, Robot
from ..scenario.fields import check_values
from ..scenario.plant import UnstructuredSpec
from ..scenario.simulation import SimulationSpec, Solver
from .disturbance import Disturbance
from .friction import JointFriction, TangentialFriction
from .stiction import RELEASE, solve_sticking

_dposv = scipy.linalg.lapack.dposv

#: The Baumgarte gains when a plant is built without a scenario: ``[simulation]``'s defaults.
BAUMGARTE_ALPHA = SimulationSpec.baumgarte_alpha
BAUMGARTE_BETA = SimulationSpec.baumgarte_beta


#: Residual up to which :meth:`TruePlant.project` takes exactly one Gauss–Newton step.
ONE_STEP = 1e-10


def _solve_spd(S: np.ndarray, r: np.ndarray) -> np.ndarray:
    """S⁻¹ r for a small symmetric positive definite S (m×m).

    A division for m = 1 and Cramer's rule for m = 2 (``np.linalg.solve`` costs more than
    the rest of a plant step on systems this small); LAPACK ``dposv`` beyond.
    """
    m = S.shape[0]
    if m == 1:
        return r / S[0, 0]
    if m == 2:
        (a, b), (c, d) = S.tolist()
        r0, r1 = r.tolist()
        det = a * d - b * c
        if det != 0.0:
            return np.array([(d * r0 - b * r1) / det, (a * r1 - c * r0) / det])
    _, x, info = _dposv(S, r)
    if info != 0:
        return np.linalg.solve(S, r)  # not SPD: LinAlgError if singular
    return x


def _max_abs(x: np.ndarray) -> float:
    """max |x_i| of a small vector (NaN if an entry is NaN)."""
    values = x.tolist()
    if math.isfinite(sum(values)):
        return max(map(abs, values))
    return float(np.max(np.abs(x)))


#: Where the plant reports what it did that a user may want to know (the projected q(0)).
LOGGER = logging.getLogger(__name__)


@dataclass(frozen=True)
class Unstructured:
    """Unstructured model error of the plant: M ← (1+a)M, C ← (1+b)C, g ← (1+c)g.

    The paper's ΔM = ¼M*, ΔC = ¼C* are already in the physical arm (docs/example.md#model: the
    nominal model is 4/5 of it), so for §4 all three are zero.
    """

    mass: float = UnstructuredSpec.mass
    coriolis: float = UnstructuredSpec.coriolis
    gravity: float = UnstructuredSpec.gravity

    def __post_init__(self) -> None:
        values = {"mass": self.mass, "coriolis": self.coriolis, "gravity": self.gravity}
        check_values(UnstructuredSpec, values, SimulationError, "unstructured")

    @classmethod
    def from_record(cls, record: UnstructuredSpec) -> Unstructured:
        """The scalings of ``[plant.unstructured]``."""
        return cls(record.mass, record.coriolis, record.gravity)

    @property
    def is_zero(self) -> bool:
        return self.mass == 0.0 and self.coriolis == 0.0 and self.gravity == 0.0


class PlantSolution(NamedTuple):
    """The plant at one (t, q, q̇, τ) (an immutable record: built four times per RK4 step, a
    named tuple costs a third of a frozen dataclass)."""

    ddq: np.ndarray  #: q̈ (n,)
    lam: np.ndarray  #: λ (m,), paper's convention (+Aᵀλ)
    phi: np.ndarray  #: φ_true(q, t) (m,)
    phi_dot: np.ndarray  #: φ̇ = A q̇ + ∂φ/∂t (m,)
    bias: np.ndarray  #: C q̇ + g (n,), unstructured scalings included
    external: np.ndarray  #: friction + surface friction + disturbance (n,): F = g + external


class TruePlant:
    """The true robot on the true constraint, with friction and disturbances.

    Args:
        robot: the true robot (e.g. ``nominal.perturbed(...)``); revolute/prismatic joints
            only (nq = nv).
        constraint: the true constraint φ_true (usually ``UncertainConstraint.true``).
        friction: joint friction (viscous, Coulomb, Stribeck); ``None`` for none.
        tangential_friction: friction of the surface on the contact frame; ``None`` for none.
        disturbance: joint disturbance d(t) added to F; ``None`` for none.
        unstructured: unstructured scalings of M, C, g; ``None`` for none.
        baumgarte_alpha, baumgarte_beta: stabilisation gains α, β (1/s) of
            φ̈ + 2αφ̇ + β²φ = 0; zero for the bare index-1 system.
        solver: ``"kkt"`` (Schur complement, default) or ``"pinocchio"``
            (``pin.forwardDynamics``; not with unstructured scalings).
        projection_tol: ‖φ‖∞ reached by :meth:`project`.
        projection_iterations: most Gauss–Newton steps of :meth:`project`.
    """

    #: The residual up to which :meth:`project` takes one step, and stiction's release
    #: threshold (stiction.py): fixed, declared here once (the compiled core receives them).
    projection_one_step: ClassVar[float] = ONE_STEP
    stiction_release: ClassVar[float] = RELEASE

    def __init__(
        self,
        robot: Robot,
        constraint: Constraint,
        *,
        friction: JointFriction | None = None,
        tangential_friction: TangentialFriction | None = None,
        disturbance: Disturbance | None = None,
        unstructured: Unstructured | None = None,
        baumgarte_alpha: float = BAUMGARTE_ALPHA,
        baumgarte_beta: float = BAUMGARTE_BETA,
        solver: str = SimulationSpec.solver,
        projection_tol: float = 1e-12,
        projection_iterations: int = 5,
    ) -> None:
        if not isinstance(robot, Robot):
            raise SimulationError(f"the plant needs a holoforce Robot, got {robot!r}")
        if not isinstance(constraint, Constraint):
            raise SimulationError(f"the plant needs a holoforce Constraint, got {constraint!r}")
        if robot.nq != robot.nv:
            raise SimulationError(
                f"robot {robot.name!r} has nq = {robot.nq} != nv = {robot.nv}: the simulator "
                "integrates q directly and supports revolute/prismatic joints only"
            )
        if constraint.n != robot.nv:
            raise SimulationError(
                f"constraint {constraint.name!r} has n = {constraint.n} joints, "
                f"robot {robot.name!r} has {robot.nv}"
            )
        values = {"solver": solver, "baumgarte_alpha": baumgarte_alpha,
                  "baumgarte_beta": baumgarte_beta}  # fmt: skip
        check_values(SimulationSpec, values, SimulationError, "plant")  # the record's rules
        unstructured = unstructured if unstructured is not None else Unstructured()
        if solver == "pinocchio" and not unstructured.is_zero:
            raise SimulationError("solver 'pinocchio' cannot apply unstructured scalings")
        if friction is not None and friction.n != robot.nv:
            raise SimulationError(
                f"joint friction is for {friction.n} joints, robot has {robot.nv}"
            )
        if disturbance is not None and disturbance.n != robot.nv:
            raise SimulationError(f"disturbance has {disturbance.n} entries, robot has {robot.nv}")
        if tangential_friction is not None:
            robot.frame_id(tangential_friction.frame)  # UnknownFrameError naming the frames
        self.robot = robot
        self.constraint = constraint
        self.n, self.m = robot.nv, constraint.m
        self.friction = None if friction is None or friction.is_zero else friction
        self.tangential_friction = (
            None if tangential_friction is None or tangential_friction.is_zero
            else tangential_friction
        )
        self.disturbance = disturbance
        self.unstructured = unstructured
        self.alpha = float(baumgarte_alpha)
        self.beta = float(baumgarte_beta)
        self._two_alpha = 2.0 * self.alpha
        self._beta_sq = self.beta**2
        self.solver = Solver(solver)
        self._data = robot.model.createData()  # dynamics (M, C q̇ + g)
        #: The plant's own pin.Data for the frame kinematics (and the constraint's robot's).
        self.kinematics = Kinematics(robot)
        self._constraint_kinematics = (
            self.kinematics if constraint.robot is robot else Kinematics(constraint.robot)
        )
        self._all_joints = np.arange(self.n)
        self._lower = np.tril_indices(self.n, -1)
        if not (projection_tol > 0 and projection_iterations >= 1):
            raise SimulationError("projection_tol must be > 0 and projection_iterations >= 1")
        self.projection_tol = float(projection_tol)
        self.projection_iterations = int(projection_iterations)

    # --- the dynamics -----------------------------------------------------------------------

    @property
    def two_alpha(self) -> float:
        """2α, the damping coefficient of the Baumgarte stabilisation
        φ̈ + 2α φ̇ + β² φ = 0 (read-only)."""
        return self._two_alpha

    @property
    def beta_squared(self) -> float:
        """β², the stiffness coefficient of the Baumgarte stabilisation
        φ̈ + 2α φ̇ + β² φ = 0 (read-only)."""
        return self._beta_sq

    @property
    def stiction_alpha(self) -> float:
        """The rate α_s of the stuck joints' rows q̈_i = −2α_s q̇_i (stiction.py): the
        Baumgarte α when it is > 0, else its default (read-only)."""
        return self.alpha if self.alpha > 0 else BAUMGARTE_ALPHA

    def _kinematics(self, q: np.ndarray, dq: np.ndarray, t: float):
        config = self.kinematics.configuration(q, dq, check=False)
        if self._constraint_kinematics is self.kinematics:
            values = self.constraint.evaluate(config, t)
        else:
            values = self.constraint.evaluate(
                self._constraint_kinematics.configuration(q, dq, check=False), t
            )
        return config, values

    def _bias(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """C q̇ + g of the true robot, with the unstructured scalings."""
        model, data = self.robot.model, self._data
        nle = pin.nonLinearEffects(model, data, q, dq)
        u = self.unstructured
        if u.coriolis == u.gravity:
            return (1.0 + u.coriolis) * nle if u.coriolis else nle  # Pinocchio returns a copy
        g = pin.computeGeneralizedGravity(model, data, q)
        return (1.0 + u.coriolis) * (nle - g) + (1.0 + u.gravity) * g

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """True M(q), with the unstructured scaling (symmetric)."""
        M = pin.crba(self.robot.model, self._data, q).copy()
        M[self._lower] = M.T[self._lower]  # CRBA fills the upper triangle
        if self.unstructured.mass:
            M *= 1.0 + self.unstructured.mass
        return M

    # --- M, C, F of the true plant (the DynamicsModel of holoforce.control.bounds) -------------

    def mass(self, q: np.ndarray) -> np.ndarray:
        """True M(q) (:meth:`mass_matrix`)."""
        return self.mass_matrix(q)

    def coriolis(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """True C(q, q̇) in Christoffel form, with the unstructured scaling."""
        C = pin.computeCoriolisMatrix(self.robot.model, self._data, q, dq).copy()
        return (1.0 + self.unstructured.coriolis) * C

    def forces(self, q: np.ndarray, dq: np.ndarray, t: float) -> np.ndarray:
        """True F(q, q̇, t) = g (with its unstructured scaling) + :meth:`external_forces`."""
        g = pin.computeGeneralizedGravity(self.robot.model, self._data, q)
        config = self.kinematics.configuration(q, dq, check=False)
        A = self.constraint.jacobian(q, t)
        return (1.0 + self.unstructured.gravity) * g + self.external_forces(config, A, t)

    def external_forces(self, config: Configuration, A: np.ndarray, t: float) -> np.ndarray:
        """Friction, surface friction and disturbance: the part of F beyond gravity (n,)."""
        q, dq = config.q, config.dq
        f = None
        if self.friction is not None:
            f = self.friction.torque(dq)  # a fresh array
        if self.tangential_friction is not None:
            ft = self.tangential_friction.torque(config, A)
            f = ft if f is None else f.__iadd__(ft)
        if self.disturbance is not None:
            d = self.disturbance.torque(t, q, dq)
            f = d + f if f is not None else np.array(d, dtype=float)
        return np.zeros(self.n) if f is None else f

    def solve(self, t: float, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> PlantSolution:
        """q̈ and λ at (t, q, q̇) under τ (float64 arrays of size n; not re-validated)."""
        config, values = self._kinematics(q, dq, t)
        A, phi = values.A, values.phi
        extra = self.external_forces(config, A, t)
        bias = self._bias(q, dq)
        if self.friction is not None and self.friction.model == "stick_slip":
            stuck = self.friction.sticking(dq)
            if stuck.size:
                return self._solve_stuck(dq, tau, values, extra, bias, stuck, q)
        if self.m == 1 and self.solver == "kkt":
            return self._solve_single(q, dq, tau, values, extra, bias)
        phi_dot = A.dot(dq) + values.phi_t
        # Acceleration-level constraint A q̈ = γ with Baumgarte stabilisation.
        gamma = -values.drift - self._two_alpha * phi_dot - self._beta_sq * phi
        if self.solver == "pinocchio":
            ddq = pin.forwardDynamics(self.robot.model, self._data, q, dq, tau - extra, A, -gamma)
            ddq = np.array(ddq)
            lam = np.array(self._data.lambda_c)
        else:
            # CRBA fills the upper triangle of M, which is all that dposv (lower=0) reads.
            M = pin.crba(self.robot.model, self._data, q)
            if self.unstructured.mass:
                M *= 1.0 + self.unstructured.mass
            rhs = np.empty((self.n, 1 + self.m))
            rhs[:, 0] = tau - bias - extra
            rhs[:, 1:] = A.T
            _, X, info = _dposv(M, rhs)  # Cholesky of M: M⁻¹[b, Aᵀ]
            if info != 0:
                raise np.linalg.LinAlgError(
                    f"the true mass matrix is not positive definite at q = {q.tolist()}"
                )
            b = X[:, 0]
            S = A.dot(X[:, 1:])  # A M⁻¹ Aᵀ (m×m)
            r = gamma - A.dot(b)
            lam = _solve_spd(S, r)
            ddq = b + X[:, 1:].dot(lam)
        return PlantSolution(ddq=ddq, lam=lam, phi=phi, phi_dot=phi_dot, bias=bias, external=extra)

    def _solve_stuck(self, dq, tau, values, extra, bias, stuck, q) -> PlantSolution:
        """:meth:`solve` with Karnopp stiction rows for the ``stuck`` joints (stiction.py)."""
        phi_dot = values.A.dot(dq) + values.phi_t
        gamma = -values.drift - self._two_alpha * phi_dot - self._beta_sq * values.phi
        ddq, lam = solve_sticking(
            self.mass_matrix(q), tau - bias - extra, values.A, gamma, dq, stuck,
            self.friction.breakaway, self.stiction_alpha,
        )  # fmt: skip
        return PlantSolution(
            ddq=ddq, lam=lam, phi=values.phi, phi_dot=phi_dot, bias=bias, external=extra
        )

    def _solve_single(self, q, dq, tau, values, extra, bias) -> PlantSolution:
        """:meth:`solve`'s KKT for m = 1, in scalars: λ = (γ − a M⁻¹b) / (a M⁻¹aᵀ)."""
        a = values.A[0]
        phi_dot = a.dot(dq) + values.phi_t.item(0)
        gamma = (
            -values.drift.item(0) - self._two_alpha * phi_dot - self._beta_sq * values.phi.item(0)
        )
        # CRBA fills the upper triangle of M, which is all that dposv (lower=0) reads.
        M = pin.crba(self.robot.model, self._data, q)
        if self.unstructured.mass:
            M *= 1.0 + self.unstructured.mass
        rhs = np.empty((self.n, 2))
        rhs[:, 0] = tau - bias - extra
        rhs[:, 1] = a
        _, X, info = _dposv(M, rhs)  # Cholesky of M: M⁻¹[b, aᵀ]
        if info != 0:
            raise np.linalg.LinAlgError(
                f"the true mass matrix is not positive definite at q = {q.tolist()}"
            )
        b, x_a = X[:, 0], X[:, 1]
        lam = (gamma - a.dot(b)) / a.dot(x_a)
        ddq = b + x_a * lam
        return PlantSolution(
            ddq=ddq,
            lam=np.array([lam]),
            phi=values.phi,
            phi_dot=np.array([phi_dot]),
            bias=bias,
            external=extra,
        )

    def residual(self, q: np.ndarray, t: float) -> np.ndarray:
        """φ_true(q, t)."""
        return self.constraint.value(q, t)

    # --- staying on the manifold ------------------------------------------------------------

    def project(self, q: np.ndarray, dq: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(q, q̇) moved onto φ(·, t) = 0 and φ̇ = 0.

        q: least-norm Gauss–Newton steps q ← q − A⁺φ in all joints, A⁺ = Aᵀ(AAᵀ)⁻¹; then
        q̇ ← q̇ − A⁺(A q̇ + ∂φ/∂t). After an integration step φ is tiny (‖φ‖∞ ≤ 1e-10; about
        1e-12 with RK4 and the Baumgarte terms): exactly one step is taken, whatever ‖φ‖∞
        (it leaves O(‖φ‖²)), and A, ∂φ/∂t of the same evaluation serve the velocity (they
        change by O(‖φ‖) over the move), so one constraint evaluation suffices. The move is
        then continuous in φ (−A⁺φ, zero at φ = 0): no threshold decides whether a state a
        round-off away from another is moved. Above 1e-10 the steps repeat, each with A at
        the new q, until ‖φ‖∞ ≤ ``projection_tol`` (at most ``projection_iterations``).

        Raises:
            ProjectionError: the residual is still above the tolerance after the iterations.
        """
        q = q.copy()
        values = self._static_values(q, t)
        err = _max_abs(values.phi)
        if err <= self.projection_one_step:  # the usual case after a step: one Gauss–Newton step
            if self.m == 1:  # scalar A Aᵀ
                a = values.A[0]
                aa = a.dot(a)
                q -= a * (values.phi.item(0) / aa)
                r = a.dot(dq) + values.phi_t.item(0)
                return q, dq - a * (r / aa)
            q -= values.A.T @ _solve_spd(values.A @ values.A.T, values.phi)
        else:
            for _ in range(self.projection_iterations):
                if not err > self.projection_tol:
                    break
                q -= values.A.T @ _solve_spd(values.A @ values.A.T, values.phi)
                values = self._static_values(q, t)
                err = _max_abs(values.phi)
            if err > self.projection_tol:
                raise ProjectionError(
                    f"{self.constraint.name}: projection onto the true constraint did not "
                    f"converge at t = {t:g}: |φ| = {err:.3g} after "
                    f"{self.projection_iterations} Gauss-Newton steps"
                )
        A = values.A
        r = A @ dq + values.phi_t
        return q, dq - A.T @ _solve_spd(A @ A.T, r)

    def _static_values(self, q: np.ndarray, t: float):
        config = self._constraint_kinematics.configuration(q, None, check=False)
        return self.constraint.evaluate(config, t, need_rates=False)

    def initial_state(
        self,
        q0,
        dq0,
        t0: float = 0.0,
        *,
        project: bool = True,
        max_offset: float = 0.1,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The initial state on the TRUE constraint (docs/example.md#initial-state).

        q2(0) = ψ(q1(0), t0) (Newton from the given q2) and q̇ = J q̇1(0) + v. An info-level
        message on :data:`LOGGER` says how far the state moved (the run's ``meta["initial"]``
        keeps the given and the projected state). With ``project=False``
        the state is returned unchanged (the Baumgarte terms then pull it onto φ = 0).

        Raises:
            SimulationError: no ψ(q1(0), t0) exists, or the state is farther than
                ``max_offset`` (rad or m, in any joint) from the constraint.
        """
        q0, dq0 = self.robot.check_q(q0), self.robot.check_dq(dq0)
        c = self.constraint
        part = c.partition
        try:
            q2 = c.psi(q0[part.q1], t0, q2_guess=q0[part.q2])
        except ConstraintError as exc:
            raise SimulationError(
                f"the initial state q = {np.round(q0, 6).tolist()} cannot be put on the true "
                f"constraint {c.name!r}: {exc}"
            ) from exc
        q = part.join(q0[part.q1], q2)
        st = c.state(q, None, t0)
        dq = st.J @ dq0[part.q1] + st.v
        offset = float(np.max(np.abs(q - q0)))
        if offset > max_offset:
            raise SimulationError(
                f"the initial state q = {np.round(q0, 6).tolist()} is {offset:.4g} away from the "
                f"true constraint {c.name!r} (in joints {[int(i) for i in part.q2]}; bound "
                f"{max_offset:g}, plant.initial.max_offset): |φ| = "
                f"{np.abs(c.value(q0, t0)).max():.3g}. Start closer to the surface "
                "(plant.initial.q) or raise the bound: --set "
                f"plant.initial.max_offset={max(2 * offset, max_offset):.3g}"
            )
        if not project:
            return q0.copy(), dq0.copy()
        moved_dq = float(np.max(np.abs(dq - dq0)))
        if offset > 1e-12 or moved_dq > 1e-12:
            LOGGER.info(
                "%s",
                f"initial state projected onto the true constraint {c.name!r}: "
                f"q {np.round(q0, 6).tolist()} -> {np.round(q, 6).tolist()} "
                f"(max change {offset:.3g}), dq {np.round(dq0, 6).tolist()} -> "
                f"{np.round(dq, 6).tolist()} (max change {moved_dq:.3g}); "
                f"|φ| was {np.abs(c.value(q0, t0)).max():.3g}",
            )
        return q, dq

    # --- analysis ---------------------------------------------------------------------------

    def energy(self, q: np.ndarray, dq: np.ndarray) -> float:
        """Kinetic + gravitational potential energy of the true robot (no unstructured terms)."""
        M = self.mass_matrix(q)
        potential = pin.computePotentialEnergy(self.robot.model, self._data, q)
        return 0.5 * float(dq @ M @ dq) + float(potential)
