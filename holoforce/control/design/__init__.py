"""Gain design by the LMI of Lemma 2, eq. (22): analysis, synthesis and their tables.

* :mod:`.analysis`: the matrix P of (22), the conditions (14)–(16), the certified γ;
* :mod:`.synthesis`: :func:`design_gains` (K, Pm, Λf from LMI (22) with cvxpy);
* :mod:`.tables`: the text table of a design beside given gains.
"""

from .analysis import (
    BLOCK_NAMES,
    DESIGNED,
    PD_FLOOR,
    Certification,
    Condition,
    certified_gamma,
    certify,
    check_conditions,
    criterion_weight,
    lmi_blocks,
    lmi_matrix,
)
from .synthesis import (
    OBJECTIVES,
    SOLVER_BUFFER,
    SOLVERS,
    DesignResult,
    design_for_gains,
    design_gains,
)
from .tables import compact, design_table

__all__ = [
    "BLOCK_NAMES",
    "DESIGNED",
    "OBJECTIVES",
    "PD_FLOOR",
    "SOLVERS",
    "SOLVER_BUFFER",
    "Certification",
    "Condition",
    "DesignResult",
    "certified_gamma",
    "certify",
    "check_conditions",
    "compact",
    "criterion_weight",
    "design_for_gains",
    "design_gains",
    "design_table",
    "lmi_blocks",
    "lmi_matrix",
]
