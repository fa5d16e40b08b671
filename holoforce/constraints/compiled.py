"""The compiled core's constraint (``_core.Constraint``) built from a Python constraint kind.

The C++ mirrors :class:`~holoforce.constraints.frame_point.FrameConstraint` and its kinds
(cpp/constraint.hpp, one file per kind in cpp/kinds/; rfc/0008-performance.md). Each side lists
its fields once: :func:`constraint_record` reads the Python constraint's values by the names of
the core's field lists (``_core.ConstraintParams``, ``_core.KINDS[kind]``), and the core builds
its structs from those mappings.
"""

from __future__ import annotations

from types import ModuleType

from ..compiled import core_signal, core_struct, flat_terms
from .frame_point import FrameConstraint
from .line import LineConstraint
from .plane import PlaneConstraint
from .point import PointConstraint
from .sphere import SphereConstraint

#: The constraint kinds the compiled core mirrors (exact classes: a user's subclass is Python).
COMPILED_KINDS = (PlaneConstraint, LineConstraint, SphereConstraint, PointConstraint)


def constraint_unsupported(c, label: str) -> str | None:
    """Why the compiled core cannot mirror constraint ``c`` (None when it can); ``label`` says
    which one it is ("nominal", "true") in the reason."""
    if type(c) not in COMPILED_KINDS:
        kinds = ", ".join(repr(k.kind) for k in COMPILED_KINDS)
        return f"the {label} constraint kind {type(c).__name__} (compiled: {kinds})"
    if c.motion is not None and flat_terms(c.motion.signal) is None:
        return f"the {label} constraint's motion signal {type(c.motion.signal).__name__}"
    return None


#: The FrameConstraint values that are not attributes of the same name.
_SPECIAL = {
    "q1": lambda core, c: c.partition.q1.tolist(),
    "q2": lambda core, c: c.partition.q2.tolist(),
    "motion": lambda core, c: (
        None if c.motion is None else core_signal(core, c.motion.signal, c.motion.size)
    ),
}


def constraint_record(core: ModuleType, c: FrameConstraint) -> tuple[dict, dict]:
    """(the frame point's fields, the kind's fields) of ``c``, by the core's field names."""
    common = {
        name: _SPECIAL[name](core, c) if name in _SPECIAL else getattr(c, name)
        for name in core.ConstraintParams.fields()
    }
    kind = {name: getattr(c, name) for name in core.KINDS[c.kind].fields()}
    return common, kind


def core_constraint(core: ModuleType, c: FrameConstraint):
    """A ``_core.Constraint`` with the kind's parameters and the robot's serialised model."""
    common, kind = constraint_record(core, c)
    return core.Constraint(
        c.robot.model.saveToString(),
        core_struct(core.ConstraintParams, common),
        core_struct(core.KINDS[c.kind], kind),
    )
