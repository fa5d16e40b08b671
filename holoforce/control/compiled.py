"""The compiled core's law (``_core.Law``) built from a Python controller, and the controller a
real robot calls on the compiled path (:func:`compile_controller`).

The C++ mirrors :class:`~holoforce.control.law.RobustAdaptiveController` and its baselines term
by term (cpp/core.hpp ``Law``; rfc/0008-performance.md, "The compiled core"): the same resolved
gains (the matrices of the controller's own GainOperators), the same parameterisation, the same
nominal constraint, the same options (``evaluate_at``, ``jacobian_at``, the projection,
``y2_norm``) and force extensions (``integral``, ``composite``, ``normal_adaptive``).

On a real robot::

    from holoforce.control.compiled import compile_controller

    fast = compile_controller(ctrl)     # ctrl: the Python controller, which stays the reference
    fast.reset()
    while running:
        tau = fast.step(Measurement(q, dq, lam), t, dt)   # one call into C++

:class:`CompiledController` is a :class:`~holoforce.control.controller.Controller` with the API
of the controller it is built from; its :meth:`~CompiledController.step` computes τ and the
forward-Euler update x_c ← x_c + dt ẋ_c in one call into the core.
"""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np

from .. import exceptions
from ..compiled import core_module, core_signal, flat_terms
from ..constraints.compiled import constraint_unsupported, core_constraint
from ..exceptions import BackendError
from ..models.paper_two_link import PaperTwoLinkParameterization
from ..robot.parameters import BaseParameterization, StandardParameterization
from .baselines import ComputedTorqueController, NoAdaptationController, NoRobustController
from .controller import Controller, ControlOutput, Measurement
from .law import SIGNAL_NAMES, RobustAdaptiveController

#: The force extensions' signals, in the order RobustAdaptiveController.compute logs them.
EXTENSION_SIGNALS = ("force_integral", "normal_feedforward", "theta_hat_normal")


def extension_signals(ctrl) -> list[tuple[str, int]]:
    """The signals a controller logs after :data:`~holoforce.control.law.SIGNAL_NAMES`, with
    their sizes: a force extension's, or the computed-torque law's ``lam_int`` (z = ∫λ̃ dt)."""
    if type(ctrl) is ComputedTorqueController:
        return [("lam_int", ctrl.m)]
    if getattr(ctrl, "force_integral", None) is not None:
        return [("force_integral", ctrl.m)]
    if getattr(ctrl, "normal_adaptation", None) is not None:
        return [("normal_feedforward", ctrl.m), ("theta_hat_normal", ctrl.r)]
    return []


#: The controllers the compiled law mirrors (exact classes: a user's subclass runs in Python).
COMPILED_LAWS = (
    RobustAdaptiveController,
    NoRobustController,
    NoAdaptationController,
    ComputedTorqueController,
)


def law_unsupported(ctrl) -> str | None:
    """Why the compiled core cannot mirror controller ``ctrl`` (None when it can)."""
    if type(ctrl) not in COMPILED_LAWS:
        return f"controller {type(ctrl).__name__}"
    reason = constraint_unsupported(ctrl.constraint, "nominal")  # the law's own φ (a user's?)
    if reason:
        return reason
    param = ctrl.parameterization
    needs_regressor = type(ctrl) is not ComputedTorqueController or ctrl.model != "robot"
    if (
        needs_regressor
        and standard_parameterization(param) is None
        and type(param) is not PaperTwoLinkParameterization
    ):
        return f"the parameterisation {type(param).__name__}"
    for what, sig in (("desired.q1", ctrl.q1d), ("desired.lambda", ctrl.lambda_d)):
        if flat_terms(sig) is None:
            return (
                f"{what} is a {type(sig).__name__} signal (compiled: constants, sinusoids, "
                "polynomials, splines, piecewise cubics and sums of them)"
            )
    return None


def standard_parameterization(param) -> tuple[StandardParameterization, list[int]] | None:
    """(the standard parameterisation, the base columns or []) of a standard or base one."""
    if type(param) is StandardParameterization:
        return param, []
    if type(param) is BaseParameterization and type(param.standard) is StandardParameterization:
        return param.standard, [int(i) for i in param.independent]
    return None


