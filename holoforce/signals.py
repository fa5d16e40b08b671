"""Smooth time signals with their derivatives: desired motions, desired forces, surface motion.

A :class:`Signal` gives x(t), ẋ(t), ẍ(t) as arrays of a fixed size. Ready-made ones are
sinusoids, polynomials, constants, cubic splines through waypoints, sums, and user callables
(with derivatives given, or computed by central differences, flagged as such).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .exceptions import TrajectoryError

if TYPE_CHECKING:
    from scipy.interpolate import CubicSpline


@dataclass(frozen=True)
class CubicPieces:
    """A piecewise cubic as a signal evaluates it: x(t) = ((c₀h + c₁)h + c₂)h + c₃ (Horner).

    On piece i, t ∈ [breaks[i], breaks[i+1]] and h = t − breaks[i] (the last piece is closed on
    the right); ẋ = (3c₀h + 2c₁)h + c₂, ẍ = 6c₀h + 2c₁. Outside [start, end] the signal
    raises :class:`TrajectoryError` ``f"{subject} was built for t in [{start:g}, {end:g}] s,
    asked at t = {t:g}"``. What :meth:`Signal.cubic_pieces` returns: the compiled core
    evaluates it with the same arithmetic (holoforce/compiled.py).
    """

    breaks: np.ndarray  #: (K + 1,) increasing
    coefficients: np.ndarray  #: (K, 4, size): c₀ … c₃ of each piece, highest power first
    start: float
    end: float
    subject: str  #: what the out-of-range error names

    def out_of_range(self, t: float) -> str:
        """The message of the TrajectoryError raised at a t outside [start, end]."""
        return (
            f"{self.subject} was built for t in [{self.start:g}, {self.end:g}] s, "
            f"asked at t = {t:g}"
        )


class Signal(ABC):
    """A vector signal x(t) ∈ R^size with its first two time derivatives."""

    size: int

    def cubic_pieces(self) -> CubicPieces | None:
        """The pieces of a signal evaluated as a :class:`CubicPieces` (``None``: not one)."""
        return None

    @abstractmethod
    def value(self, t: float) -> np.ndarray:
        """x(t)."""

    @abstractmethod
    def first(self, t: float) -> np.ndarray:
        """ẋ(t)."""

    @abstractmethod
    def second(self, t: float) -> np.ndarray:
        """ẍ(t)."""

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, ẋ, ẍ) at t."""
        return self.value(t), self.first(t), self.second(t)

    def __add__(self, other: Signal) -> Signal:
        return Sum(self, other)


def _read_only(x: np.ndarray) -> np.ndarray:
    view = x.view()
    view.flags.writeable = False
    return view


def _vec(x, name: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(x, dtype=float))
    if arr.ndim != 1 or not np.isfinite(arr).all():
        raise TrajectoryError(f"{name} must be a finite scalar or 1-D array, got {x!r}")
    return arr


class Constant(Signal):
    """x(t) = c."""

    def __init__(self, value) -> None:
        self.c = _vec(value, "value")
        self.size = len(self.c)

    def value(self, t: float) -> np.ndarray:
        return self.c.copy()

    def first(self, t: float) -> np.ndarray:
        return np.zeros(self.size)

    def second(self, t: float) -> np.ndarray:
        return np.zeros(self.size)


