"""How a constraint's derivatives are computed, in one line for the CLI, the summary and the report.

A :class:`~holoforce.constraints.custom.CustomConstraint` without exact callables (an opaque
Python φ) takes central differences: per evaluation 2n calls of φ for A, 2 for ∂φ/∂t and 3 for
the drift (second differences, step 1e-4) — the drift then accurate to about 1e-8, A to about
1e-10. :func:`finite_difference_note` says so, with the cost and the accuracy, and points to the
expression kind, which derives them exactly and compiles them.
"""

from __future__ import annotations

from .constraint import Constraint

#: Where the expression kind is documented (in the note).
GUIDE = "docs/guides/own-constraint.md"


def finite_difference_calls(constraint: Constraint) -> int:
    """Extra φ calls per constraint evaluation of a fully finite-difference φ: 2n + 2 + 3."""
    return 2 * constraint.n + 2 + 3


def finite_difference_note(uc) -> str | None:
    """One line when the nominal or the true constraint uses finite differences, else None.

    ``uc``: an :class:`~holoforce.constraints.uncertainty.UncertainConstraint` (or a
    :class:`Constraint`).
    """
    parts = [("nominal", uc.nominal), ("true", uc.true)] if hasattr(uc, "nominal") else []
    if not parts:
        parts = [("", uc)]
    used = [label for label, c in parts if getattr(c, "uses_finite_differences", False)]
    if not used:
        return None
    c = dict(parts)[used[0]]
    which = " and ".join(used) if used[0] else ""
    return (
        f"the {which + ' ' if which else ''}constraint's derivatives are finite differences "
        f"(up to {finite_difference_calls(c)} more φ calls per evaluation, drift accurate to "
        f'≈ 1e-8, A to ≈ 1e-10): write φ as kind = "expression" to get them exact and '
        f"compiled ({GUIDE})"
    )
