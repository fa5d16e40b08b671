"""Control: the paper's robust adaptive motion/force law, its baselines and its gain design.

* :class:`RobustAdaptiveController` — the law (9), (10)–(11), (13), (5) of Chiu, Lian & Wu,
  generic in n and m, on the nominal model and nominal constraint only;
* baselines :class:`NoRobustController`, :class:`NoAdaptationController`,
  :class:`ComputedTorqueController`, all built by name with :func:`make_controller`;
* :class:`Gains` (validated) and :class:`LawOptions` (the reconstruction choices);
* :func:`design_gains` (LMI (22) with cvxpy), :func:`certified_gamma`,
  :func:`check_conditions` and :func:`estimate_bounds` (k̄, d̄3 by sampling).
"""

from .baselines import ComputedTorqueController, NoAdaptationController, NoRobustController
from .bounds import BoundEstimate, RegressorDynamics, RobotDynamics, estimate_bounds
from .controller import Controller, ControlOutput, Measurement
from .design import (
    Certification,
    Condition,
    DesignResult,
    certified_gamma,
    certify,
    check_conditions,
    design_gains,
    lmi_matrix,
)
from .errors import TrackingErrors, force_error, motion_errors
from .factory import CONTROLLER_KINDS, make_controller
from .force_filter import filter_gain, force_filter_rate, force_filter_static_gain
from .gains import Gains
from .law import SIGNAL_NAMES, RobustAdaptiveController, reduced_inertia
from .options import LawOptions
from .projection import PROJECTIONS, Projection, pomet_praly, simplified_projection
from .robust import robust_term, y2_norm_squared

__all__ = [
    "CONTROLLER_KINDS",
    "PROJECTIONS",
    "SIGNAL_NAMES",
    "BoundEstimate",
    "Certification",
    "ComputedTorqueController",
    "Condition",
    "ControlOutput",
    "Controller",
    "DesignResult",
    "Gains",
    "LawOptions",
    "Measurement",
    "NoAdaptationController",
    "NoRobustController",
    "Projection",
    "RegressorDynamics",
    "RobotDynamics",
    "RobustAdaptiveController",
    "TrackingErrors",
    "certified_gamma",
    "certify",
    "check_conditions",
    "design_gains",
    "estimate_bounds",
    "filter_gain",
    "force_error",
    "force_filter_rate",
    "force_filter_static_gain",
    "lmi_matrix",
    "make_controller",
    "motion_errors",
    "pomet_praly",
    "reduced_inertia",
    "robust_term",
    "simplified_projection",
    "y2_norm_squared",
]
