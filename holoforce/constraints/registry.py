"""The constraint kinds a definition table may name: ``kind = "plane"`` → PlaneConstraint.

A :class:`ConstraintKinds` maps each kind's name to its class. A class qualifies when it has
a ``kind`` name and the two class methods of the table protocol
(:mod:`holoforce.constraints.definition`): ``check_table`` (robot-free check, normalised copy)
and ``from_table`` (the :class:`~holoforce.constraints.uncertainty.UncertainConstraint` on a
robot). :data:`KINDS` holds the built-in kinds; :func:`~holoforce.constraints.loader.
build_constraint` and :func:`~holoforce.constraints.loader.check_definition` take another
registry (``kinds=``), e.g. a copy with a kind of one's own::

    kinds = KINDS.copy()
    kinds.register(MyTorusConstraint)         # MyTorusConstraint.kind == "torus"
    build_constraint({"kind": "torus", ...}, robot, kinds=kinds)
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

from ..exceptions import ConstraintDefinitionError, format_choices
from .expression import ExpressionConstraint
from .joint_space import JointLinearConstraint
from .line import LineConstraint
from .plane import PlaneConstraint
from .point import PointConstraint
from .python_kind import PythonKind
from .sphere import SphereConstraint

_PROTOCOL = ("check_table", "from_table", "normalised")


class ConstraintKinds:
    """A registry of constraint kinds: name → class.

    Args:
        kinds: classes to register (each with a ``kind`` name).
    """

    def __init__(self, kinds: Iterable[type] = ()) -> None:
        self._kinds: dict[str, type] = {}
        for cls in kinds:
            self.register(cls)

    def register(self, cls: type, name: str | None = None) -> type:
        """Add ``cls`` under ``name`` (default: ``cls.kind``); returns ``cls`` (a decorator).

        Raises:
            ConstraintDefinitionError: no name, a name already taken, or a class without the
                table protocol (``check_table``, ``from_table``, ``normalised``).
        """
        name = getattr(cls, "kind", "") if name is None else name
        if not isinstance(name, str) or not name.isidentifier():
            raise ConstraintDefinitionError(
                f"a constraint kind needs a name (an identifier, e.g. kind = 'torus'), got "
                f"{name!r} for {cls!r}"
            )
        missing = [m for m in _PROTOCOL if not callable(getattr(cls, m, None))]
        if missing:
            raise ConstraintDefinitionError(
                f"constraint kind {name!r}: {cls!r} lacks the class method(s) {missing} of a "
                "kind (subclass holoforce.constraints.definition.TableDefined)"
            )
        if name in self._kinds and self._kinds[name] is not cls:
            raise ConstraintDefinitionError(
                f"constraint kind {name!r} is already registered (as {self._kinds[name]!r})"
            )
        self._kinds[name] = cls
        return cls

    def get(self, name: str, source: str = "<dict>") -> type:
        """The class of kind ``name``; an unknown name lists the valid kinds."""
        try:
            return self._kinds[name]
        except KeyError:
            raise ConstraintDefinitionError(
                f"{source}: key 'kind': expected one of the valid kinds "
                f"{format_choices(self.names())}, got {name!r}"
            ) from None

    def names(self) -> list[str]:
        """The registered kind names, in registration order."""
        return list(self._kinds)

    def copy(self) -> ConstraintKinds:
        """An independent registry with the same kinds (to add one's own to)."""
        other = ConstraintKinds()
        other._kinds = dict(self._kinds)
        return other

    def __contains__(self, name: object) -> bool:
        return name in self._kinds

    def __iter__(self) -> Iterator[str]:
        return iter(self._kinds)

    def __repr__(self) -> str:
        return f"ConstraintKinds({self.names()})"


#: The built-in kinds (copy it to add one's own: ``KINDS.copy().register(cls)``).
KINDS = ConstraintKinds(
    [
        PlaneConstraint,
        LineConstraint,
        SphereConstraint,
        PointConstraint,
        JointLinearConstraint,
        PythonKind,
        ExpressionConstraint,
    ]
)


def available_constraint_kinds(kinds: ConstraintKinds | None = None) -> list[str]:
    """The kind names a definition may use (of :data:`KINDS` by default)."""
    return (KINDS if kinds is None else kinds).names()
