"""What a sweep varies: parameter axes, grids or random samples, and the cases they make.

A sweep varies scenario parameters named by dotted keys into the scenario TOML
(``constraint.amplitude``, ``controller.gains.kf``) or by short names that the scenario maps to
such keys in its ``[sweep.aliases]`` table (``plant.l1`` in the paper example). Each axis is

* a **range** ``KEY=lo:hi:n`` — ``n`` evenly spaced values from ``lo`` to ``hi`` in a grid, or the
  interval [lo, hi] sampled uniformly when the sweep draws random samples (``KEY=lo:hi`` is then
  enough);
* a **list** ``KEY=a,b,c`` — the values themselves (TOML literals: ``0.5``, ``3``, ``true``,
  ``"rk4"``, ``[1.0, 2.0]``; a bare word is taken as a string); one value fixes the parameter.

Without ``samples`` the cases are the Cartesian product of the axes (the last axis varies
fastest). With ``samples = N`` they are N independent draws, each axis uniform over its range or
its list. Each case has a seed derived from the sweep seed and the case index alone
(``numpy.random.SeedSequence(seed, spawn_key=(index, ·))``), and a random case draws its values
from its own generator too: a case is the same whatever engine runs it, in whatever order, and the
first N cases of a larger sample are the cases of the smaller one.
"""

from __future__ import annotations

import math
import tomllib
from abc import ABC, abstractmethod
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import ScenarioError

#: The scenario key that receives each case's seed (measurement noise and any other randomness).
DEFAULT_SEED_KEY = "simulation.seed"

# spawn_key tails of a case: one stream for its simulation seed, one for its random draw.
_SEED_STREAM = 0
_DRAW_STREAM = 1


class SweepSpecError(ScenarioError):
    """A ``--vary`` specification (or an alias table) is malformed."""


# --- values -------------------------------------------------------------------------------


