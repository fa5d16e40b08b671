"""The compiled plane examples over their whole runs against the Python reference.

panda_plane and panda_wipe_plane are run on both paths over ``framework_runs.WHOLE_RUN``
seconds (each example's own duration by default) and held to 1e-9 in every logged array
(``framework_runs.check_the_whole_run``); the line and sphere examples are in
test_compiled_examples_line_sphere.py. Two files of about the same CI time (the Python runs of
the Panda/UR5 examples, ≈ 1–3 min each), so that the suite's two workers share them. The
stick–slip examples agree with the boundary layers of their Coulomb terms
(``robot.parameterization.coulomb_band``, ``plant.tangential_friction.coulomb_band``: without
them they part, rfc/0008's "Agreement reached", items (a), (b)); rfc/0008's agreement table
records the max |difference| reached per array. paper_ellipse's constraint is a user's Python
φ: it stays on the Python path (tests/test_compiled.py); the paper example's whole run is in
test_compiled_agreement.py.
"""

from __future__ import annotations

import pytest
from framework_runs import check_the_whole_run, compiled_marks

pytestmark = compiled_marks()


@pytest.mark.parametrize("name", ["panda_plane", "panda_wipe_plane"])
def test_the_example_agrees_over_the_whole_run(name):
    """Compiled (``auto``) against Python over the whole run: every logged array to 1e-9."""
    check_the_whole_run(name)