def core_law(core: ModuleType, ctrl: RobustAdaptiveController):
    """A ``_core.Law`` with the controller's resolved gains (its own GainOperators' matrices)."""
    model = ctrl.constraint.robot.model.saveToString()  # the controller's Kinematics' robot
    law = core.Law(core_constraint(core, ctrl.constraint), model)
    law.n, law.m, law.n1, law.r = ctrl.n, ctrl.m, ctrl.n1, ctrl.r
    law.jacobian_at_measured = ctrl.options.jacobian_at == "measured"
    law.evaluate_at_measured = ctrl.options.evaluate_at == "measured"
    law.q1d = core_signal(core, ctrl.q1d, ctrl.n1)
    law.lambda_d = core_signal(core, ctrl.lambda_d, ctrl.m)
    if type(ctrl) is ComputedTorqueController:
        return _computed_torque(law, ctrl)
    law.use_robust, law.adapt = bool(ctrl.use_robust), bool(ctrl.adapt)
    proj = ctrl.projection
    law.projection = proj.kind
    law.M, law.M2, law.inv_den = proj.M, proj.M_squared, proj.inverse_denominator
    robust = ctrl.robust_term
    law.coefficient, law.km, law.kf = robust.coefficient, robust.km, ctrl.kf
    law.y2_fixed = math.nan if ctrl.y2_bound_squared is None else ctrl.y2_bound_squared
    _set_force_extension(law, ctrl)
    _set_regressor(law, ctrl.parameterization)
    for name, op in (
        ("Lambda_m", ctrl.Lambda_m),
        ("K", ctrl.K),
        ("Gamma", ctrl.Gamma),
        ("two_Pm", robust.two_Pm),
        ("filter", ctrl.filter_gain),
    ):
        law.set_gain(name, op.matrix)
    return law


def _set_regressor(law, param) -> None:
    """The parameterisation's regressor Y: Pinocchio's (standard, base) or the paper's, with
    its Coulomb columns' band ε."""
    standard = standard_parameterization(param)
    if standard is not None:  # Pinocchio's regressor of the model it was built on
        std, columns = standard
        law.set_standard(std.model.saveToString(), std.friction, std.armature, columns)
        law.coulomb_band = std.coulomb_band
    else:
        law.kappa, law.g = param.kappa, param.g
        law.coulomb_band = param.coulomb_band


def _computed_torque(law, ctrl: ComputedTorqueController):
    """The computed-torque law (baselines.py): M*, h* (or Y θ̂(0)), Λm, Kp, Kd, ki."""
    g = ctrl.gains
    law.computed_torque = True
    law.set_robot(ctrl.robot.model.saveToString())
    if ctrl.model == "parameterization":
        law.ct_regressor = True
        _set_regressor(law, ctrl.parameterization)
    for name, matrix in (("Lambda_m", g.Lambda_m), ("Kp", g.Kp), ("Kd", g.Kd)):
        law.set_gain(name, np.asarray(matrix, dtype=float))
    law.ki, law.theta0 = float(g.ki), np.asarray(g.theta0, dtype=float)
    return law


def _set_force_extension(law, ctrl: RobustAdaptiveController) -> None:
    """The force extension's kind and resolved gains (law.py ``_force_extension``)."""
    integral, composite, normal = (
        ctrl.force_integral,
        ctrl.composite_adaptation,
        ctrl.normal_adaptation,
    )
    if integral is not None:
        law.force_extension, law.ki_f = "integral", integral.ki_f
        law.int_M2, law.int_inv_den = integral.clamp.M_squared, integral.clamp.inverse_denominator
    elif composite is not None:
        law.force_extension, law.kc = "composite", composite.kc
    elif normal is not None:
        law.force_extension, law.kc = "normal_adaptive", normal.kc
    # else "none": also "composite" without adaptation (law.py leaves the term out)


# --- the controller a real robot calls ---------------------------------------------------------


def compile_controller(ctrl: RobustAdaptiveController) -> CompiledController:
    """The compiled counterpart of the Python controller ``ctrl`` (which stays the reference).

    Raises:
        BackendError: the compiled core is not built (or was built against another Pinocchio),
            or it cannot mirror this controller; the message names the reason
            (:func:`law_unsupported`).
    """
    return CompiledController(ctrl)


def _core_error(core: ModuleType, exc: Exception) -> Exception:
    """The Python exception of a ``_core.CoreError`` (its first argument names the class)."""
    kind, message = exc.args if len(exc.args) == 2 else ("ControlError", str(exc))
    if kind == "LinAlgError":
        return np.linalg.LinAlgError(message)
    cls = getattr(exceptions, kind, None)
    if not (isinstance(cls, type) and issubclass(cls, exceptions.HoloforceError)):
        cls = exceptions.ControlError
    return cls(message)


