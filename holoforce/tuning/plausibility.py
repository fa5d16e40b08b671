"""Plausibility of a scenario for gain design: is its partition well conditioned?

The bounds k̄, d̄3 grow with ‖J*‖ = ‖[I; −A2*⁻¹A1*]‖, so a partition whose A2* is nearly
singular along the motion inflates them (and the designed gains) by orders of magnitude.
:func:`partition_note` rates each choice of the m dependent joints along the desired motion
(:func:`holoforce.reference.task_space.partition_conditioning`: the worst σ_min(A2*)/σ_max(A*))
and names a better one when the scenario's rates below half the best.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from ..exceptions import HoloforceError

#: The scenario's partition is flagged when it rates below this fraction of the best one (a
#: factor 3 in the conditioning is about a factor 9 in the λ² terms of k̄ and d̄3).
POOR_FRACTION = 1.0 / 3.0


def partition_note(scenario: Any, times: int = 40, fraction: float = POOR_FRACTION) -> str | None:
    """A warning naming a better partition when the scenario's rates below ``fraction`` of the
    best along ``times`` points of the desired motion, else ``None`` (also when it cannot be
    rated)."""
    from ..reference.task_space import partition_conditioning
    from ..simulation.simulate import build_simulation

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sim = build_simulation(scenario)
        nominal = sim.constraint.nominal
        duration = float(sim.scenario.get("simulation.duration", 10.0))
        ts = np.linspace(0.0, duration, times)
        qs, kept = [], []
        guess = None
        for t in ts:
            q = nominal.on_manifold(np.asarray(sim.q1d.value(float(t))), float(t), q2_guess=guess)
            guess = q[nominal.partition.q2]
            qs.append(q)
            kept.append(t)
        ranking = partition_conditioning(nominal, np.array(qs), kept)
    except HoloforceError:
        return None
    names = nominal.robot.joint_names
    current = tuple(names[j] for j in nominal.partition.q2)
    rating = dict(ranking)
    best, best_value = ranking[0]
    mine = rating.get(current)
    if mine is None or best == current or mine >= fraction * best_value:
        return None
    return (
        f"the partition q2 = {list(current)} is poorly conditioned along the motion "
        f"(worst σmin(A2*)/σmax(A*) = {mine:.3g}, against {best_value:.3g} for q2 = "
        f"{list(best)}): the bounds k̄, d̄3 and so the gains grow with ‖J*‖; set the "
        f"constraint's partition = {list(best)} (and give q1d in the new q1)"
    )


def plausibility_notes(scenario: Any) -> list[str]:
    """The warnings about a scenario before its gains are designed."""
    note = partition_note(scenario)
    return [note] if note else []
