"""Text rendering of a gain design: the designed gains beside given ones, (22) and (14)–(16).

:func:`compact` writes a multiple of the identity as its scalar (how gains are given in a
scenario); :func:`design_table` is the table ``holoforce design`` prints.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ..gains import Gains
    from .synthesis import DesignResult


def compact(A: np.ndarray) -> Any:
    """A multiple of the identity as a float, else the matrix."""
    A = np.asarray(A, dtype=float)
    if A.ndim == 2 and np.allclose(A, A[0, 0] * np.eye(len(A)), rtol=0, atol=1e-12):
        return float(A[0, 0])
    return A


def format_gain(value: Any) -> str:
    if value is None:
        return "-"
    c = compact(np.atleast_2d(np.asarray(value, dtype=float)))
    if isinstance(c, float):
        return f"{c:.6g}"
    return np.array2string(c, precision=4, suppress_small=True).replace("\n", "")


def design_table(
    result: DesignResult, reference: Gains | None = None, reference_label: str = "given"
) -> str:
    """A text table of the designed gains beside ``reference`` (e.g. the paper's)."""
    rows = [(name, value, None) for name, value in result.designed().items()]
    if reference is not None:
        rows = [(n, v, getattr(reference, n)) for n, v, _ in rows]
    head = f"{'gain':<10}{'designed':>22}"
    if reference is not None:
        head += f"{reference_label:>22}"
    lines = [head]
    for name, value, ref in rows:
        line = f"{name:<10}{format_gain(value):>22}"
        if reference is not None:
            line += f"{format_gain(ref):>22}"
        lines.append(line)
    lines.append(
        f"λmin(P − γ²Q) = {result.min_eig:.6g} (margin {result.margin:g}), "
        f"γ = {result.inputs['gamma']:g}, certified γ = {result.certified_gamma:.6g}"
    )
    lines.extend(str(c) for c in result.conditions)
    lines.append(f"solver {result.solver}: {result.status}")
    return "\n".join(lines)
