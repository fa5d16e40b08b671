"""The compiled core's constraint (``_core.Constraint``) built from a Python constraint kind.

The C++ mirrors :class:`~holoforce.constraints.frame_point.FrameConstraint` and its kinds term
by term (cpp/core.hpp ``Constraint``; rfc/0008-performance.md, "The compiled core"); the
expression kind passes the C addresses of its generated derivative functions
(cpp/kind_expression.cpp, rfc/0016-expression-kind.md).
"""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np

from ..compiled import core_module, core_signal, flat_terms
from .expression import ExpressionConstraint
from .frame_point import FrameConstraint
from .line import LineConstraint
from .plane import PlaneConstraint
from .point import PointConstraint
from .sphere import SphereConstraint

#: The constraint kinds the compiled core mirrors (exact classes: a user's subclass is Python).
COMPILED_KINDS = (
    PlaneConstraint, LineConstraint, SphereConstraint, PointConstraint, ExpressionConstraint
)  # fmt: skip


def constraint_unsupported(c, label: str) -> str | None:
    """Why the compiled core cannot mirror constraint ``c`` (None when it can); ``label`` says
    which one it is ("nominal", "true") in the reason."""
    if type(c) not in COMPILED_KINDS:
        kinds = ", ".join(repr(k.kind) for k in COMPILED_KINDS)
        return f"the {label} constraint kind {type(c).__name__} (compiled: {kinds})"
    if type(c) is ExpressionConstraint:
        core, _ = core_module()
        if core is not None and not hasattr(core.Constraint, "set_expression"):
            return (
                f"the {label} expression constraint: the compiled core predates the expression "
                "kind (reinstall holoforce to rebuild it)"
            )
        if c.functions.addresses() is None:
            return f"the {label} expression constraint's derivatives are not compiled: " + (
                c.functions.reason
            )
        return None
    if c.motion is not None and flat_terms(c.motion.signal) is None:
        return f"the {label} constraint's motion signal {type(c.motion.signal).__name__}"
    return None


def core_constraint(core: ModuleType, c: FrameConstraint):
    """A ``_core.Constraint`` with the kind's parameters and the robot's serialised model."""
    cc = core.Constraint(c.robot.model.saveToString())
    cc.name, cc.kind, cc.m = c.name, c.kind, c.m
    part = c.partition
    cc.q1, cc.q2 = part.q1.tolist(), part.q2.tolist()
    cc.frame_id = c.frame_id
    cc.local_point = np.asarray(c.local_point, dtype=float)
    cc.has_offset = c.has_offset
    cc.max_condition, cc.newton_tol = c.max_condition, c.newton_tol
    cc.newton_max_iter = c.newton_max_iter
    cc.curvature_bound = math.nan if c.curvature_bound is None else float(c.curvature_bound)
    if type(c) is PlaneConstraint:
        cc.normal, cc.offset = np.asarray(c.normal, dtype=float), float(c.offset)
    elif type(c) is LineConstraint:  # G = Nᵀ (2×3), h = Nᵀ (p − c_m) − Nᵀ c
        cc.normals_t = np.ascontiguousarray(np.asarray(c.normals, dtype=float).T)
        cc.line_offsets = np.asarray(c.normal_offsets, dtype=float)
    elif type(c) is SphereConstraint:
        cc.center, cc.radius = np.asarray(c.center, dtype=float), float(c.radius)
    elif type(c) is ExpressionConstraint:  # cpp/kind_expression.cpp
        values, rates = c.functions.addresses()
        theta = np.asarray(c._buf["th"], dtype=float)
        cc.set_expression(values, rates, c.functions.size, list(c._frame_ids), c._uses_q, theta)
        return cc
    else:
        cc.point = np.asarray(c.point, dtype=float)
    cc.moving = c.motion is not None
    if c.motion is not None:
        cc.motion = core_signal(core, c.motion.signal, c.motion.size)
    return cc
