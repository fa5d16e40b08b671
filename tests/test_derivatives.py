"""The one-line note of an opaque φ's finite differences (CLI, summary and report show it)."""

import numpy as np

from holoforce.constraints import CustomConstraint, UncertainConstraint
from holoforce.constraints.derivatives import finite_difference_calls, finite_difference_note


def _circle(robot, **derivatives):
    def phi(q, t):
        p = robot.frame_position(q, "ee")
        return np.array([np.hypot(p[0] - 0.3, p[2] - 0.2) - 1.2])

    return CustomConstraint(
        robot, 1, phi, frame="ee", partition=["joint2"], reference_q=[0.3, 1.5], **derivatives
    )


#: Every derivative of ``_circle`` given (zeros: only their presence matters here).
EXACT = {
    "jacobian": lambda q, t: np.zeros((1, 2)),
    "drift": lambda q, dq, t: np.zeros(1),
    "jacobian_dot": lambda q, dq, t: np.zeros((1, 2)),
    "time_invariant": True,
}


def test_an_opaque_phi_says_what_its_differences_cost_and_where_to_go(paper):
    c = _circle(paper)
    note = finite_difference_note(UncertainConstraint.exact(c))
    assert finite_difference_calls(c) == 2 * 2 + 5
    assert "nominal and true constraint's derivatives are finite differences" in note
    assert "up to 9 more φ calls" in note and "≈ 1e-8" in note
    assert 'kind = "expression"' in note and "own-constraint.md" in note


def test_exact_derivatives_give_no_note(paper):
    c = _circle(paper, **EXACT)
    assert not c.uses_finite_differences
    assert finite_difference_note(UncertainConstraint.exact(c)) is None
    assert finite_difference_note(c) is None


def test_only_the_true_part_named_when_only_it_differs(paper):
    exact = _circle(paper, **EXACT)
    note = finite_difference_note(UncertainConstraint(exact, _circle(paper)))
    assert note.startswith("the true constraint's derivatives")