class CompiledController(Controller):
    """A :class:`RobustAdaptiveController` (or baseline) evaluated by the compiled core.

    The same API and the same numbers (to round-off) as ``reference``, the Python controller it
    is built from: :meth:`initial_state`, :meth:`compute` (a ControlOutput with the same
    signals, in the same order), :meth:`derivative`, :meth:`state_labels`, and the stand-alone
    :meth:`reset`, :meth:`step`, :attr:`state`. Inputs are checked by the reference's checks, so
    bad input raises the same exceptions; an error inside the core (no ψ*(q1, t), a torque that
    is not finite) raises the exception class the Python path raises there.

    Its state (x_c, the last evaluation) and the core's scratch buffers are its own: one
    object serves one control loop. Every call into the core holds the GIL, so calls from
    several threads are serialised, never interleaved.

    Args:
        reference: the Python controller (its resolved gains, options and signals are copied;
            later changes to it are not seen).

    Raises:
        BackendError: the compiled core is unavailable or cannot mirror ``reference``.
    """

    def __init__(self, reference: RobustAdaptiveController) -> None:
        core, reason = core_module()
        if core is None:
            raise BackendError(f"no compiled controller: {reason}")
        if not isinstance(reference, Controller):
            raise BackendError(f"no compiled controller: {reference!r} is not a Controller")
        why = law_unsupported(reference)
        if why:
            raise BackendError(f"no compiled controller: the core cannot mirror {why}")
        self._core = core
        self.reference = reference
        self._law = core_law(core, reference)
        self.state_size = int(self._law.state_size)
        assert self.state_size == reference.state_size
        self.kind = reference.kind
        self.n, self.m, self.r = reference.n, reference.m, reference.r
        self._extension = extension_signals(reference)
        self._last = None

    def __repr__(self) -> str:
        return f"CompiledController({self.reference!r})"

    def initial_state(self) -> np.ndarray:
        """x_c(t0), the reference's."""
        return self.reference.initial_state()

    def state_labels(self) -> list[str]:
        return self.reference.state_labels()

    def _output(self, core_out, x: np.ndarray) -> ControlOutput:
        """The ControlOutput of a core evaluation: the reference's signals, in its order."""
        d = core_out.signals()
        signals = {k: d[k] for k in SIGNAL_NAMES}
        for k, _ in self._extension:
            signals[k] = d[k]
        cache = {"rho": d.get("rho"), "core": core_out}
        if "Y_n" in d:
            cache["Y_n"] = d["Y_n"]
        return ControlOutput(d["tau"], d["t"], x, signals, cache)

    def compute(self, t: float, q: np.ndarray, dq: np.ndarray, x: np.ndarray) -> ControlOutput:
        """τ of (9) and the logged signals at (t, q, q̇, x_c), computed by the core."""
        ref = self.reference
        t = float(t)
        x = ref.check_x(x)
        q, dq = ref.check_q_dq(q, dq)
        try:
            out = self._law.evaluate(t, q, dq, x)
        except self._core.CoreError as exc:
            raise _core_error(self._core, exc) from None
        return self._output(out, x)

    def derivative(self, out: ControlOutput, lam: np.ndarray) -> np.ndarray:
        """ẋ_c of an evaluation by :meth:`compute` and the measured λ."""
        lam = self.reference.check_lambda(lam)
        core_out = out.cache.get("core") if isinstance(out.cache, dict) else None
        if core_out is None:
            raise exceptions.ControlError(
                "CompiledController.derivative needs an output of its own compute()"
            )
        try:
            return self._law.rate(core_out, lam)
        except self._core.CoreError as exc:
            raise _core_error(self._core, exc) from None

    def step(self, measurement: Measurement, t: float, dt: float) -> np.ndarray:
        """One control period in one call into the core: τ, then x_c ← x_c + dt ẋ_c."""
        if not hasattr(self, "_x"):
            self.reset()
        x, t, dt = self._x, float(t), float(dt)
        q, dq, lam = measurement.q, measurement.dq, measurement.lam
        try:
            try:  # sizes and finiteness checked in C++ (None: one failed)
                result = self._law.step_checked(t, q, dq, x, lam, dt)
            except TypeError:  # not convertible to float vectors
                result = None
            if result is None:  # the reference's checks raise its exception classes
                ref = self.reference
                q, dq = ref.check_q_dq(q, dq)
                lam, x = ref.check_lambda(lam), ref.check_x(x)
                result = self._law.step(t, q, dq, x, lam, dt)
        except self._core.CoreError as exc:
            raise _core_error(self._core, exc) from None
        tau, x_next, out = result
        self._last = (out, x)
        self._x = x_next
        return tau

    @property
    def last_output(self) -> ControlOutput | None:
        """The evaluation of the last :meth:`step` (built on access; None before the first)."""
        if self._last is None:
            return None
        return self._output(*self._last)
