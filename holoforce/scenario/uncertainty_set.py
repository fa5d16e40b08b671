"""``[uncertainty_set]``: the scenario's uncertainty as data — ranges of scenario keys and a rule.

The scenario's other tables fix one true plant; this table names the set of plants the gains
must hold on. Each entry of ``ranges`` is a dotted scenario key (as ``--set`` takes it, or an
alias of ``[sweep.aliases]``) with the interval ``[lo, hi]`` it spans::

    [uncertainty_set]
    sampling = "lhs"              # "grid" | "lhs" | "random"
    size = 200                    # cases drawn from the set
    seed = 0

    [uncertainty_set.ranges]
    "plant.link_lengths.joint2" = [0.9, 1.0]
    "plant.friction.viscous" = [0.1, 0.3]
    "constraint.overrides.uncertainty.motion.amplitude" = [0.0, 0.02]

The rules, over the unit cube u ∈ [0, 1]^d of the d ranges (value = lo + u (hi − lo)):

* ``grid``: ⌈size^(1/d)⌉ evenly spaced points per range (both ends included), the Cartesian
  product (so the grid has at least ``size`` points, the last range varying fastest);
* ``lhs``: a Latin hypercube of ``size`` points (:class:`scipy.stats.qmc.LatinHypercube`,
  seeded), each range cut into ``size`` strata with one point in each;
* ``random``: ``size`` independent uniform points (:func:`numpy.random.default_rng`, seeded).

The same table drives ``holoforce tune`` (the bounds over the set, then the Monte Carlo
verification), ``holoforce sweep --set-from uncertainty_set`` and ``holoforce design
--over-set`` (the bounds k̄, d̄3 as the worst over the set). The keys are checked in two
steps: their form and ranges here, when the table is read; against the rest of the scenario
(does it accept a number there?) by :meth:`UncertaintySetSpec.resolve`, once, before anything
runs, with the ends of every range applied as overrides.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ScenarioError
from .fields import Check, Part, choice, integer, is_number, key

#: The sampling rules of an uncertainty set.
SAMPLING_RULES = ("grid", "lhs", "random")

#: Tables a range may not vary (they describe the run or the sweep, not the plant).
_NOT_VARIED = ("scenario", "sweep", "uncertainty_set")


def _is_range(v: Any) -> bool:
    return (
        isinstance(v, list | tuple)
        and len(v) == 2
        and all(is_number(x) for x in v)
        and v[0] <= v[1]
    )


_RANGES = Check(
    lambda v: isinstance(v, Mapping) and all(isinstance(k, str) for k in v),
    "a table {'dotted.scenario.key' = [lo, hi]}",
)


@dataclass(frozen=True)
class UncertaintySet:
    """An uncertainty set resolved against its scenario: real dotted keys, ranges, a rule.

    Attributes:
        keys: the scenario keys (aliases resolved), in the table's order.
        names: the keys as the table names them (aliases kept).
        low, high: the ranges' ends.
        sampling, size, seed: the rule (see the module docstring).
    """

    keys: tuple[str, ...]
    names: tuple[str, ...]
    low: np.ndarray
    high: np.ndarray
    sampling: str
    size: int
    seed: int

    @property
    def dim(self) -> int:
        return len(self.keys)

    def unit_points(self, size: int | None = None, seed: int | None = None) -> np.ndarray:
        """Points of the unit cube by the set's rule (``size``, ``seed`` default the set's)."""
        size = self.size if size is None else int(size)
        seed = self.seed if seed is None else int(seed)
        d = self.dim
        if self.sampling == "grid":
            per = max(2, math.ceil(size ** (1.0 / d) - 1e-9))
            axis = np.linspace(0.0, 1.0, per)
            return np.array(list(itertools.product(axis, repeat=d)), dtype=float)
        if self.sampling == "lhs":
            from scipy.stats import qmc  # here: scipy.stats is a slow import

            return qmc.LatinHypercube(d, seed=seed).random(size)
        return np.random.default_rng(seed).uniform(size=(size, d))

    def points(self, size: int | None = None, seed: int | None = None) -> np.ndarray:
        """Points of the set (one row per case, one column per key)."""
        return self.scale(self.unit_points(size, seed))

    def scale(self, unit: np.ndarray) -> np.ndarray:
        """Unit-cube coordinates as the keys' values."""
        u = np.clip(np.atleast_2d(np.asarray(unit, dtype=float)), 0.0, 1.0)
        return self.low + u * (self.high - self.low)

    def centre(self) -> np.ndarray:
        return 0.5 * (self.low + self.high)

    def overrides(self, point) -> dict[str, float]:
        """The scenario overrides of one point of the set."""
        values = np.asarray(point, dtype=float).reshape(-1)
        return {k: float(v) for k, v in zip(self.keys, values, strict=True)}

    def describe(self) -> dict[str, Any]:
        """A JSON description (two equal descriptions make the same points)."""
        return {
            "ranges": {
                n: [float(a), float(b)]
                for n, a, b in zip(self.names, self.low, self.high, strict=True)
            },
            "keys": list(self.keys),
            "sampling": self.sampling,
            "size": self.size,
            "seed": self.seed,
        }


