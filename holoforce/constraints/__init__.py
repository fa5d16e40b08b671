"""Holonomic constraints φ(q, t) = 0: the base class, derived quantities, ready-made kinds.

* :class:`Constraint`: φ, A = ∂φ/∂q, ∂φ/∂t, drift (and Ȧ); from them the partition
  q = (q1, q2), ψ with q2 = ψ(q1, t), and the velocity map q̇ = J q̇1 + v (PAPER_MATH.md §1);
  :meth:`Constraint.state` computes everything at one (q, q̇, t) into a
  :class:`ConstrainedState`.
* Ready-made kinds on any robot frame: :class:`PlaneConstraint` (m = 1),
  :class:`LineConstraint` (m = 2), :class:`SphereConstraint` (m = 1),
  :class:`PointConstraint` (m = 3); in joint space :class:`JointLinearConstraint`; and
  :class:`CustomConstraint` from user callables.
* Uncertainty: :class:`UncertainConstraint` (``nominal``, ``true``),
  :class:`AdditiveUncertainty` (φ* + Δφ), δ = sup ‖ΔJ2‖ by sampling.
* Definitions as data: :func:`load_constraint` reads ``constraints/*.toml``.
"""

from .constraint import Constraint, ConstraintValues
from .custom import CustomConstraint
from .frame_point import FrameConstraint
from .geometry import SurfaceGeometry
from .joint_space import JointLinearConstraint
from .line import LineConstraint
from .loader import available_constraints, build_constraint, constraint_path, load_constraint
from .partition import Partition, choose_partition
from .plane import PlaneConstraint
from .point import PointConstraint
from .sphere import SphereConstraint
from .state import ConstrainedState
from .uncertainty import AdditiveUncertainty, DeltaBound, UncertainConstraint

__all__ = [
    "AdditiveUncertainty",
    "ConstrainedState",
    "Constraint",
    "ConstraintValues",
    "CustomConstraint",
    "DeltaBound",
    "FrameConstraint",
    "JointLinearConstraint",
    "LineConstraint",
    "Partition",
    "PlaneConstraint",
    "PointConstraint",
    "SphereConstraint",
    "SurfaceGeometry",
    "UncertainConstraint",
    "available_constraints",
    "build_constraint",
    "choose_partition",
    "constraint_path",
    "load_constraint",
]
