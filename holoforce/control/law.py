"""The paper's robust adaptive motion/force law, generic in n and m (docs/theory.md#controller).

Only the *nominal* robot model (through its parameterisation Y θ = M* u̇ + C* u + F*) and the
*nominal* constraint φ* are used. At (t, q, q̇) with internal state x_c = [θ̂ (r); e_f (m)]:

    e_m = q1d − q1,  q_a = Λm e_m + q̇1d,  s = q_a − q̇1,  q̇_a = Λm ė_m + q̈1d       (theory.md#errors)
    u = J* q_a,  u̇ = J̇* q_a + J* q̇_a,  Y = Y(q, q̇, u, u̇)                         (theory.md#eq-7)
    v_a = 2 Pm e_m + ¼ kθ δ² ‖Y2‖² s + km ‖e_m‖² s,  Y2 = Yᵀ E2                    (13)
    τ = Y θ̂ − A*ᵀ (λd + kf e_f) + E1 (K s + v_a)                                    (9)

and the internal state evolves by

    θ̂̇ = Proj(θ̂, ρ),  ρ = Γ Yᵀ J* s                                                (10), (11)
    ė_f = λ̃ − (1 + γ²) Λf e_f,  λ̃ = λd − λ                                         (5)

``LawOptions.force_extension`` adds an integral force state η (x_c = [θ̂; e_f; η], τ gets
−A*ᵀ η), a composite term in ρ, or a normal-direction estimate θ̂_n (x_c = [θ̂; e_f; θ̂_n], τ
gets −A*ᵀ η with η = −Y_n(θ̂_n − θ̂)) (:mod:`holoforce.control.force_extension`); ``"none"`` is
the law above exactly.

J*, J̇*, A*, E1, E2 and the partition come from the nominal constraint's
:class:`~holoforce.constraints.ConstrainedState`; E1 (K s + v_a) adds to the rows of the
independent joints q1 in the user's joint order. τ does not depend on λ: the measured force
enters only ė_f, in :meth:`RobustAdaptiveController.derivative`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from ..constraints import Constraint
from ..constraints.state import (
    VelocityMap,
    velocity_drift_rate,
    velocity_map,
    velocity_map_rate,
)
from ..exceptions import (
    ConstraintError,
    ControlError,
    DimensionError,
    NonFiniteError,
    TrajectoryError,
)
from ..robot import Kinematics, Robot
from ..robot.regressor_product import RegressorProducts, products_unsupported
from ..robot.validation import as_vector
from ..signals import Signal, Sinusoid, signal_from_spec
from .controller import Controller, ControlOutput
from .errors import force_error, motion_errors
from .force_extension import (
    CompositeAdaptation,
    ForceIntegral,
    NormalAdaptation,
    normal_rows_regressor,
)
from .force_filter import filter_gain, force_filter_rate
from .gains import Gains
from .operator import GainOperator
from .options import LawOptions
from .projection import Projection
from .record import LawRecord
from .robust import RobustTerm, y2_norm_squared

#: The signals every controller of this package logs, in this order.
SIGNAL_NAMES = ("e_m", "s", "q1d", "dq1d", "lam_d", "e_f", "theta_hat", "v_a")



class NominalTerms(NamedTuple):
    """What the law takes from the nominal constraint at one step."""

    J: np.ndarray  #: J* (n×(n−m))
    J_dot: np.ndarray  #: J̇* (n×(n−m))
    A: np.ndarray  #: A* (m×n)
    q: np.ndarray  #: q where Y (M*, C*, F*) is evaluated
    dq: np.ndarray  #: q̇ where Y is evaluated
    v: np.ndarray | None  #: v* (n,) where J* is taken (None unless needed)
    v_dot: np.ndarray | None  #: v̇* (n,) (only for controllers with ``needs_v_dot``)


def _references(q1d: Signal, lambda_d: Signal):
    """t ↦ (q1d, q̇1d, q̈1d, λd), with one sin and one cos for both when both are sinusoids.

    The same element-wise operations as :meth:`Sinusoid.__call__` (the same numbers), on the
    stacked offsets, amplitudes, frequencies and phases.
    """
    if type(q1d) is not Sinusoid or type(lambda_d) is not Sinusoid:
        triplet, value = q1d.__call__, lambda_d.value

        def separate(t: float):
            x, dx, ddx = triplet(t)
            return x, dx, ddx, value(t)

        return separate
    n1 = q1d.size
    o, a, w, p = (
        np.concatenate((getattr(q1d, k), getattr(lambda_d, k)))
        for k in ("offset", "amplitude", "omega", "phase")
    )
    aw, neg_aww = a * w, -(a * w * w)  # −aww s is (−aww) s: negated once here
    sin, cos = np.sin, np.cos

    def stacked(t: float):
        angle = w * t
        angle += p
        s = sin(angle)
        x = a * s
        x += o  # o + a s
        return x[:n1], (aw * cos(angle))[:n1], (neg_aww * s)[:n1], x[n1:]

    return stacked


def nominal_constraint(constraint: Any) -> Constraint:
    """The constraint a controller may use: ``constraint.nominal`` of an uncertain one."""
    c = getattr(constraint, "nominal", constraint)
    if not isinstance(c, Constraint):
        raise ControlError(f"constraint must be a holoforce Constraint, got {constraint!r}")
    return c


def reduced_inertia(M: np.ndarray, J: np.ndarray) -> np.ndarray:
    """M_r = Jᵀ M J, the reduced inertia of Lemma 1's V (use the *true* M and J there)."""
    return J.T @ M @ J