@dataclass(frozen=True, kw_only=True)
class UncertaintySetSpec(Part):
    """``[uncertainty_set]``: ``ranges`` {dotted key = [lo, hi]}, ``sampling``, ``size``,
    ``seed`` (see the module docstring). Empty ``ranges`` (the default): no set."""

    ranges: dict = key(_RANGES, {}, "the varied keys and their intervals [lo, hi]")
    sampling: str = key(choice(SAMPLING_RULES), "lhs", "how the set is sampled")
    size: int = key(integer(1), 200, "cases drawn from the set")
    seed: int = key(integer(0), 0, "seed of the lhs and random rules")

    def check(self, source: str, prefix: str) -> None:
        for name, value in self.ranges.items():
            dotted = f"{prefix}ranges.{name}"
            parts = name.split(".")
            if not name or any(not p or " " in p for p in parts):
                raise self.error(source, dotted, "a range's key must be a dotted scenario key")
            if parts[0] in _NOT_VARIED:
                raise self.error(
                    source, dotted, f"[{parts[0]}] cannot be varied; vary the plant's keys"
                )
            if not _is_range(value):
                raise self.error(
                    source,
                    dotted,
                    f"expected [lo, hi] with lo ≤ hi (finite numbers), got {value!r}",
                )

    @property
    def empty(self) -> bool:
        return not self.ranges

    def resolve(self, scenario: Any) -> UncertaintySet:
        """The set on ``scenario`` (a :class:`~holoforce.scenario.Scenario`): aliases of its
        ``[sweep.aliases]`` resolved, and each key checked by loading the scenario with the
        range's two ends as overrides.

        Raises:
            ScenarioError: no ranges, or a key the scenario refuses (the message names the
                key, the scenario's own error and so the valid keys there).
        """
        source = getattr(scenario, "source", "<scenario>")
        if self.empty:
            raise ScenarioError(
                f"{source}: key 'uncertainty_set.ranges': the scenario has no uncertainty set; "
                "add [uncertainty_set.ranges] with 'dotted.key' = [lo, hi] entries "
                "(docs/guides/tune.md)"
            )
        aliases = dict(getattr(getattr(scenario, "sweep", None), "aliases", {}) or {})
        names = tuple(self.ranges)
        keys = tuple(_resolve(name, aliases) for name in names)
        if len(set(keys)) != len(keys):
            dup = next(k for k in keys if keys.count(k) > 1)
            raise ScenarioError(f"{source}: key 'uncertainty_set.ranges': {dup!r} is named twice")
        low = np.array([float(self.ranges[n][0]) for n in names])
        high = np.array([float(self.ranges[n][1]) for n in names])
        for name, k, lo, hi in zip(names, keys, low, high, strict=True):
            _check_key(scenario, source, name, k, (lo, hi))
        return UncertaintySet(keys, names, low, high, self.sampling, self.size, self.seed)


def _resolve(name: str, aliases: Mapping[str, str]) -> str:
    seen = {name}
    while name in aliases:
        name = aliases[name]
        if name in seen:
            break
        seen.add(name)
    return name


def _check_key(scenario: Any, source: str, name: str, dotted: str, ends) -> None:
    current = scenario.get(dotted) if hasattr(scenario, "get") else None
    if current is not None and not is_number(current):
        raise ScenarioError(
            f"{source}: key 'uncertainty_set.ranges.{name}': {dotted!r} holds {current!r}, "
            "not a number; a range varies one number"
        )
    for value in ends:
        try:
            scenario.with_overrides({dotted: float(value)})
        except ScenarioError as exc:
            raise ScenarioError(
                f"{source}: key 'uncertainty_set.ranges.{name}': the scenario refuses "
                f"{dotted} = {value:g}: {exc}"
            ) from None