def parse_value(text: str):
    """A scenario value from its text: a TOML literal, or the text itself if it is none.

    >>> parse_value("0.5"), parse_value("3"), parse_value("true"), parse_value("rk4")
    (0.5, 3, True, 'rk4')
    """
    text = text.strip()
    if not text:
        raise SweepSpecError("empty value")
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def format_value(value) -> str:
    """The TOML literal of a scenario value, exact for floats (``repr``), for ``--set K=V``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float | np.integer | np.floating):
        return repr(_plain(value))
    if isinstance(value, str):
        if value and all(c.isalnum() or c in "_-." for c in value):
            try:
                float(value)
            except ValueError:
                if value not in ("true", "false", "inf", "nan"):
                    return value
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    raise SweepSpecError(f"cannot write {value!r} as a scenario value")


def _plain(value):
    """A NumPy scalar as the Python number it holds (so that repr and JSON are plain)."""
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


def split_top_level(text: str, sep: str = ",") -> list[str]:
    """Split at ``sep`` outside brackets and quotes: ``'1,[2,3],"a,b"'`` → 3 items."""
    parts, depth, quote, start = [], 0, "", 0
    for i, c in enumerate(text):
        if quote:
            if c == quote and text[i - 1] != "\\":
                quote = ""
        elif c in "\"'":
            quote = c
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        elif c == sep and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    return parts


# --- axes ---------------------------------------------------------------------------------


class Axis(ABC):
    """One varied parameter: its key and the values it takes."""

    def __init__(self, key: str) -> None:
        key = key.strip()
        if not key or any(not part for part in key.split(".")) or " " in key:
            raise SweepSpecError(f"bad parameter key {key!r}: use a dotted path like plant.l1")
        self.key = key

    @abstractmethod
    def __len__(self) -> int:
        """How many values this axis has in a grid sweep."""

    @abstractmethod
    def value(self, i: int):
        """The i-th value of this axis in a grid sweep (computed alone, nothing is stored)."""

    def grid(self) -> list:
        """The values of this axis in a grid sweep (all of them: for small axes only)."""
        return [self.value(i) for i in range(len(self))]

    @abstractmethod
    def draw(self, rng: np.random.Generator):
        """One value drawn uniformly over this axis."""

    @abstractmethod
    def describe(self) -> str:
        """The specification as the user writes it (``KEY=...``)."""

    @property
    def numeric(self) -> bool:
        """True when every value is a real number (so that the axis can be plotted)."""
        return False


#: How far (in units in the last place) a grid point may move to the shortest decimal near it.
DECIMAL_ULPS = 4


def shortest_decimal(x: float) -> float:
    """The float of the shortest decimal within :data:`DECIMAL_ULPS` ulps of ``x`` (``x``
    itself when there is none): a grid point 0.20400000000000001 that ``lo + i·step`` rounds
    to is the 0.204 the grid names, so its rerun command prints ``0.204`` and runs that value."""
    if not math.isfinite(x) or x == 0.0:
        return x
    for digits in range(1, 17):
        y = float(f"{x:.{digits}g}")
        if abs(y - x) <= DECIMAL_ULPS * math.ulp(x):
            return y
    return x


def linspace_at(lo: float, hi: float, n: int, i: int) -> float:
    """``numpy.linspace(lo, hi, n)[i]`` (within :data:`DECIMAL_ULPS` ulps: snapped to
    :func:`shortest_decimal`), without building the other n − 1 points."""
    if i == n - 1:
        return hi
    step = (hi - lo) / (n - 1)
    if step == 0:  # numpy's path for a denormal step
        return shortest_decimal(float(i / (n - 1) * (hi - lo) + lo))
    return shortest_decimal(float(i * step + lo))


class Range(Axis):
    """``KEY=lo:hi:n``: n evenly spaced values in a grid, uniform over [lo, hi] when sampled."""

    def __init__(self, key: str, lo: float, hi: float, n: int | None = None) -> None:
        super().__init__(key)
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise SweepSpecError(f"{key}: the range bounds must be finite, got {lo!r}:{hi!r}")
        if hi < lo:
            raise SweepSpecError(f"{key}: the range {lo!r}:{hi!r} has hi < lo")
        if n is not None and n < 1:
            raise SweepSpecError(f"{key}: the number of points must be ≥ 1, got {n}")
        if n == 1 and hi != lo:
            raise SweepSpecError(f"{key}: one point cannot span {lo!r}:{hi!r}; use n ≥ 2")
        self.lo, self.hi, self.n = lo, hi, n

    def __len__(self) -> int:
        if self.n is None:
            raise SweepSpecError(
                f"{self.key}: the range {self.lo!r}:{self.hi!r} has no number of points; write "
                f"{self.key}={self.lo!r}:{self.hi!r}:N for a grid, or draw random samples"
            )
        return self.n

    def value(self, i: int):
        n = len(self)
        if not 0 <= i < n:
            raise IndexError(f"{self.key}: point {i} of {n}")
        if n == 1:
            return self.lo
        if isinstance(self.lo, int) and isinstance(self.hi, int):
            step, rest = divmod(self.hi - self.lo, n - 1)
            if rest == 0:
                return self.lo + i * step
        return linspace_at(float(self.lo), float(self.hi), n, i)

    def draw(self, rng: np.random.Generator):
        return float(rng.uniform(float(self.lo), float(self.hi)))

    def describe(self) -> str:
        tail = "" if self.n is None else f":{self.n}"
        return f"{self.key}={self.lo!r}:{self.hi!r}{tail}"

    @property
    def numeric(self) -> bool:
        return True


class Choice(Axis):
    """``KEY=a,b,c``: these values (one value fixes the parameter)."""

    def __init__(self, key: str, values: Sequence) -> None:
        super().__init__(key)
        if not values:
            raise SweepSpecError(f"{key}: a list of values must not be empty")
        self.values = [_plain(v) for v in values]

    def __len__(self) -> int:
        return len(self.values)

    def value(self, i: int):
        return self.values[i]

    def draw(self, rng: np.random.Generator):
        return self.values[int(rng.integers(len(self.values)))]

    def describe(self) -> str:
        return f"{self.key}=" + ",".join(format_value(v) for v in self.values)

    @property
    def numeric(self) -> bool:
        return all(isinstance(v, int | float) and not isinstance(v, bool) for v in self.values)


def parse_axis(text: str) -> Axis:
    """An axis from ``KEY=lo:hi:n``, ``KEY=lo:hi`` or ``KEY=a,b,c`` (see the module docstring)."""
    key, eq, spec = text.partition("=")
    if not eq or not key.strip() or not spec.strip():
        raise SweepSpecError(f"bad --vary {text!r}: write KEY=lo:hi:n or KEY=a,b,c")
    key, spec = key.strip(), spec.strip()
    if spec[0] not in "[\"'" and ":" in spec and "," not in spec:
        return _parse_range(key, spec)
    values = [parse_value(part) for part in split_top_level(spec)]
    return Choice(key, values)


def _parse_range(key: str, spec: str) -> Range:
    parts = spec.split(":")
    if len(parts) not in (2, 3):
        raise SweepSpecError(f"bad range {key}={spec!r}: write lo:hi:n (or lo:hi with --samples)")
    bounds = [parse_value(p) for p in parts[:2]]
    if not all(isinstance(b, int | float) and not isinstance(b, bool) for b in bounds):
        raise SweepSpecError(f"bad range {key}={spec!r}: lo and hi must be numbers")
    n = None
    if len(parts) == 3:
        n = parse_value(parts[2])
        if not isinstance(n, int) or isinstance(n, bool):
            raise SweepSpecError(
                f"bad range {key}={spec!r}: n must be an integer, got {parts[2]!r}"
            )
    return Range(key, bounds[0], bounds[1], n)


def parse_assignment(text: str) -> tuple[str, object]:
    """``KEY=VALUE`` → (key, value) for fixed overrides (``--set``)."""
    key, eq, value = text.partition("=")
    if not eq or not key.strip():
        raise SweepSpecError(f"bad --set {text!r}: write KEY=VALUE")
    return key.strip(), parse_value(value)


# --- aliases ------------------------------------------------------------------------------


def resolve_key(key: str, aliases: Mapping[str, str]) -> str:
    """The scenario's dotted key for a parameter name (itself if it is not an alias)."""
    seen = [key]
    while key in aliases:
        key = aliases[key]
        if key in seen:
            raise SweepSpecError(f"the sweep aliases loop: {' → '.join([*seen, key])}")
        seen.append(key)
    return key


