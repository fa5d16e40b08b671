"""ψ: the dependent joints q2 = ψ(q1, t) that put the robot on φ(q, t) = 0 (eq. (1)).

A warm-started Newton iteration in q2 with a backtracking step (‖φ‖ decreases). At a control
rate each call starts on the tangent of the last solution q' = (q1', q2'),

    q2 ≈ q2' − A2⁻¹ (A1 (q1 − q1') + ∂φ/∂t (t − t')),

which leaves one Newton step; after a far jump it walks along the solution branch instead, so
that it does not cross to another branch (the other elbow of a two-link arm). The same
iteration, as Gauss–Newton in any set of joints, projects a configuration onto the manifold.

:class:`ManifoldSolver` is the part of :class:`~holoforce.constraints.constraint.Constraint`
that does this: it needs only the constraint's :meth:`residual` (φ, A, ∂φ/∂t), its partition
and its Newton settings, and keeps the warm start (the last solution and its tangent).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..exceptions import ConstraintError, ProjectionError, SingularPartitionError
from ..robot.validation import as_time, as_vector
from .linalg import inverse_small

#: ψ's tangent predictor is used for calls within this distance of the last solution
#: (‖q1 − q1'‖₂ in rad or m, and |t − t'| in s); farther calls start from the last solution.
PREDICTOR_REACH = 0.1
#: Longest walk (in steps of PREDICTOR_REACH / 2) that ψ takes along its branch after a far jump.
MAX_CONTINUATION_STEPS = 400


class ManifoldSolver:
    """ψ, the projection onto φ = 0 and the warm start they share (a mixin of Constraint).

    The class using it provides ``robot``, ``n``, ``m``, ``name``, ``partition``,
    ``reference_q``, ``newton_tol``, ``newton_max_iter``, ``curvature_bound``,
    :meth:`residual` and :meth:`state`, and calls :meth:`_init_solver` in its constructor.
    """

    def _init_solver(self) -> None:
        # Warm start of psi: the last solution and its tangent (see _predict).
        self._q2_last: np.ndarray | None = None
        self._tangent: tuple | None = None  # (q, t, A, ∂φ/∂t, A2⁻¹) at the last solution
        #: Number of φ evaluations of the last :meth:`psi` call (for benchmarks).
        self.last_psi_evaluations = 0

    def psi(self, q1, t: float, q2_guess=None) -> np.ndarray:
        """q2 = ψ(q1, t), the dependent joints that put the robot on the constraint (eq. (1)).

        Newton's method on φ(q1, q2, t) = 0 in q2 with a backtracking step (‖φ‖ decreases).
        Without ``q2_guess`` it is warm-started from the last solution, moved along its
        tangent: q2 ≈ q2' − A2⁻¹ (A1 (q1 − q1') + ∂φ/∂t (t − t')), which leaves one Newton
        step for a control-rate sequence of calls (within :data:`PREDICTOR_REACH` of the
        last call; farther calls start from the last solution).

        Raises:
            ProjectionError: no solution within ``newton_max_iter`` iterations (typically the
                surface is out of reach from this q1).
            SingularPartitionError: A2 became singular on the way.
        """
        part = self.partition
        q1, t = self._check_q1(q1, t)
        q = None
        if q2_guess is None and self._tangent is not None:
            q = self._predict(q1, t)
            if q is None:  # a far jump: walk there along the solution branch
                self._continue_towards(q1, t)
                q = self._predict(q1, t)
        if q is None:
            if q2_guess is not None:
                q2 = as_vector(q2_guess, self.m, "q2_guess")
            elif self._q2_last is not None:
                q2 = self._q2_last
            else:
                q2 = self.reference_q.take(part.q2)
            q = np.empty(self.n)
            q.put(part.q1, q1)
            q.put(part.q2, q2)
        q, _, A, phi_t = self._newton(q, t, part.q2, "psi", q1)
        return self._solved(q, t, A, phi_t).copy()

    def _solved(self, q: np.ndarray, t: float, A, phi_t) -> np.ndarray:
        """Remember a ψ solution q (and its tangent) for the next warm start; returns q2."""
        q2 = q.take(self.partition.q2)
        self._q2_last = q2
        self._remember_tangent(q, t, A, phi_t)
        return q2

    def psi_from_state(self, q: np.ndarray, t: float):
        """ψ by Newton from a measured q = (q1, q2): ``(q_m, at_q, at_q_m)``.

        ``q_m = (q1, ψ(q1, t))`` is what ``on_manifold(q1, t, q2_guess=q2)`` returns;
        ``at_q`` = (φ, A, ∂φ/∂t) at the measured q (Newton's first evaluation) and
        ``at_q_m`` = (φ, A, ∂φ/∂t) at q_m (Newton's last evaluation, or one more
        :meth:`residual` when the last step was certified without one). A controller that
        needs A at both points (the paper's J*(q1) at q_m, A* at the measured q) gets them
        without evaluating φ again. ``q`` must be a validated float vector (not re-checked);
        like :meth:`psi`, the solution becomes the next warm start. Its
        ``last_psi_evaluations`` counts that one more residual too (the compiled core's
        ``newton_evaluations`` counts the same).

        Raises:
            ProjectionError, SingularPartitionError: as :meth:`psi`.
        """
        part = self.partition
        first: list = []
        q_m, phi, A, phi_t = self._newton(q.copy(), t, part.q2, "psi", q, first)
        self._solved(q_m, t, A, phi_t)
        if phi is not None:
            return q_m, first[0], (phi, A, phi_t)
        self.last_psi_evaluations += 1  # the residual at a q_m certified without one
        return q_m, first[0], self.residual(q_m, t)

    def _check_q1(self, q1, t):
        """Validated (q1, t), with a fast path for float64 vectors of the right size."""
        if (
            type(q1) is np.ndarray
            and q1.dtype == np.float64
            and q1.shape == (self.n - self.m,)
            and isinstance(t, float | int)
            and math.isfinite(sum(q1.tolist()) + t)
        ):
            return q1, float(t)
        return as_vector(q1, self.n - self.m, "q1"), as_time(t)

    def _predict(self, q1: np.ndarray, t: float) -> np.ndarray:
        """q = (q1, q2) with q2 on the tangent of the last solution q':

        q2 = q2' − A2⁻¹ (A (q − q') + ∂φ/∂t (t − t')), where q − q' is zero in q2, so the
        full row of A does the work of A1 (no gather of A1 and of q1 − q1').
        """
        q_last, t_last, A, phi_t, inv = self._tangent
        part = self.partition
        q = q_last.copy()
        q.put(part.q1, q1)
        dq = q - q_last
        dt = t - t_last
        if not (dq.dot(dq) <= PREDICTOR_REACH**2 and abs(dt) <= PREDICTOR_REACH):
            return None  # a linear prediction over a far jump may cross to another branch
        rhs = A.dot(dq) + phi_t * dt
        if self.m == 1:  # A a row vector, φ_t and inv = 1/a2 floats
            q[part.single_q2] -= rhs * inv
        else:
            q[part.q2] -= inv.dot(rhs)
        return q

    def _continue_towards(self, q1: np.ndarray, t: float) -> None:
        """Follow the branch of the last ψ solution to within reach of (q1, t).

        A far jump warm-started from the last solution may converge to another branch of ψ
        (the other elbow of the paper's arm). Instead, march on the straight line from the
        last (q1', t') in steps of half :data:`PREDICTOR_REACH`, each a predictor step plus
        Newton, so that every start lies on the tangent of a solution of the same branch.
        Gives up silently (the caller then starts from the last solution) past
        :data:`MAX_CONTINUATION_STEPS` steps or when an intermediate point has no solution.
        """
        q_last, t_last = self._tangent[0], self._tangent[1]
        part = self.partition
        q1_last = q_last.take(part.q1)
        dist = max(float(np.linalg.norm(q1 - q1_last)), abs(t - t_last))
        steps = math.ceil(dist / (0.5 * PREDICTOR_REACH))
        if steps > MAX_CONTINUATION_STEPS:
            return
        for k in range(1, steps):
            s = k / steps
            q1_k = q1_last + s * (q1 - q1_last)
            t_k = t_last + s * (t - t_last)
            q_k = self._predict(q1_k, t_k)
            if q_k is None:
                return
            try:
                q_k, _, A, phi_t = self._newton(q_k, t_k, part.q2, "psi", q1_k)
            except ConstraintError:
                return
            self._solved(q_k, t_k, A, phi_t)

    def _remember_tangent(self, q, t, A, phi_t) -> None:
        part = self.partition
        if self.m == 1:
            a2 = A.item(part.single_q2)
            self._tangent = None if a2 == 0.0 else (q, t, A[0], phi_t.item(0), 1.0 / a2)
            return
        inv = inverse_small(A[:, part.q2])
        self._tangent = None if inv is None else (q, t, A, phi_t, inv)

    def reset_warm_start(self) -> None:
        """Forget the last ψ solution (the next :meth:`psi` starts from ``reference_q``)."""
        self._q2_last = None
        self._tangent = None

    def project(self, q, t: float, joints: Sequence[int] | None = None) -> np.ndarray:
        """The configuration on φ(·, t) = 0 nearest ``q`` in the given joints (default: q2).

        Gauss–Newton in the selected joints (least-norm steps when there are more than m).
        """
        q = self.robot.check_q(q).copy()
        idx = np.asarray(self.partition.q2 if joints is None else joints, dtype=int)
        return self._newton(q, as_time(t), idx, "projection", q)[0]

    def _newton(self, q: np.ndarray, t: float, idx: np.ndarray, what: str, where, first=None):
        """Newton/Gauss–Newton on φ(q, t) = 0 in q[idx]; returns (q, φ, A, ∂φ/∂t) at the root.

        φ is ``None`` when the last step was certified without evaluating φ (A, ∂φ/∂t are
        then from before it). ``first``, a list, receives (φ, A, ∂φ/∂t) at the start q.
        """
        phi, A, phi_t = self.residual(q, t)
        if first is not None:
            first.append((phi, A, phi_t))
        evaluations = 1
        err = _norm(phi)
        square = len(idx) == self.m
        single = int(idx[0]) if square and self.m == 1 else None
        # A step this short has a certified residual ≤ newton_tol / 10 (see curvature_bound).
        certified = self._certified_step_squared(square)
        for _ in range(self.newton_max_iter):
            if err <= self.newton_tol:
                break
            step = _newton_step(A, phi, idx, single, square)
            if step is None:
                self.last_psi_evaluations = evaluations
                raise self._singular_step(q, t, what)
            if (step * step if single is not None else step.dot(step)) <= certified:
                q = q.copy()
                if single is not None:
                    q[single] += step
                else:
                    q[idx] += step
                self.last_psi_evaluations = evaluations
                return q, None, A, phi_t  # A, ∂φ/∂t from before the step: for the tangent
            alpha = 1.0
            while True:
                trial = q.copy()
                if single is not None:
                    trial[single] += alpha * step
                else:
                    trial[idx] += alpha * step
                phi_trial, A_trial, phi_t_trial = self.residual(trial, t)
                evaluations += 1
                err_trial = _norm(phi_trial)
                if err_trial < err or err_trial <= self.newton_tol:
                    break
                alpha *= 0.5
                if alpha < 1e-4:
                    break
            if not err_trial < err and not err_trial <= self.newton_tol:
                break  # no descent: a local minimum of ‖φ‖ or round-off
            q, phi, A, phi_t, err = trial, phi_trial, A_trial, phi_t_trial, err_trial
        self.last_psi_evaluations = evaluations
        if err <= max(self.newton_tol, 1e-10) and math.isfinite(err):
            return q, phi, A, phi_t
        raise self._no_solution(what, where, t, err, evaluations)

    def _singular_step(self, q: np.ndarray, t: float, what: str) -> SingularPartitionError:
        return SingularPartitionError(
            f"{self.name}: A2 = ∂φ/∂q2 is singular during {what} at q = "
            f"{np.round(q, 4).tolist()}, t = {t:g}; choose another partition"
        )

    def _no_solution(self, what: str, where, t: float, err: float, evaluations: int):
        return ProjectionError(
            f"{self.name}: no solution for {what} at {np.round(np.asarray(where), 6).tolist()}, "
            f"t = {t:g}: ‖φ‖ = {err:.3g} after {evaluations} evaluations (is the surface "
            "within reach from there?)"
        )

    def _certified_step_squared(self, square: bool) -> float:
        """‖δ‖² below which a Newton step's residual is certified ≤ newton_tol / 10 (cached)."""
        key = (self.curvature_bound, self.newton_tol, self.m, square)
        cached = getattr(self, "_certified_cache", None)
        if cached is not None and cached[0] == key:
            return cached[1]
        L = self.curvature_bound
        if L is None or not square:
            value = -1.0  # never: always evaluate φ after a step
        else:
            value = 0.2 * self.newton_tol / (math.sqrt(self.m) * L) if L > 0 else math.inf
        self._certified_cache = (key, value)
        return value

    def on_manifold(self, q1, t: float, q2_guess=None) -> np.ndarray:
        """q = (q1, ψ(q1, t)) in the user's joint order (eq. (1))."""
        part = self.partition
        q1 = as_vector(q1, self.n - self.m, "q1")
        return part.join(q1, self.psi(q1, t, q2_guess))

    def velocity_map(self, q1, t: float, q2_guess=None) -> tuple[np.ndarray, np.ndarray]:
        """(J, v) of eq. (2) at q = (q1, ψ(q1, t)): q̇ = J q̇1 + v, with AJ = 0, Av + ∂φ/∂t = 0.

        On the manifold J = [I; ∂ψ/∂q1] and v = [0; ∂ψ/∂t] (implicit-function theorem).
        """
        q = self.on_manifold(q1, t, q2_guess)
        st = self.state(q, None, t)
        return st.J, st.v


def _norm(phi: np.ndarray) -> float:
    if phi.shape[0] == 1:
        return abs(phi.item(0))
    return math.sqrt(sum(x * x for x in phi.tolist()))


def _newton_step(A: np.ndarray, phi: np.ndarray, idx, single, square: bool):
    """−A2⁻¹ φ (square; a float when m = 1) or the least-norm −A2⁺ φ (more joints than m).

    ``None`` when A2 is singular or the step is not finite.
    """
    if single is not None:
        a = A.item(single)
        step = -phi.item(0) / a if a != 0.0 else math.inf
        return step if math.isfinite(step) else None
    A2 = A[:, idx]
    if square:
        inv = inverse_small(A2)
        if inv is None:
            return None
        step = -(inv.dot(phi))
    else:
        step = -np.linalg.lstsq(A2, phi, rcond=None)[0]
    return step if np.isfinite(step).all() else None
