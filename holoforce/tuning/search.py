"""The worst case of a function over a box: sampling, then a bounded local search from the worst.

A bound the gain conditions need is a supremum over the uncertainty set, sup_{p ∈ P} f(p). A
sample of P under-estimates it; :func:`search_worst` starts a bounded local search
(:func:`scipy.optimize.minimize`, Powell's method, which needs no gradient and keeps to the box)
from the worst sampled points and reports how much it raised the sampled maximum. The search
works in the unit cube u ∈ [0, 1]^d of the box, so that ranges of different units weigh the
same; it can only raise the estimate (the sampled maximum is kept when it finds nothing higher).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from ..exceptions import ControlError


@dataclass(frozen=True)
class WorstCase:
    """The largest value found of f over the unit cube, by sampling and then by search.

    Attributes:
        sampled: max f over the sample; ``sampled_at`` its point (unit coordinates).
        value: max f over the sample and every point the search evaluated; ``at`` its point.
        evaluations: how many times the search called f (the sample's calls not counted).
    """

    sampled: float
    sampled_at: np.ndarray
    value: float
    at: np.ndarray
    evaluations: int

    @property
    def raised_by(self) -> float:
        """value / sampled − 1 (0 when the search found nothing higher; inf from 0)."""
        if self.sampled == 0:
            return 0.0 if self.value == 0 else float("inf")
        return self.value / self.sampled - 1.0


def search_worst(
    f: Callable[[np.ndarray], float],
    sample: np.ndarray,
    values: np.ndarray | None = None,
    *,
    starts: int = 1,
    max_evaluations: int = 40,
) -> WorstCase:
    """Maximise ``f`` over the unit cube from a sample of it.

    Args:
        f: u ∈ [0, 1]^d ↦ a real number (the unit coordinates of a point of the set).
        sample: points of the cube (rows) already sampled; ``values``: f at them (computed
            here when not given).
        starts: local searches, each from one of the best sampled points.
        max_evaluations: calls of f allowed to all the searches together.

    Raises:
        ControlError: an empty sample, or f not finite at every sampled point.
    """
    sample = np.atleast_2d(np.asarray(sample, dtype=float))
    if sample.size == 0:
        raise ControlError("search_worst needs at least one sampled point")
    vals = np.array([f(u) for u in sample] if values is None else values, dtype=float)
    if vals.shape != (len(sample),) or not np.all(np.isfinite(vals)):
        raise ControlError("search_worst: f must be finite at every sampled point")
    best = int(np.argmax(vals))
    found = {"value": float(vals[best]), "at": sample[best].copy(), "calls": 0}
    budget = int(max_evaluations)

    def negative(u: np.ndarray) -> float:
        if found["calls"] >= budget:
            return -found["value"]
        found["calls"] += 1
        value = float(f(np.clip(u, 0.0, 1.0)))
        if not np.isfinite(value):
            return 0.0
        if value > found["value"]:
            found["value"], found["at"] = value, np.clip(u, 0.0, 1.0).copy()
        return -value

    d = sample.shape[1]
    order = np.argsort(-vals)[: max(1, int(starts))]
    for i in order:
        if found["calls"] >= budget:
            break
        scipy.optimize.minimize(
            negative,
            sample[i],
            method="Powell",
            bounds=[(0.0, 1.0)] * d,
            options={"maxfev": max(1, budget - found["calls"]), "xtol": 1e-3, "ftol": 1e-6},
        )
    return WorstCase(
        float(vals[best]), sample[best].copy(), found["value"], found["at"], found["calls"]
    )