def check_aliases(aliases) -> dict[str, str]:
    """A validated alias table {short name: dotted scenario key}."""
    if not isinstance(aliases, Mapping):
        raise SweepSpecError(f"[sweep.aliases] must be a table of strings, got {aliases!r}")
    out = {}
    for name, target in aliases.items():
        if not isinstance(target, str) or not target.strip():
            raise SweepSpecError(f"[sweep.aliases] {name!r} must map to a dotted key string")
        out[str(name)] = target.strip()
    return out


# --- cases --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """One run of a sweep.

    Attributes:
        index: its position in the sweep (results are sorted by it).
        params: the varied parameters, by the names the user gave (aliases kept).
        overrides: every scenario override of the run, by real dotted key (fixed ones, the varied
            ones and the seed).
        seed: the seed of the run.
    """

    index: int
    params: dict = field(default_factory=dict)
    overrides: dict = field(default_factory=dict)
    seed: int = 0


def case_seed(seed: int, index: int) -> int:
    """The seed of case ``index`` of a sweep with seed ``seed`` (a 32-bit integer)."""
    sequence = np.random.SeedSequence(seed, spawn_key=(index, _SEED_STREAM))
    return int(sequence.generate_state(1, dtype=np.uint32)[0])


def case_generator(seed: int, index: int) -> np.random.Generator:
    """The generator that draws the values of random case ``index``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index, _DRAW_STREAM)))


class Cases(Sequence):
    """The cases of a sweep as a sequence that makes each case when asked (O(1) memory)."""

    def __init__(self, spec: SweepSpec) -> None:
        self.spec = spec
        self._len = len(spec)

    def __len__(self) -> int:
        return self._len

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self.spec.case(i) for i in range(*index.indices(self._len))]
        if index < 0:
            index += self._len
        return self.spec.case(index)

    def __iter__(self) -> Iterator[Case]:
        return (self.spec.case(i) for i in range(self._len))


