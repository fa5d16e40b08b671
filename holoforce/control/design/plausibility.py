"""Plausibility of designed gains: a design far above the gains a scenario runs is a warning.

LMI (22) certifies whatever bounds it is given, and sampled bounds on a poorly conditioned
partition (a nearly singular A2*, so a large ‖J*‖) or with a loose box can be orders of
magnitude above what the plant needs: the gains then certify, and amplify noise and saturate.
:func:`gain_warnings` names every designed gain more than ``orders`` decades above the
scenario's.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .analysis import DESIGNED

#: Decades between a designed gain and the scenario's above which a warning is given.
ORDERS = 2.0


def _size(x: Any) -> float:
    arr = np.atleast_2d(np.asarray(x, dtype=float))
    return float(np.linalg.norm(arr, 2))


def gain_warnings(designed: Any, given: Any, orders: float = ORDERS) -> list[str]:
    """A sentence for each of K, Pm, Λf of ``designed`` (a DesignResult or Gains-like object)
    whose norm is more than ``orders`` decades above ``given``'s."""
    out = []
    for name in DESIGNED:
        a, b = getattr(designed, name, None), getattr(given, name, None)
        if a is None or b is None:
            continue
        na, nb = _size(a), _size(b)
        if nb > 0 and na > nb * 10.0**orders:
            out.append(
                f"designed {name} (‖·‖ = {na:.3g}) is {math.log10(na / nb):.1f} orders above the "
                f"scenario's ({nb:.3g}): the bounds k̄, d̄3 are likely far above what the plant "
                "needs (a poorly conditioned partition, a loose box); check them before running "
                "these gains"
            )
    return out
