"""The compiled core's constraint (``_core.Constraint``) built from a Python constraint kind.

The C++ mirrors :class:`~holoforce.constraints.frame_point.FrameConstraint` and its kinds
(cpp/constraint.hpp, one file per kind in cpp/kinds/; rfc/0008-performance.md). Each side lists
its fields once: :func:`constraint_record` reads the frame point's values by the names of the
core's ``_core.ConstraintParams`` and the kind's record (:func:`kind_record`: the kind's
``RECORD_FIELDS``), and the core builds its structs from those mappings. A record field the
core's kind struct (``_core.KINDS[kind]``) does not list sends the run to Python, by name
(:func:`constraint_unsupported`), never to the compiled path without it. The expression kind
passes the C addresses of its generated derivative functions (cpp/kinds/expression.hpp,
rfc/0019-expression-kind.md).
"""

from __future__ import annotations

from types import ModuleType

from ..compiled import core_module, core_signal, core_struct, flat_terms, unknown_to_core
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
    core, _ = core_module()
    if core is not None and c.kind not in core.KINDS:
        return (
            f"the {label} constraint kind {c.kind!r}: this compiled core predates it "
            "(reinstall holoforce to rebuild it)"
        )
    if type(c) is ExpressionConstraint:  # no motion: t is in φ itself
        if c.functions.addresses() is None:
            return f"the {label} expression constraint's derivatives are not compiled: " + (
                c.functions.reason
            )
    elif c.motion is not None and flat_terms(c.motion.signal) is None:
        return f"the {label} constraint's motion signal {type(c.motion.signal).__name__}"
    if core is None:
        return None
    return unknown_to_core(core.KINDS[c.kind], kind_record(c), f"constraint.{label}.{c.kind}")


#: The FrameConstraint values that are not attributes of the same name.
_SPECIAL = {
    "q1": lambda core, c: c.partition.q1.tolist(),
    "q2": lambda core, c: c.partition.q2.tolist(),
    "motion": lambda core, c: (  # (the expression kind has none: t is in φ)
        None
        if getattr(c, "motion", None) is None
        else core_signal(core, c.motion.signal, c.motion.size)
    ),
}


#: The kinds' record values that are not attributes of the same name: the expression kind's
#: generated functions (their C addresses, codegen.DerivativeFunctions.addresses, and input
#: size; its m, frame_ids, uses_q and theta are its RECORD_FIELDS).
_KIND_SPECIAL = {
    "expression": {
        "values_address": lambda c: c.functions.addresses()[0],
        "rates_address": lambda c: c.functions.addresses()[1],
        "inputs": lambda c: c.functions.size,
    },
}


def kind_record(c: FrameConstraint) -> dict:
    """The kind's record of ``c``: its ``RECORD_FIELDS`` by name, and (the expression kind) its
    generated functions, :data:`_KIND_SPECIAL`."""
    special = _KIND_SPECIAL.get(c.kind, {})
    return {
        **{name: getattr(c, name) for name in getattr(type(c), "RECORD_FIELDS", ())},
        **{name: value(c) for name, value in special.items()},
    }


def constraint_record(core: ModuleType, c: FrameConstraint) -> tuple[dict, dict]:
    """(the frame point's fields, by the core's field names; the kind's record)."""
    common = {
        name: _SPECIAL[name](core, c) if name in _SPECIAL else getattr(c, name)
        for name in core.ConstraintParams.fields()
    }
    return common, kind_record(c)


def core_constraint(core: ModuleType, c: FrameConstraint):
    """A ``_core.Constraint`` with the kind's parameters and the robot's serialised model."""
    common, kind = constraint_record(core, c)
    return core.Constraint(
        c.robot.model.saveToString(),
        core_struct(core.ConstraintParams, common),
        core_struct(core.KINDS[c.kind], kind),
    )
