"""Holonomic constraints φ(q, t) = 0: the base class, derived quantities, ready-made kinds.

* :class:`Constraint`: φ, A = ∂φ/∂q, ∂φ/∂t, drift (and Ȧ); from them the partition
  q = (q1, q2), ψ with q2 = ψ(q1, t), and the velocity map q̇ = J q̇1 + v
  (docs/theory.md#constrained-dynamics);
  :meth:`Constraint.state` computes everything at one (q, q̇, t) into a
  :class:`ConstrainedState`.
* Ready-made kinds on any robot frame: :class:`PlaneConstraint` (m = 1),
  :class:`LineConstraint` (m = 2), :class:`SphereConstraint` (m = 1),
  :class:`PointConstraint` (m = 3); in joint space :class:`JointLinearConstraint`; and
  :class:`CustomConstraint` from user callables; :class:`ExpressionConstraint` from φ written
  as text or SymPy, every derivative generated and compiled (``kind = "expression"``).
* Uncertainty: :class:`UncertainConstraint` (``nominal``, ``true``),
  :class:`AdditiveUncertainty` (φ* + Δφ), δ = sup ‖ΔJ2‖ by sampling.
* Definitions as data: :func:`load_constraint` reads ``constraints/*.toml``,
  :func:`build_constraint` builds an inline definition, :func:`check_definition` checks one
  without a robot; each kind builds itself from its table and is looked up by name in a
  :class:`ConstraintKinds` registry (:data:`KINDS`), ``kind = "python"`` included (a user's
  factory function, :class:`PythonKind`).
"""

from .constraint import Constraint, ConstraintValues
from .custom import CustomConstraint
from .definition import TableDefined
from .expression import ExpressionConstraint
from .frame_point import FrameConstraint
from .geometry import SurfaceGeometry
from .joint_space import JointLinearConstraint
from .line import LineConstraint
from .loader import (
    available_constraints,
    build_constraint,
    check_definition,
    constraint_path,
    load_constraint,
)
from .partition import Partition, choose_partition
from .plane import PlaneConstraint
from .point import PointConstraint
from .python_kind import PythonKind
from .registry import KINDS, ConstraintKinds, available_constraint_kinds
from .sphere import SphereConstraint
from .state import ConstrainedState
from .uncertainty import AdditiveUncertainty, DeltaBound, UncertainConstraint

__all__ = [
    "KINDS",
    "AdditiveUncertainty",
    "ConstrainedState",
    "Constraint",
    "ConstraintKinds",
    "ConstraintValues",
    "CustomConstraint",
    "DeltaBound",
    "ExpressionConstraint",
    "FrameConstraint",
    "JointLinearConstraint",
    "LineConstraint",
    "Partition",
    "PlaneConstraint",
    "PointConstraint",
    "PythonKind",
    "SphereConstraint",
    "SurfaceGeometry",
    "TableDefined",
    "UncertainConstraint",
    "available_constraint_kinds",
    "available_constraints",
    "build_constraint",
    "check_definition",
    "choose_partition",
    "constraint_path",
    "load_constraint",
]
