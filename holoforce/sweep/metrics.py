"""Extra per-run metrics of a sweep, beyond the run summary."""

from __future__ import annotations

import math

from ..exceptions import LogError


def l2_margin(log) -> dict[str, float]:
    """The margin of the L2 criterion (24) along the run: min over T of rhs(T) − lhs(T).

    ≥ 0 means the criterion (6) holds for the designed γ with d1 = 0 (the strictest form, see
    :func:`holoforce.outputs.criterion.l2_criterion_of_run`). Runs of a controller without θ̂
    and e_f (e.g. the computed-torque baseline) give NaN: the criterion is not defined there.
    """
    from ..outputs.criterion import l2_criterion_of_run

    try:
        criterion = l2_criterion_of_run(log)
    except LogError:
        return {"l2_margin": math.nan}
    return {"l2_margin": criterion.min_margin}