class SweepSpec:
    """The parameters a sweep varies, how, and the cases that follow.

    Args:
        axes: the varied parameters (at least one).
        samples: draw this many random cases instead of the full grid.
        seed: the sweep seed (a non-negative integer).
        fixed: overrides applied to every case, by key (aliases allowed).
        aliases: short names → dotted scenario keys (the scenario's ``[sweep.aliases]``).
        seed_key: the scenario key that receives each case's seed (``None``: none is set).
        common_seed: give every case the sweep seed itself (common random numbers across a grid)
            instead of a seed of its own.
    """

    def __init__(
        self,
        axes: Sequence[Axis],
        *,
        samples: int | None = None,
        seed: int = 0,
        fixed: Mapping[str, object] | None = None,
        aliases: Mapping[str, str] | None = None,
        seed_key: str | None = DEFAULT_SEED_KEY,
        common_seed: bool = False,
    ) -> None:
        self.axes = list(axes)
        if not self.axes:
            raise SweepSpecError("a sweep needs at least one --vary KEY=SPEC")
        if samples is not None and (isinstance(samples, bool) or samples < 1):
            raise SweepSpecError(f"the number of samples must be ≥ 1, got {samples!r}")
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise SweepSpecError(f"the sweep seed must be a non-negative integer, got {seed!r}")
        self.samples = samples
        self.seed = int(seed)
        self.aliases = check_aliases(aliases or {})
        self.fixed = {resolve_key(k, self.aliases): _plain(v) for k, v in (fixed or {}).items()}
        self.seed_key = seed_key
        self.common_seed = bool(common_seed)
        self._check_keys()

    def _check_keys(self) -> None:
        names = [axis.key for axis in self.axes]
        real = [resolve_key(name, self.aliases) for name in names]
        for i, key in enumerate(real):
            if key in real[:i]:
                raise SweepSpecError(f"{names[i]!r} is varied twice (as {key!r})")
            if key in self.fixed:
                raise SweepSpecError(f"{names[i]!r} is both varied and fixed with --set")

    @property
    def keys(self) -> list[str]:
        """The varied parameters, by the names the user gave."""
        return [axis.key for axis in self.axes]

    def __len__(self) -> int:
        if self.samples is not None:
            return self.samples
        return math.prod(len(axis) for axis in self.axes)

    def cases(self) -> Cases:
        """Every case of the sweep, in index order: a lazy sequence (each case made on demand)."""
        return Cases(self)

    def case(self, index: int) -> Case:
        """Case ``index`` alone (the last axis varies fastest in a grid)."""
        if isinstance(index, bool) or not 0 <= index < len(self):
            raise IndexError(f"case {index} of a sweep of {len(self)}")
        if self.samples is not None:
            return self._random_case(index)
        values, rest = [], index
        for axis in reversed(self.axes):
            rest, i = divmod(rest, len(axis))
            values.append(axis.value(i))
        return self._case(index, values[::-1])

    def _random_case(self, index: int) -> Case:
        rng = case_generator(self.seed, index)
        return self._case(index, [axis.draw(rng) for axis in self.axes])

    def _case(self, index: int, values: Sequence) -> Case:
        seed = self.seed if self.common_seed else case_seed(self.seed, index)
        params = {axis.key: _plain(v) for axis, v in zip(self.axes, values, strict=True)}
        overrides = {}
        if self.seed_key is not None:
            overrides[self.seed_key] = seed
        overrides.update(self.fixed)  # a seed fixed with --set or varied wins over the derived one
        for name, value in params.items():
            overrides[resolve_key(name, self.aliases)] = value
        if self.seed_key is not None and isinstance(overrides[self.seed_key], int):
            seed = overrides[self.seed_key]
        return Case(index=index, params=params, overrides=overrides, seed=seed)

    def to_dict(self) -> dict:
        """A JSON description; two sweeps with equal descriptions make the same cases."""
        return {
            "vary": [axis.describe() for axis in self.axes],
            "samples": self.samples,
            "seed": self.seed,
            "fixed": {k: format_value(v) for k, v in self.fixed.items()},
            "aliases": dict(self.aliases),
            "seed_key": self.seed_key,
            "common_seed": self.common_seed,
        }


class PointSpec(SweepSpec):
    """Cases at given points, one row of values per case (an uncertainty set's sample).

    The axes are :class:`Range` axes spanning each column (for the report's plots); case ``i``
    takes row ``i`` of ``points``. ``rule`` describes where the points came from (the set's
    ranges, sampling rule, size and seed) and enters :meth:`to_dict`, so that a resumed sweep
    is checked against the same points. The other keywords (``seed``, ``fixed``, ``aliases``,
    ``seed_key``, ``common_seed``) are :class:`SweepSpec`'s.
    """

    def __init__(
        self, keys: Sequence[str], points, *, rule: Mapping | None = None, **options
    ) -> None:
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        if pts.size == 0 or pts.shape[1] != len(keys):
            raise SweepSpecError(
                f"the points must be a table of {len(keys)} columns (one per key), got shape "
                f"{pts.shape}"
            )
        axes = [
            Range(k, float(pts[:, j].min()), float(pts[:, j].max())) for j, k in enumerate(keys)
        ]
        super().__init__(axes, samples=len(pts), **options)
        self.points = pts
        self.rule = dict(rule or {})

    def _random_case(self, index: int) -> Case:
        return self._case(index, [float(v) for v in self.points[index]])

    def to_dict(self) -> dict:
        return {**super().to_dict(), "points": self.rule}
