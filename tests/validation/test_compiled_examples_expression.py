"""The compiled expression examples over their whole runs against the Python reference.

paper_ellipse (the paper's arm on an ellipse written as one line of φ) and panda_cylinder (the
Panda on a cylinder, a task-space path) run on both paths over ``framework_runs.WHOLE_RUN``
seconds (each example's own duration by default) and are held by their metrics
(``framework_runs.check_the_whole_run``: RMS e_m, RMS λ̃, max |φ|, θ̂ at the end, 1e-6
relative). Both paths call the same generated derivative functions; the surface friction's
contact normal N = A J_p⁺ is LAPACK's dgelss on the Python path and a 3×3 SVD after a QR on
the compiled one. ``slow`` (the Python runs take minutes): run by ``pytest -m slow
tests/validation -k expression``.
"""

from __future__ import annotations

import pytest
from framework_runs import check_the_whole_run, compiled_marks

pytestmark = compiled_marks()


@pytest.mark.parametrize("name", ["paper_ellipse", "panda_cylinder"])
def test_the_expression_example_agrees_over_the_whole_run(name):
    """Compiled (``auto``) against Python over the whole run, by its metrics (1e-6)."""
    check_the_whole_run(name)
