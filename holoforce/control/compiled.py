"""The compiled core's law (``_core.Law``) built from a Python controller, and the controller a
real robot calls on the compiled path (:func:`compile_controller`).

The C++ mirrors :class:`~holoforce.control.law.RobustAdaptiveController` and its baselines
(cpp/law.hpp; rfc/0008-performance.md): it is built from the law's records — ``[controller]``,
the resolved ``[controller.gains]`` and ``[controller.options]``, every field by name
(:func:`law_record`) — and derives its constants (2 Pm, (1 + γ²) Λf, ¼ kθ δ², the projection's
bounds) itself; plus the parameterisation's regressor, the nominal constraint and the
references. A field or value the core does not know is a reason, by name
(:func:`law_fields_unsupported`).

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

import dataclasses
import math
from types import ModuleType

import numpy as np

from .. import exceptions
from ..compiled import core_module, core_signal, core_struct, flat_terms, unknown_to_core
from ..constraints.compiled import constraint_unsupported, core_constraint
from ..exceptions import BackendError
from ..models.paper_two_link import PaperTwoLinkParameterization
from ..robot.parameters import BaseParameterization, StandardParameterization
from .baselines import ComputedTorqueController, NoAdaptationController, NoRobustController
from .controller import Controller, ControlOutput, Measurement
from .gains import Gains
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
    core, _ = core_module()
    return None if core is None else law_fields_unsupported(core, ctrl)


def standard_parameterization(param) -> tuple[StandardParameterization, list[int]] | None:
    """(the standard parameterisation, the base columns or []) of a standard or base one."""
    if type(param) is StandardParameterization:
        return param, []
    if type(param) is BaseParameterization and type(param.standard) is StandardParameterization:
        return param.standard, [int(i) for i in param.independent]
    return None


def law_record(ctrl) -> dict[str, dict]:
    """The law's records as mappings, by part: ``controller`` (kind, the computed-torque
    model), ``gains`` (the resolved :class:`~holoforce.control.gains.Gains`, every field, with
    the law's own resolution of ki_f, integral_limit and kc) and ``options`` (its
    :class:`~holoforce.control.options.LawOptions`, every field)."""
    g = ctrl.gains
    gains = {name: getattr(g, name) for name in Gains.field_names()}
    integral = getattr(ctrl, "force_integral", None)
    extension = getattr(ctrl, "composite_adaptation", None) or getattr(
        ctrl, "normal_adaptation", None
    )
    gains["ki_f"] = math.nan if integral is None else integral.ki_f
    gains["integral_limit"] = math.nan if integral is None else integral.limit
    gains["kc"] = math.nan if extension is None else extension.kc
    return {
        "controller": {"kind": ctrl.kind, "model": getattr(ctrl, "model", "robot")},
        "gains": gains,
        "options": dataclasses.asdict(ctrl.options),
    }


#: The core's struct of each part of :func:`law_record`, and the scenario key it is read from.
LAW_PARTS = {
    "controller": ("ControllerParams", "controller"),
    "gains": ("LawGains", "controller.gains"),
    "options": ("LawOptions", "controller.options"),
}


def law_fields_unsupported(core: ModuleType, ctrl) -> str | None:
    """A field or enumerated value of the law's records the core does not know, by name."""
    record = law_record(ctrl)
    for part, (cls, label) in LAW_PARTS.items():
        reason = unknown_to_core(getattr(core, cls), record[part], label)
        if reason:
            return reason
    return None


def regressor_record(core: ModuleType, param) -> tuple[str, dict, str | None]:
    """(the core's regressor struct, its mapping, the standard regressor's model text) of a
    parameterisation: Pinocchio's (standard, base: its base ``columns``) or the paper's, its
    values read by the struct's field names."""
    standard = standard_parameterization(param)
    if standard is None:
        cls = "PaperRegressorParams"
        return cls, {name: getattr(param, name) for name in getattr(core, cls).fields()}, None
    std, columns = standard
    cls = "StandardRegressorParams"
    values = {
        name: columns if name == "columns" else getattr(std, name)
        for name in getattr(core, cls).fields()
    }
    return cls, values, std.model.saveToString()


def core_law(core: ModuleType, ctrl: RobustAdaptiveController):
    """A ``_core.Law`` of the controller's records (its resolved gains and options), its
    regressor, nominal constraint and references."""
    record = law_record(ctrl)
    parts = {part: core_struct(getattr(core, cls), record[part]) for part, (cls, _) in
             LAW_PARTS.items()}  # fmt: skip
    ct = type(ctrl) is ComputedTorqueController
    regressor = None
    if not ct or ctrl.model == "parameterization":
        cls, values, model_text = regressor_record(core, ctrl.parameterization)
        regressor = core.Regressor(core_struct(getattr(core, cls), values), model_text)
    return core.Law(
        core_constraint(core, ctrl.constraint),
        ctrl.constraint.robot.model.saveToString(),  # the controller's Kinematics' robot
        parts["controller"], parts["gains"], parts["options"], regressor,
        core_signal(core, ctrl.q1d, ctrl.n1), core_signal(core, ctrl.lambda_d, ctrl.m),
        ctrl.robot.model.saveToString() if ct else None,
    )  # fmt: skip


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
