"""The compiled core ``holoforce._core``: loading it, and the signals every layer passes to it.

``holoforce._core`` (C++, Pinocchio's C++ API; rfc/0008-performance.md, Decision 3)
mirrors the Python functions one to one; Python is the reference. The objects it is built from
live in their own layers: :mod:`holoforce.constraints.compiled` (the constraint kinds),
:mod:`holoforce.control.compiled` (the law) and :mod:`holoforce.simulation.compiled` (the
plant, the run and the backend choice). This module is a utility below all of them: it loads the
core and translates signals, which every layer uses.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import ModuleType
from typing import Any

import numpy as np

from .signals import Constant, Polynomial, Signal, Sinusoid, Spline, Sum


def core_module() -> tuple[ModuleType | None, str]:
    """``(holoforce._core, "")`` when the compiled core can be used, else ``(None, reason)``.

    Pinocchio is imported first: the core links the ``pin`` wheel's libpinocchio, which the
    dynamic loader then finds already loaded. The core records the Pinocchio version it was
    compiled against; another version at run time makes it unavailable (ABI safety).
    """
    try:
        import pinocchio

        from . import _core  # type: ignore[attr-defined]
    except ImportError as exc:
        return None, f"the compiled core is not built ({exc}); pip install -e . builds it"
    if pinocchio.__version__ != _core.PINOCCHIO_VERSION:
        return None, (
            f"the compiled core was built against Pinocchio {_core.PINOCCHIO_VERSION}, this is "
            f"Pinocchio {pinocchio.__version__}: reinstall holoforce to rebuild it"
        )
    return _core, ""


def flat_terms(sig: Signal) -> list[Signal] | None:
    """The terms a signal sums, each of a kind the core evaluates (None when one is not).

    The kinds: constants, sinusoids, polynomials, splines (exact classes: a subclass may
    evaluate otherwise), and any signal whose :meth:`~holoforce.signals.Signal.cubic_pieces`
    describes its evaluation (the task-space q1d of :mod:`holoforce.reference`).
    """
    if type(sig) in (Sinusoid, Constant, Polynomial, Spline) or sig.cubic_pieces() is not None:
        return [sig]
    if type(sig) is Sum:
        a, b = flat_terms(sig.a), flat_terms(sig.b)
        return None if a is None or b is None else a + b
    return None


def core_signal(core: ModuleType, sig: Signal, size: int):
    """A ``_core.Signal`` with the terms of ``sig`` (:func:`flat_terms`), in the same order."""
    out = core.Signal(size)
    for term in flat_terms(sig) or ():
        if type(term) is Constant:
            out.add_constant(np.broadcast_to(term.c, (size,)).astype(float))
        elif type(term) is Sinusoid:
            o, a, w, p = (
                np.broadcast_to(getattr(term, k), (size,)).astype(float)
                for k in ("offset", "amplitude", "omega", "phase")
            )
            out.add_sinusoid(o, a, w, p)
        elif type(term) is Polynomial:
            d1, d2 = term.derivative_coefficients
            out.add_polynomial(*(_rows(c, size) for c in (term.coefficients, d1, d2)))
        elif type(term) is Spline:
            pp = term.piecewise  # scipy: breakpoints x, coefficients c[k, interval, entry]
            blocks = [np.ascontiguousarray(pp.c[:, i, :]) for i in range(pp.c.shape[1])]
            out.add_spline(pp.x.astype(float).tolist(), blocks)
        else:
            pieces = term.cubic_pieces()
            blocks = [np.ascontiguousarray(b) for b in pieces.coefficients]
            out.add_cubic(
                [float(x) for x in pieces.breaks], blocks, float(pieces.start),
                float(pieces.end), pieces.subject,
            )  # fmt: skip
    return out


def _rows(c: np.ndarray, size: int) -> np.ndarray:
    """Polynomial coefficients as a (k, size) float array (k may be 0)."""
    return np.ascontiguousarray(np.reshape(c, (-1, size)), dtype=float)


def core_struct(cls, values: Mapping[str, Any]):
    """The core's parameter struct ``cls`` (a ``_core.*Params``) of a record's mapping: every
    field by name, through the struct's own field list (cpp/bind/fields.hpp)."""
    return cls.from_dict(dict(values))


def unknown_to_core(cls, values: Mapping[str, Any], label: str) -> str | None:
    """Why the core's struct ``cls`` cannot take the record ``values`` (None when it can): a
    field it does not list, or an enumerated field's value it does not know, named as
    ``label.field`` (the scenario key). A new option on the Python side is refused by name
    here, never run as the old behaviour."""
    fields = set(cls.fields())
    unknown = [name for name in values if name not in fields]
    if unknown:
        return f"{label}.{unknown[0]} (the compiled core has no such field)"
    for name, valid in cls.choices().items():
        value = values.get(name)
        if value not in valid:
            return f"{label}.{name} = {value!r} (compiled: {', '.join(map(repr, valid))})"
    return None
