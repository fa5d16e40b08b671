"""Extra per-run metrics of a sweep, beyond the run summary."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from ..exceptions import LogError


def l2_margin(log, simulation=None) -> dict[str, float]:
    """The margin of the L2 criterion (24) along the run: min over T of rhs(T) − lhs(T).

    ≥ 0 means the criterion (6) holds for the designed γ with d1 = 0 (the strictest form, see
    :func:`holoforce.outputs.criterion.l2_criterion_of_run`). Runs of a controller without θ̂
    and e_f (e.g. the computed-torque baseline) give NaN: the criterion is not defined there.

    rhs(T) − lhs(T) = V(t0) + ∫(1/kθ)‖θ̃‖² + ∫‖λ̃‖²/(4ρ4γ²) − γ²∫eᵀQe needs the true reduced
    inertia M_r = JᵀMJ at t0 only (in V(t0)); it is evaluated there alone, not at every logged
    time (the Python loop that costs more than a compiled run of the Panda). ``simulation``:
    the run's :class:`~holoforce.simulation.Simulation` (default: rebuilt from the log).
    """
    from ..outputs.criterion import l2_criterion_of_run, reduced_inertia_along
    from ..outputs.rebuild import simulation_of

    try:
        simulation = simulation_of(log) if simulation is None else simulation
        first = SimpleNamespace(t=np.asarray(log.t)[:1], q=np.asarray(log.q)[:1])
        M_r0 = reduced_inertia_along(first, simulation.plant)[0]
        # M_r at t0 for every T: only V(t0) of the criterion below is used (min_margin)
        M_r = np.broadcast_to(M_r0, (len(log.t), *M_r0.shape))
        criterion = l2_criterion_of_run(log, simulation, M_r=M_r)
    except LogError:
        return {"l2_margin": math.nan}
    return {"l2_margin": criterion.min_margin}


#: The runner passes the run's simulation (no rebuild from the log).
l2_margin.takes_simulation = True
