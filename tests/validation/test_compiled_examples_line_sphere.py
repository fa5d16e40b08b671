"""The compiled line and sphere examples over their whole runs against the Python reference.

panda_slot_line (a line, m = 2) and ur5_sphere are run on both paths over
``framework_runs.WHOLE_RUN`` seconds (each example's own duration by default) and held by their
metrics (``framework_runs.check_the_whole_run``: 1e-6 relative; ``slow``, out of
``make test``); the plane examples are in test_compiled_examples_planes.py.
"""

from __future__ import annotations

import pytest
from framework_runs import check_the_whole_run, compiled_marks

pytestmark = compiled_marks()


@pytest.mark.parametrize("name", ["panda_slot_line", "ur5_sphere"])
def test_the_example_agrees_over_the_whole_run(name):
    """Compiled (``auto``) against Python over the whole run, by its metrics (1e-6)."""
    check_the_whole_run(name)
