"""Gains certified over a scenario's uncertainty set and verified by Monte Carlo.

* :mod:`.search`: the worst case of a function over a box (sampling, then a bounded search);
* :mod:`.bounds`: k̄, d̄3, sup d4, δ over the set, and their widening after a failure;
* :mod:`.frontier`: the trade-off of LMI (22) (γ against the gains' size and a run's peak τ)
  and the rule that picks a point;
* :mod:`.verify`: the sweep of a gain set over the set, its worst cases and failures;
* :mod:`.plausibility`: a poorly conditioned partition named before the design;
* :mod:`.certificate`: certificate.json / certificate.md / the figures;
* :mod:`.tune`: :func:`tune`, all of it (``holoforce tune``).

``holoforce.tune(scenario, out)`` is :func:`tune` (the top-level name is the function; this
package holds its stages).
"""

from .bounds import BOUND_NAMES, SetBound, SetBounds, bounds_over_set, scenario_bounds, widen_at
from .certificate import GUARANTEE, Certificate
from .frontier import RULES, Pick, TradePoint, pick, trade_off
from .search import WorstCase, search_worst
from .tune import tune
from .verify import METRICS, Failure, Verification, gain_overrides, verify

__all__ = [
    "BOUND_NAMES",
    "GUARANTEE",
    "METRICS",
    "RULES",
    "Certificate",
    "Failure",
    "Pick",
    "SetBound",
    "SetBounds",
    "TradePoint",
    "Verification",
    "WorstCase",
    "bounds_over_set",
    "gain_overrides",
    "pick",
    "scenario_bounds",
    "search_worst",
    "trade_off",
    "tune",
    "verify",
    "widen_at",
]
