"""The compiled core's constraint (``_core.Constraint``) built from a Python constraint kind.

The C++ mirrors :class:`~holoforce.constraints.frame_point.FrameConstraint` and its kinds term
by term (cpp/core.hpp ``Constraint``; rfc/0008-performance.md, "The compiled core").
"""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np

from ..compiled import core_signal, flat_terms
from .plane import PlaneConstraint

#: The constraint kinds the compiled core mirrors (exact classes: a user's subclass is Python).
COMPILED_KINDS = (PlaneConstraint,)


def constraint_unsupported(c, label: str) -> str | None:
    """Why the compiled core cannot mirror constraint ``c`` (None when it can); ``label`` says
    which one it is ("nominal", "true") in the reason."""
    if type(c) not in COMPILED_KINDS:
        return f"the {label} constraint kind {type(c).__name__} (only 'plane' is compiled)"
    if c.motion is not None and flat_terms(c.motion.signal) is None:
        return f"the {label} constraint's motion signal {type(c.motion.signal).__name__}"
    return None


def core_constraint(core: ModuleType, c: PlaneConstraint):
    """A ``_core.Constraint`` with the plane's parameters and the robot's serialised model."""
    cc = core.Constraint(c.robot.model.saveToString())
    cc.name, cc.kind, cc.m = c.name, c.kind, c.m
    part = c.partition
    cc.q1, cc.q2 = part.q1.tolist(), part.q2.tolist()
    cc.frame_id = c.frame_id
    cc.local_point = np.asarray(c.local_point, dtype=float)
    cc.has_offset = bool(c._has_offset)
    cc.max_condition, cc.newton_tol = c.max_condition, c.newton_tol
    cc.newton_max_iter = c.newton_max_iter
    cc.curvature_bound = math.nan if c.curvature_bound is None else float(c.curvature_bound)
    cc.normal, cc.offset = np.asarray(c.normal, dtype=float), float(c.offset)
    cc.moving = c.motion is not None
    if c.motion is not None:
        cc.motion = core_signal(core, c.motion.signal, 1)
    return cc