class Sinusoid(Signal):
    """x(t) = offset + amplitude · sin(ω t + phase), element-wise (broadcast to one size)."""

    def __init__(self, offset=0.0, amplitude=1.0, omega=1.0, phase=0.0) -> None:
        arrays = np.broadcast_arrays(
            _vec(offset, "offset"),
            _vec(amplitude, "amplitude"),
            _vec(omega, "omega"),
            _vec(phase, "phase"),
        )
        self.offset, self.amplitude, self.omega, self.phase = (a.astype(float) for a in arrays)
        self.size = len(self.offset)

    def value(self, t: float) -> np.ndarray:
        return self.offset + self.amplitude * np.sin(self.omega * t + self.phase)

    def first(self, t: float) -> np.ndarray:
        return self.amplitude * self.omega * np.cos(self.omega * t + self.phase)

    def second(self, t: float) -> np.ndarray:
        return -(self.amplitude * self.omega * self.omega) * np.sin(self.omega * t + self.phase)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, ẋ, ẍ) at t with one sine and one cosine (the same numbers as the three calls)."""
        angle = self.omega * t + self.phase
        s = np.sin(angle)
        aw = self.amplitude * self.omega
        return self.offset + self.amplitude * s, aw * np.cos(angle), -(aw * self.omega) * s


class Polynomial(Signal):
    """x(t) = Σ_k c_k t^k, with ``coefficients`` of shape (degree + 1, size), lowest first."""

    def __init__(self, coefficients) -> None:
        c = np.asarray(coefficients, dtype=float)
        if c.ndim == 1:
            c = c[:, None]
        if c.ndim != 2 or c.shape[0] == 0 or not np.isfinite(c).all():
            raise TrajectoryError("coefficients must be a finite (degree+1, size) array")
        self.c = c
        self.size = c.shape[1]
        k = np.arange(c.shape[0])
        self._d1 = (c * k[:, None])[1:]
        self._d2 = (self._d1 * np.arange(len(self._d1))[:, None])[1:]

    @property
    def coefficients(self) -> np.ndarray:
        """c (degree + 1, size), lowest power first (a read-only view)."""
        return _read_only(self.c)

    @property
    def derivative_coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        """The coefficients of ẋ and ẍ (k c_k and k (k − 1) c_k, shifted; read-only views)."""
        return _read_only(self._d1), _read_only(self._d2)

    @staticmethod
    def _eval(c: np.ndarray, t: float, size: int) -> np.ndarray:
        if len(c) == 0:
            return np.zeros(size)
        return np.polynomial.polynomial.polyval(t, c)

    def value(self, t: float) -> np.ndarray:
        return self._eval(self.c, t, self.size)

    def first(self, t: float) -> np.ndarray:
        return self._eval(self._d1, t, self.size)

    def second(self, t: float) -> np.ndarray:
        return self._eval(self._d2, t, self.size)


class Spline(Signal):
    """A C² cubic spline through waypoints (times (K,), values (K, size)), clamped ends."""

    def __init__(self, times: Sequence[float], values, bc_type: str = "clamped") -> None:
        times = np.asarray(times, dtype=float)
        values = np.asarray(values, dtype=float)
        if values.ndim == 1:
            values = values[:, None]
        if len(times) < 2 or np.any(np.diff(times) <= 0) or len(values) != len(times):
            raise TrajectoryError("spline needs ≥ 2 strictly increasing times, one value each")
        self.size = values.shape[1]
        import scipy.interpolate  # here: a run without a spline does not import it

        self._s = scipy.interpolate.CubicSpline(times, values, axis=0, bc_type=bc_type)

    @property
    def piecewise(self) -> CubicSpline:
        """The SciPy piecewise cubic (its breakpoints ``x`` and coefficients ``c``)."""
        return self._s

    def value(self, t: float) -> np.ndarray:
        return self._s(t)

    def first(self, t: float) -> np.ndarray:
        return self._s(t, 1)

    def second(self, t: float) -> np.ndarray:
        return self._s(t, 2)


class Sum(Signal):
    """x(t) = a(t) + b(t)."""

    def __init__(self, a: Signal, b: Signal) -> None:
        if a.size != b.size:
            raise TrajectoryError(f"cannot add signals of sizes {a.size} and {b.size}")
        self.a, self.b, self.size = a, b, a.size

    def value(self, t: float) -> np.ndarray:
        return self.a.value(t) + self.b.value(t)

    def first(self, t: float) -> np.ndarray:
        return self.a.first(t) + self.b.first(t)

    def second(self, t: float) -> np.ndarray:
        return self.a.second(t) + self.b.second(t)


class FunctionSignal(Signal):
    """A user callable x(t), with optional ẋ, ẍ callables; missing ones by central differences.

    Finite differences (step ``h``) are slower and less accurate: :attr:`uses_differences`
    says whether they are used.
    """

    def __init__(
        self,
        fn: Callable[[float], object],
        first: Callable[[float], object] | None = None,
        second: Callable[[float], object] | None = None,
        h: float = 1e-4,
    ) -> None:
        if not callable(fn):
            raise TrajectoryError(f"signal function must be callable, got {fn!r}")
        self.fn, self._first, self._second, self.h = fn, first, second, h
        self.size = len(_vec(fn(0.0), "fn(0)"))
        self.uses_differences = first is None or second is None

    def value(self, t: float) -> np.ndarray:
        return _vec(self.fn(t), "fn(t)")

    def first(self, t: float) -> np.ndarray:
        if self._first is not None:
            return _vec(self._first(t), "first(t)")
        h = self.h
        return (self.value(t + h) - self.value(t - h)) / (2 * h)

    def second(self, t: float) -> np.ndarray:
        if self._second is not None:
            return _vec(self._second(t), "second(t)")
        if self._first is not None:
            h = self.h
            return (self.first(t + h) - self.first(t - h)) / (2 * h)
        h = self.h
        return (self.value(t + h) - 2 * self.value(t) + self.value(t - h)) / h**2


def signal_from_spec(spec, size: int | None = None, what: str = "signal") -> Signal:
    """Build a signal from a plain-data spec (as in a TOML file).

    Accepted forms: a number or list (constant); a table with ``kind`` one of
    ``"constant"`` (``value``), ``"sinusoid"`` (``offset``, ``amplitude``, ``omega``,
    ``phase``), ``"polynomial"`` (``coefficients``), ``"spline"`` (``times``, ``values``).
    Raises :class:`TrajectoryError` naming ``what`` for anything else.
    """
    if isinstance(spec, Signal):
        sig = spec
    elif isinstance(spec, int | float | list | tuple | np.ndarray):
        sig = Constant(spec)
    elif isinstance(spec, dict):
        spec = dict(spec)
        kind = spec.pop("kind", None)
        builders = {
            "constant": Constant,
            "sinusoid": Sinusoid,
            "polynomial": Polynomial,
            "spline": Spline,
        }
        if kind not in builders:
            raise TrajectoryError(f"{what}: 'kind' must be one of {sorted(builders)}, got {kind!r}")
        try:
            sig = builders[kind](**spec)
        except TypeError as exc:
            raise TrajectoryError(f"{what}: bad arguments for a {kind} signal: {exc}") from None
    elif callable(spec):
        sig = FunctionSignal(spec)
    else:
        raise TrajectoryError(f"{what}: cannot build a signal from {spec!r}")
    if size is not None and sig.size != size:
        if sig.size == 1 and isinstance(sig, Constant | Sinusoid):
            return signal_from_spec_broadcast(sig, size)
        raise TrajectoryError(f"{what}: expected a signal of size {size}, got size {sig.size}")
    return sig


def signal_from_spec_broadcast(sig: Signal, size: int) -> Signal:
    """A size-1 constant or sinusoid repeated to ``size`` entries."""
    if isinstance(sig, Constant):
        return Constant(np.repeat(sig.c, size))
    assert isinstance(sig, Sinusoid)
    return Sinusoid(
        np.repeat(sig.offset, size),
        np.repeat(sig.amplitude, size),
        np.repeat(sig.omega, size),
        np.repeat(sig.phase, size),
    )
