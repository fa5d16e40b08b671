"""The compiled plane examples over their whole runs against the Python reference.

panda_plane and panda_wipe_plane are run on both paths over ``framework_runs.WHOLE_RUN``
seconds (each example's own duration by default) and held by their metrics
(``framework_runs.check_the_whole_run``: RMS e_m, RMS λ̃, max |φ|, θ̂ at the end, 1e-6
relative); the line and sphere examples are in test_compiled_examples_line_sphere.py. Both
files are ``slow`` (the Python runs of the Panda/UR5 examples, ≈ 1–3 min each): out of
``make test``, run by ``pytest -m slow tests/validation``. The
stick–slip examples keep the boundary layers of their Coulomb terms
(``robot.parameterization.coulomb_band``, ``plant.tangential_friction.coulomb_band``; why:
rfc/0008, Decision 6); each run prints the largest per-array difference beside the metrics'.
The expression examples (paper_ellipse, panda_cylinder) are in
test_compiled_examples_expression.py; the paper example's whole run is in
test_compiled_agreement.py.
"""

from __future__ import annotations

import pytest
from framework_runs import check_the_whole_run, compiled_marks

pytestmark = compiled_marks()


@pytest.mark.parametrize("name", ["panda_plane", "panda_wipe_plane"])
def test_the_example_agrees_over_the_whole_run(name):
    """Compiled (``auto``) against Python over the whole run, by its metrics (1e-6)."""
    check_the_whole_run(name)
