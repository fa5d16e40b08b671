"""The compiled core's law (``_core.Law``) built from a Python controller.

The C++ mirrors :class:`~holoforce.control.law.RobustAdaptiveController` and its baselines term
by term (cpp/core.hpp ``Law``; rfc/0008-performance.md, "The compiled core"): the same resolved
gains (the matrices of the controller's own GainOperators), the same parameterisation, the same
nominal constraint.
"""

from __future__ import annotations

import math
from types import ModuleType

from ..compiled import core_signal, flat_terms
from ..constraints.compiled import core_constraint
from ..models.paper_two_link import PaperTwoLinkParameterization
from ..robot.parameters import BaseParameterization, StandardParameterization
from .baselines import NoAdaptationController, NoRobustController
from .law import RobustAdaptiveController

#: The controllers the compiled law mirrors (exact classes: a user's subclass runs in Python).
COMPILED_LAWS = (RobustAdaptiveController, NoRobustController, NoAdaptationController)


def law_unsupported(ctrl) -> str | None:
    """Why the compiled core cannot mirror controller ``ctrl`` (None when it can)."""
    checks = (
        (
            ctrl.options.force_extension != "none",
            f"controller.force_extension = {ctrl.options.force_extension!r}",
        ),
        (
            ctrl.options.evaluate_at != "measured",
            f"controller.options.evaluate_at = {ctrl.options.evaluate_at!r}",
        ),
        (
            standard_parameterization(ctrl.parameterization) is None
            and type(ctrl.parameterization) is not PaperTwoLinkParameterization,
            f"the parameterisation {type(ctrl.parameterization).__name__}",
        ),
        (type(ctrl) not in COMPILED_LAWS, f"controller {type(ctrl).__name__}"),
    )
    for failed, reason in checks:
        if failed:
            return reason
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
    law.use_robust, law.adapt = bool(ctrl.use_robust), bool(ctrl.adapt)
    law.jacobian_at_measured = ctrl.options.jacobian_at == "measured"
    proj = ctrl.projection
    law.projection = proj.kind
    law.M, law.M2, law.inv_den = proj.M, proj._M2, proj._inv_den
    law.coefficient, law.km, law.kf = ctrl._robust.coefficient, ctrl._robust.km, ctrl._kf
    law.y2_fixed = math.nan if ctrl._y2_fixed is None else ctrl._y2_fixed
    param = ctrl.parameterization
    standard = standard_parameterization(param)
    if standard is not None:  # Pinocchio's regressor of the model it was built on
        std, columns = standard
        law.set_standard(std.model.saveToString(), std.friction, std.armature, columns)
    else:
        law.kappa, law.g = param.kappa, param.g
    for name, op in (
        ("Lambda_m", ctrl._Lm),
        ("K", ctrl._K),
        ("Gamma", ctrl._Gamma),
        ("two_Pm", ctrl._robust.two_Pm),
        ("filter", ctrl._filter),
    ):
        law.set_gain(name, op.matrix)
    law.q1d = core_signal(core, ctrl.q1d, ctrl.n1)
    law.lambda_d = core_signal(core, ctrl.lambda_d, ctrl.m)
    return law