class MotionForceController(Controller):
    """What the paper's law and its baselines share: sizes, references, the nominal state.

    Subclasses implement :meth:`compute` and :meth:`derivative`.
    """

    #: Whether :meth:`nominal_terms` must also give v*, v̇* (the computed-torque law).
    needs_v_dot: bool = False

    def __init__(
        self,
        robot: Robot,
        parameterization: Any,
        constraint: Any,
        q1d: Signal | Any,
        lambda_d: Signal | Any,
        gains: Gains | dict,
        options: LawOptions | dict | None = None,
    ) -> None:
        if not isinstance(robot, Robot):
            raise ControlError(f"robot must be a holoforce Robot, got {robot!r}")
        self.robot = robot
        self.constraint = nominal_constraint(constraint)
        self.n = robot.nv
        if self.constraint.n != self.n:
            raise DimensionError(
                f"constraint {self.constraint.name!r} is written in n = {self.constraint.n} "
                f"joints but robot {robot.name!r} has n = {self.n}"
            )
        self.m = self.constraint.m
        self.n1 = self.n - self.m
        self.parameterization = parameterization
        if parameterization is not None:
            for attr in ("regressor", "parameters", "size"):
                if not hasattr(parameterization, attr):
                    raise ControlError(
                        f"parameterization must provide {attr!r} (a holoforce Parameterization), "
                        f"got {parameterization!r}"
                    )
            if getattr(parameterization, "nv", self.n) != self.n:
                raise DimensionError(
                    f"the parameterisation's regressor has nv = {parameterization.nv} rows but "
                    f"robot {robot.name!r} has n = {self.n}"
                )
            self.r = int(parameterization.size)
            self._regressor = getattr(
                parameterization, "regressor_unchecked", parameterization.regressor
            )
            nominal_theta = np.asarray(parameterization.parameters(), dtype=float)
        else:
            self.r = 0
            nominal_theta = np.zeros(0)
        self.q1d = signal_from_spec(q1d, self.n1, "desired motion q1d")
        self.lambda_d = signal_from_spec(lambda_d, self.m, "desired force lambda_d")
        self._references = _references(self.q1d, self.lambda_d)
        self.options = LawOptions.from_dict(options)  # read by _needs_diagonal_gamma
        self.partition = self.constraint.partition
        self._q1_idx = self.partition.q1
        self._q2_idx = self.partition.q2
        self._single_q2 = self.partition.single_q2  # m = 1: scalar A2 (no 1×1 matrices)
        self._E1 = self.partition.E1  # E1 (n×(n−m)), read only
        #: The controller's own pin.Data for the nominal constraint's kinematics.
        self.kinematics = Kinematics(self.constraint.robot)
        #: The resolved law (:class:`~holoforce.control.record.LawRecord`): every gain and
        #: option this controller runs with, as the compiled core is built from it.
        self.record = LawRecord.resolve(
            getattr(self, "kind", type(self).__name__), gains, options,
            (self.n1, self.m, self.r), nominal_theta,
            diagonal_gamma=self._needs_diagonal_gamma(),
        )  # fmt: skip
        self.gains = self.record.gains
        self.options = self.record.options

    @classmethod
    def from_record(
        cls, record: LawRecord, robot: Robot, parameterization: Any, constraint: Any,
        q1d: Signal | Any, lambda_d: Signal | Any,
    ) -> MotionForceController:  # fmt: skip
        """The law of a resolved record (a built law's ``record``, a log's
        ``log.records.law``) on its nominal robot, model, constraint and references; its
        ``record`` equals ``record``.

        Raises:
            ControlError: the record is of another kind than this class.
        """
        if record.kind != getattr(cls, "kind", cls.__name__):
            raise ControlError(
                f"a {record.kind!r} law record cannot build a {cls.__name__} "
                "(make_controller(record.kind, ...) picks the class)"
            )
        return cls(
            robot, parameterization, constraint, q1d, lambda_d, record.gains, record.options
        )

    def _needs_diagonal_gamma(self) -> bool:
        return False

    # --- the nominal constrained state --------------------------------------------------------

    def nominal_terms(self, q, dq, t: float) -> NominalTerms:
        """J*, J̇*, v*, v̇*, A* and the (q, q̇) at which Y is evaluated, per the options.

        * ``jacobian_at="nominal_manifold"`` (default): J*, J̇* of the nominal constraint at
          q_m = (q1, ψ*(q1, t)) along q̇_m = J* q̇1 + v* (the paper's J*(q1)); ψ* is solved
          by Newton from the measured q2;
          ``"measured"``: at the measured (q, q̇).
        * ``evaluate_at="measured"`` (default): A* and Y's (q, q̇) at the measured state;
          ``"nominal_manifold"``: at (q_m, q̇_m).

        ``q``, ``dq`` must be validated float arrays (see :meth:`check_q_dq`).
        """
        c = self.constraint
        opts = self.options
        if opts.jacobian_at == "measured" and opts.evaluate_at == "measured":
            return self._terms_at(q, dq, t, q, dq)
        try:
            # Newton from the measured q2, not from the last call: the law stays a function of
            # (t, q, q̇, x) (no history, the same branch of ψ* as the robot is on). Newton's
            # first evaluation is A*(q) at the measured q, its last A*(q_m).
            q_m, at_q, (_, A_m, phi_t_m) = c.psi_from_state(q, t)
        except ConstraintError as exc:
            q1 = q[self._q1_idx]
            raise ControlError(
                f"no q2 = ψ*(q1, t) on the nominal constraint {c.name!r} for the measured "
                f"q1 = {np.round(q1, 6).tolist()} at t = {t:g} (needed for J*(q1)): {exc}"
            ) from exc
        known = velocity_map(c, A_m, phi_t_m, q_m)
        dq_m = known.J.dot(dq[self._q1_idx]) + known.v
        if opts.evaluate_at == "nominal_manifold":
            if opts.jacobian_at == "nominal_manifold":
                return self._terms_at(q_m, dq_m, t, q_m, dq_m, known)
            return self._terms_at(q, dq, t, q_m, dq_m, A=A_m)  # J* at the measured q
        return self._terms_at(q_m, dq_m, t, q, dq, known, A=at_q[1])  # A* at the measured q

    def _terms_at(
        self, q, dq, t, q_y, dq_y, known: VelocityMap | None = None, A: np.ndarray | None = None
    ) -> NominalTerms:
        """J, J̇ (and v, v̇ for :attr:`needs_v_dot`) of the nominal constraint at (q, q̇, t).

        One ``evaluate`` on the controller's own kinematics, then the formulas of
        :class:`~holoforce.constraints.ConstrainedState` (:func:`velocity_map` and its rates)
        without building one. ``known`` = the velocity map already computed at q.
        ``q_y``, ``dq_y`` are recorded as where Y is evaluated, and ``A`` (default: A at q)
        as A*.
        """
        c = self.constraint
        values = c.evaluate(self.kinematics.configuration(q, dq, check=False), t)
        vm = velocity_map(c, values.A, values.phi_t, q) if known is None else known
        part = self.partition
        Jd = velocity_map_rate(part, vm.A2_inv, values.A_dot, vm.J)
        v = vm.v if known is not None or self.needs_v_dot else None
        vd = None
        if self.needs_v_dot:
            vd = velocity_drift_rate(part, vm.A2_inv, values.A_dot, vm.v, dq, values.drift)
        return NominalTerms(vm.J, Jd, values.A if A is None else A, q_y, dq_y, v, vd)

    def check_q_dq(self, q, dq) -> tuple[np.ndarray, np.ndarray]:
        """(q, q̇) as float64 vectors of size n, else the robot's error for bad input.

        Float64 arrays of the right size with finite entries are returned as they are (the
        fast path of every step); anything else goes through the robot's own checks, which
        convert or raise (:class:`~holoforce.exceptions.ShapeError`,
        :class:`~holoforce.exceptions.NonFiniteError`).
        """
        n = self.n
        if (
            type(q) is np.ndarray
            and type(dq) is np.ndarray
            and q.dtype == np.float64
            and dq.dtype == np.float64
            and q.shape == (n,)
            and dq.shape == (n,)
            and math.isfinite(sum(q.tolist()) + sum(dq.tolist()))  # NaN/inf: a non-finite sum
        ):
            return q, dq
        return self.robot.check_q(q), self.robot.check_dq(dq)

    def references(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q1d, q̇1d, q̈1d, λd) at t."""
        return self._references(t)

    def check_trajectory(self, t_grid: Sequence[float]) -> np.ndarray:
        """Check that the desired motion stays in the nominal constraint's feasible region.

        At each t of ``t_grid``: q1d(t) and λd(t) are finite, q2 = ψ*(q1d(t), t) exists
        (Newton converges) and A2 is well conditioned there. Returns the desired
        configurations on the constraint (len(t_grid), n).

        Raises:
            TrajectoryError: naming the first time where the desired motion leaves the region.
        """
        c = self.constraint
        out = []
        q2_guess = c.reference_q[self._q2_idx]  # then the previous point's: one branch of ψ*
        for t in np.asarray(t_grid, dtype=float).ravel():
            try:
                q1d, _, _, lam_d = self.references(float(t))
            except (TrajectoryError, ValueError) as exc:
                raise TrajectoryError(
                    f"the desired motion cannot be evaluated at t = {t:g}: {exc}"
                ) from exc
            if not (np.isfinite(q1d).all() and np.isfinite(lam_d).all()):
                raise TrajectoryError(f"the desired motion or force is not finite at t = {t:g}")
            try:
                q = c.on_manifold(q1d, float(t), q2_guess=q2_guess)
                c.state(q, None, float(t), check=False)
                q2_guess = q[self._q2_idx]
            except ConstraintError as exc:
                raise TrajectoryError(
                    f"the desired motion leaves the feasible region of constraint {c.name!r} "
                    f"at t = {t:g}: q1d = {np.round(q1d, 6).tolist()} has no well-conditioned "
                    f"q2 = ψ*(q1d, t): {exc}"
                ) from exc
            out.append(q)
        return np.array(out).reshape(-1, self.n)

    # --- the Controller interface -------------------------------------------------------------

    def check_x(self, x) -> np.ndarray:
        """The controller state x_c as a float64 vector of size :attr:`state_size`, or raise."""
        if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (self.state_size,):
            return x
        return as_vector(x, self.state_size, f"controller state x (size {self.state_size})")

    def check_lambda(self, lam) -> np.ndarray:
        """The measured λ as a float64 vector of size m (finite), else the constraint's error."""
        if (
            type(lam) is np.ndarray
            and lam.dtype == np.float64
            and lam.shape == (self.m,)
            and math.isfinite(sum(lam.tolist()))
        ):
            return lam
        return self.constraint.check_lambda(lam)

    def _check_tau(self, tau: np.ndarray, t: float) -> np.ndarray:
        if not math.isfinite(sum(tau.tolist())):
            raise NonFiniteError(
                f"{type(self).__name__}: the torque is not finite at t = {t:g}: {tau}"
            )
        return tau


