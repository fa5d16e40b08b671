"""Surface motion d(t) with its derivatives, evaluated once per time instant.

A ready-made constraint needs (d, ḋ, d̈) at the same t several times per control step (for
φ, ∂φ/∂t and the drift, in :meth:`Constraint.state` and again in :meth:`Constraint.psi`).
:class:`Motion` wraps a :class:`~holoforce.signals.Signal`, remembers the last instant, and
evaluates sinusoids and constants (and sums of them) in closed form with one sine and one
cosine, which is several times cheaper than three separate ``Signal`` calls on tiny arrays.
"""

from __future__ import annotations

import math

import numpy as np

from ..exceptions import ConstraintDefinitionError, TrajectoryError
from ..signals import Constant, Signal, Sinusoid, Sum, signal_from_spec


class Motion:
    """(x, ẋ, ẍ)(t) of a signal of a fixed size; scalar signals give Python floats.

    Args:
        spec: a :class:`Signal`, or anything :func:`~holoforce.signals.signal_from_spec`
            accepts (a number or list for a constant, a table with ``kind``).
        size: the expected size (1 for a plane's motion along its normal, 3 for a point).
        what: a label for error messages.
    """

    __slots__ = ("_eval", "_last", "_t", "signal", "size")

    def __init__(self, spec, size: int, what: str = "motion") -> None:
        try:
            self.signal: Signal = signal_from_spec(spec, size, what)
        except TrajectoryError as exc:
            raise ConstraintDefinitionError(str(exc)) from None
        self.size = size
        self._eval = _compile(self.signal, size == 1)
        self._t: float | None = None
        self._last = None

    def __call__(self, t: float):
        """(x, ẋ, ẍ) at t (floats for size 1, arrays otherwise; do not modify them)."""
        if t != self._t:
            self._last = self._eval(t)
            self._t = t
        return self._last

    def __add__(self, other: Motion) -> Motion:
        return Motion(Sum(self.signal, other.signal), self.size)

    @property
    def is_zero(self) -> bool:
        """True for the constant zero signal (then it can be skipped)."""
        return isinstance(self.signal, Constant) and not np.any(self.signal.c)


def surface_motion(spec, size: int, what: str) -> Motion | None:
    """The :class:`Motion` of ``spec``; ``None`` when there is none or it is the constant zero
    (a surface at rest, whose kind then skips the motion terms)."""
    motion = None if spec is None else Motion(spec, size, what)
    return None if motion is None or motion.is_zero else motion


def _compile(sig: Signal, scalar: bool):
    """A function t ↦ (x, ẋ, ẍ) for ``sig``; closed forms where the kind is known."""
    if isinstance(sig, Constant):
        c = float(sig.c[0]) if scalar else sig.c.copy()
        zero = 0.0 if scalar else np.zeros(sig.size)
        const = (c, zero, zero)
        return lambda t: const
    if isinstance(sig, Sinusoid):
        if scalar:
            o, a, w, ph = (float(x[0]) for x in (sig.offset, sig.amplitude, sig.omega, sig.phase))
            aw, aw2 = a * w, a * w * w

            def sinusoid_scalar(t):
                arg = w * t + ph
                s = math.sin(arg)
                return o + a * s, aw * math.cos(arg), -aw2 * s

            return sinusoid_scalar
        return sig.__call__  # one sine and one cosine (Sinusoid.__call__)
    if isinstance(sig, Sum):
        fa, fb = _compile(sig.a, scalar), _compile(sig.b, scalar)

        def total(t):
            a, b = fa(t), fb(t)
            return a[0] + b[0], a[1] + b[1], a[2] + b[2]

        return total
    if scalar:
        return lambda t: (
            float(sig.value(t)[0]),
            float(sig.first(t)[0]),
            float(sig.second(t)[0]),
        )
    return lambda t: (sig.value(t), sig.first(t), sig.second(t))