class RobustAdaptiveController(MotionForceController):
    """The paper's law (9), (10)–(11), (13), (5) with internal state x_c = [θ̂; e_f].

    With ``options.force_extension = "integral"`` the state is x_c = [θ̂; e_f; η] and τ gets
    −A*ᵀ η (:class:`~holoforce.control.force_extension.ForceIntegral`, gains ``ki_f``,
    ``integral_limit``); with ``"composite"`` ρ of (10) gets the force-driven term of
    :class:`~holoforce.control.force_extension.CompositeAdaptation` (gain ``kc``); with
    ``"normal_adaptive"`` the state is x_c = [θ̂; e_f; θ̂_n] and τ gets −A*ᵀ η, η = −Y_n(θ̂_n − θ̂)
    (:class:`~holoforce.control.force_extension.NormalAdaptation`, gain ``kc``).

    Args:
        robot: the *nominal* robot (for sizes, joint names and checks).
        parameterization: the nominal model's regressor Y(q, q̇, u, u̇) (n×r) and θ; any
            :class:`~holoforce.robot.parameters.Parameterization` (standard, base, custom,
            the paper's six parameters).
        constraint: the *nominal* constraint (an uncertain one's ``.nominal`` is taken).
        q1d: desired motion of the independent joints (a :class:`Signal` of size n − m, or
            a spec for :func:`~holoforce.signals.signal_from_spec`).
        lambda_d: desired constraint force (size m).
        gains: a :class:`Gains` (or a mapping of its fields).
        options: :class:`LawOptions` (or a mapping): the reconstruction choices.

    Raises:
        GainError: gains of the wrong size, not symmetric positive definite, Γ not diagonal
            with the element-wise projection, |θ̂_i(0)| ≥ M_i.
        TrajectoryError: references of the wrong size.
        DimensionError: robot, constraint and parameterisation sizes disagree.
    """

    #: Whether the robust term v_a (13) is applied (the "no_robust" baseline turns it off).
    use_robust: bool = True
    #: Whether θ̂ adapts by (10) (the "no_adaptation" baseline keeps θ̂ = θ̂(0)).
    adapt: bool = True
    kind = "paper"

    def __init__(
        self,
        robot: Robot,
        parameterization: Any,
        constraint: Any,
        q1d: Signal | Any,
        lambda_d: Signal | Any,
        gains: Gains | dict,
        options: LawOptions | dict | None = None,
    ) -> None:
        if parameterization is None:
            raise ControlError(f"the {self.kind!r} controller needs a parameterisation Y, θ")
        super().__init__(robot, parameterization, constraint, q1d, lambda_d, gains, options)
        g = self.gains
        self.state_size = self.r + self.m
        self.projection = Projection(self.options.projection, g.M, g.epsilon)  # (11)
        # The gains as operators: a diagonal one (the usual scalar·I) acts element-wise.
        self._Lm = GainOperator(g.Lambda_m)
        self._K = GainOperator(g.K)
        self._Gamma = GainOperator(g.Gamma)
        self._robust = RobustTerm(g.Pm, g.k_theta, g.delta, g.km)  # (13)
        self._filter = GainOperator(filter_gain(g.Lambda_f, g.gamma))  # (5)
        self._kf = g.kf
        self._kf_scalar = np.array(g.kf)  # kf e_f as an array product (the same numbers)
        self._zero_r = np.zeros(self.r)
        k = self.partition.single_q2
        self._y2_rows = 0 if k is not None else np.arange(self.m)  # of the rows E2ᵀ Y
        # E2ᵀ Y as a view when m = 1 (the row slice k:k+1), else a copy by ``take``
        self._q2_rows = None if k is None else slice(k, k + 1)
        self._y2_fixed = (
            None if self.options.y2_norm == "online" else float(self.options.y2_bound) ** 2
        )
        self._integral, self._composite = self._force_extension(g)
        if self._integral is not None:
            self.state_size += self.m
        self._normal = self._normal_adaptation(g)
        if self._normal is not None:
            self.state_size += self.r
        self._products, self._columns = self._regressor_products()

    def _force_extension(self, g: Gains):
        """(integral, composite) of ``options.force_extension``; ``(None, None)`` for "none".

        The composite term needs adaptation: without it (the no_adaptation baseline) there is
        no update for it to drive, and it is left out.
        """
        kind = self.options.force_extension
        if kind == "integral":
            return ForceIntegral(g.ki_f, g.integral_limit, self.m), None
        if kind == "composite" and self.adapt:
            return None, CompositeAdaptation(g.kc, self._Gamma)
        return None, None

    def _normal_adaptation(self, g: Gains) -> NormalAdaptation | None:
        """The normal-direction estimator of ``"normal_adaptive"`` (None otherwise).

        It is the extension's own estimator, not the update (10): the no_adaptation baseline
        keeps it (as it keeps the integral).
        """
        if self.options.force_extension != "normal_adaptive":
            return None
        return NormalAdaptation(g.kc, self._Gamma, self.projection)

    def _regressor_products(self) -> tuple[RegressorProducts | None, np.ndarray]:
        """The recursion of ``options.regressor = "recursive"`` (None: Y is formed, for
        ``"explicit"``, for ``"auto"`` — in Python the explicit form is the faster — or for a
        parameterisation the recursion does not take) and the template of
        its columns W = [J* s, E2] (n × k): J* s for the update (10), E2 for the rows E2ᵀ Y of
        ‖Y2‖ (13) and of the normal regressor, each only when the law uses it."""
        param = self.parameterization
        if self.options.regressor != "recursive" or products_unsupported(param) is not None:
            return None, np.zeros((self.n, 0))
        normal = self._normal is not None or self._composite is not None
        rows = normal or (self.use_robust and self._y2_fixed is None)
        q2 = self._q2_idx if rows else ()
        W = np.zeros((self.n, int(self.adapt) + len(q2)))
        for j, k in enumerate(q2):
            W[k, int(self.adapt) + j] = 1.0  # e_k: (Yᵀ e_k)ᵀ is row k of Y
        return RegressorProducts(param), W

    def _needs_diagonal_gamma(self) -> bool:
        if self.options.projection == "none":
            return False
        return self.adapt or self.options.force_extension == "normal_adaptive"

    # --- the force extensions' parts, read only (their values are in ``record``) ---------------

    @property
    def force_integral(self) -> ForceIntegral | None:
        """The integral force action of ``force_extension = "integral"`` (else None)."""
        return self._integral

    @property
    def composite_adaptation(self) -> CompositeAdaptation | None:
        """ρ_c of ``force_extension = "composite"`` (None otherwise, or without adaptation)."""
        return self._composite

    @property
    def normal_adaptation(self) -> NormalAdaptation | None:
        """The θ̂_n estimator of ``force_extension = "normal_adaptive"`` (else None)."""
        return self._normal

    # --- state --------------------------------------------------------------------------------

    def initial_state(self) -> np.ndarray:
        """x_c(t0) = [θ̂(0); e_f(0) = 0; η(0) = 0] (docs/reconstruction.md#item-2: e_f(0) = 0).

        With ``"normal_adaptive"`` the last block is θ̂_n(0) = θ̂(0), so that η(0) = 0.
        """
        if self._integral is not None:
            return np.concatenate([self.gains.theta0, np.zeros(self.m), np.zeros(self.m)])
        if self._normal is not None:
            return np.concatenate([self.gains.theta0, np.zeros(self.m), self.gains.theta0])
        return np.concatenate([self.gains.theta0, np.zeros(self.m)])

    def state_labels(self) -> list[str]:
        names = list(getattr(self.parameterization, "names", [f"theta{i}" for i in range(self.r)]))
        labels = [f"theta_hat[{n}]" for n in names] + [f"e_f[{i}]" for i in range(self.m)]
        if self._integral is not None:
            labels += [f"force_integral[{i}]" for i in range(self.m)]
        if self._normal is not None:
            labels += [f"theta_hat_normal[{n}]" for n in names]
        return labels

    # --- the law ------------------------------------------------------------------------------

    def compute(self, t: float, q: np.ndarray, dq: np.ndarray, x: np.ndarray) -> ControlOutput:
        """τ of (9) with v_a of (13), and ρ of (10) for :meth:`derivative`."""
        t = float(t)
        x = self.check_x(x)
        q, dq = self.check_q_dq(q, dq)
        nom = self.nominal_terms(q, dq, t)
        q_e, dq_e = nom.q, nom.dq
        r = self.r
        theta_hat = x[:r]
        e_f = x[r : r + self.m]
        q1d, dq1d, ddq1d, lam_d = self._references(t)
        q1 = q_e[self._q1_idx]  # = the measured q1 in both evaluation modes
        dq1 = dq_e[self._q1_idx]
        e_m, _, q_a, dq_a, s = motion_errors(q1, dq1, q1d, dq1d, ddq1d, self._Lm)  # (errors)
        J = nom.J
        u = J.dot(q_a)  # u = J* q_a
        du = nom.J_dot.dot(q_a) + J.dot(dq_a)  # u̇ = J̇* q_a + J* q̇_a
        if self._products is None:
            Y = self._regressor(q_e, dq_e, u, du)
            y_theta = Y.dot(theta_hat)
            rows = Y[self._q2_rows] if self._q2_rows is not None else Y.take(self._q2_idx, 0)
            yt_js = Y.T.dot(J.dot(s)) if self.adapt else None
        else:  # Y θ̂ and Yᵀ [J* s, E2] by the recursion, Y not formed
            Y = None
            W = self._columns.copy()
            if self.adapt:
                W[:, 0] = J.dot(s)
            y_theta, yt_w = self._products(q_e, dq_e, u, du, theta_hat, W)
            yt_js = yt_w[:, 0] if self.adapt else None
            rows = yt_w[:, int(self.adapt) :].T
        force = lam_d + self._kf_scalar * e_f
        if self._integral is not None:
            eta = x[r + self.m :]
            force = force + eta  # λd + kf e_f + η: the integral's normal force
        Y_n = None
        if self._normal is not None or self._composite is not None:
            Y_n = normal_rows_regressor(rows, nom.A, self._q2_idx)  # A2*⁻ᵀ E2ᵀ Y
        if self._normal is not None:
            theta_n = x[r + self.m :]
            eta = self._normal.force(Y_n, theta_n, theta_hat)  # η = −Y_n (θ̂_n − θ̂)
            force = force + eta  # the normal rows get Y_n θ̂_n
        if self._single_q2 is not None:  # m = 1: A*ᵀ w = A*[0] w (w a 1-vector)
            tau = y_theta - nom.A[0] * force  # (9), first terms
        else:
            tau = y_theta - nom.A.T.dot(force)  # (9), first terms
        motion = self._K(s)
        if self.use_robust:
            y2_sq = self._y2_fixed
            if y2_sq is None:
                y2_sq = y2_norm_squared(rows, self._y2_rows)  # rows[j] = row q2[j] of Y
            v_a = self._robust(e_m, s, y2_sq)  # (13)
            motion = motion + v_a
        else:
            v_a = np.zeros(self.n1)
        tau += self._E1.dot(motion)  # + E1 (K s + v_a)
        rho = self._Gamma(yt_js) if self.adapt else None  # ρ = Γ Yᵀ J* s (10)
        self._check_tau(tau, t)
        signals = {
            "e_m": e_m,
            "s": s,
            "q1d": q1d,
            "dq1d": dq1d,
            "lam_d": lam_d,
            "e_f": e_f.copy(),
            "theta_hat": theta_hat.copy(),
            "v_a": v_a,
        }
        if self._integral is not None:
            signals["force_integral"] = eta.copy()
        if self._normal is not None:
            signals["normal_feedforward"] = eta
            signals["theta_hat_normal"] = theta_n.copy()
        cache = {"rho": rho, "nominal": nom}
        if Y is not None:
            cache["Y"] = Y
        if Y_n is not None:
            cache["Y_n"] = Y_n
        return ControlOutput(tau, t, x, signals, cache)

    def derivative(self, out: ControlOutput, lam: np.ndarray) -> np.ndarray:
        """ẋ_c = [Proj(θ̂, ρ) (10)–(11); λ̃ − (1 + γ²) Λf e_f (5)] (and the extension's)."""
        lam = self.check_lambda(lam)
        sig = out.signals
        lam_tilde = force_error(sig["lam_d"], lam)
        de_f = force_filter_rate(sig["e_f"], lam_tilde, self._filter)  # (5)
        rho = out.cache["rho"]
        if self._composite is not None:  # ρ + ρ_c, z = λ̃ + kf e_f the normal prediction error
            rho = rho + self._composite.rate(out.cache["Y_n"], lam_tilde + self._kf * sig["e_f"])
        dtheta = self._zero_r if rho is None else self.projection(sig["theta_hat"], rho)
        if self._integral is not None:
            deta = self._integral.rate(sig["force_integral"], lam_tilde)
            return np.concatenate((dtheta, de_f, deta))  # [θ̂̇; ė_f; η̇]
        if self._normal is not None:  # z_n = λ̃ + kf e_f, the normal estimate's prediction error
            z_n = lam_tilde + self._kf * sig["e_f"]
            dtheta_n = self._normal.rate(sig["theta_hat_normal"], out.cache["Y_n"], z_n)
            return np.concatenate((dtheta, de_f, dtheta_n))  # [θ̂̇; ė_f; θ̂̇_n]
        return np.concatenate((dtheta, de_f))  # [θ̂̇ (10)–(11); ė_f]

    # --- analysis -----------------------------------------------------------------------------

    def lyapunov(self, out: ControlOutput, theta_true, M_r) -> float:
        """V of Lemma 1: ½ sᵀM_r s + e_mᵀPm e_m + ½ e_fᵀe_f + ½ θ̃ᵀΓ⁻¹θ̃, θ̃ = θ − θ̂.

        Args:
            out: an evaluation of :meth:`compute`.
            theta_true: the parameter vector θ with Y θ = M* u̇ + C* u + F* (known in
                simulation only).
            M_r: the *true* reduced inertia Jᵀ M J at the plant's state (see
                :func:`reduced_inertia`).

        Without adaptation the θ̃ term is constant and left out.
        """
        theta = as_vector(theta_true, self.r, "theta_true")
        M_r = np.asarray(M_r, dtype=float)
        if M_r.shape != (self.n1, self.n1):
            raise DimensionError(f"M_r must be {self.n1}×{self.n1}, got shape {M_r.shape}")
        sig = out.signals
        s, e_m, e_f = sig["s"], sig["e_m"], sig["e_f"]
        V = 0.5 * s @ M_r @ s + e_m @ self.gains.Pm @ e_m + 0.5 * e_f @ e_f
        if self.adapt:
            th = theta - sig["theta_hat"]
            V += 0.5 * th @ np.linalg.solve(self.gains.Gamma, th)
        return float(V)

    def describe(self) -> dict[str, Any]:
        """The controller's kind, sizes and reconstruction choices (for a log's metadata)."""
        g = self.gains
        return {
            "kind": self.kind,
            "n": self.n,
            "m": self.m,
            "r": self.r,
            "partition": {"q1": self._q1_idx.tolist(), "q2": self._q2_idx.tolist()},
            "options": self.options.to_dict(),
            "delta": g.delta,
            "gains": g.to_dict(),
            **self._describe_extension(),
        }

    def _describe_extension(self) -> dict[str, Any]:
        """The force extension's resolved gains (nothing for the paper's law)."""
        if self._integral is not None:
            i = self._integral
            return {"force_extension": {"kind": "integral", "ki_f": i.ki_f, "limit": i.limit}}
        if self._composite is not None:
            return {"force_extension": {"kind": "composite", "kc": self._composite.kc}}
        if self._normal is not None:
            return {"force_extension": {"kind": "normal_adaptive", "kc": self._normal.kc}}
        return {}
