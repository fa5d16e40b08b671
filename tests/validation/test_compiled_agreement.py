"""The compiled core over the paper example's whole 10 s run, against the Python reference.

The default run (``default_log``) takes the compiled path when the core is built (``backend =
"auto"``); the Python run of the same scenario must agree with it in every logged array to
1e-9 (rfc/0008-performance.md: at h = 1 ms the largest difference reached is ≈ 1e-12, in λ).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from framework_runs import paper_scenario

from holoforce.compiled import core_module
from holoforce.simulation import build_simulation
from holoforce.simulation.log import REQUIRED

core, REASON = core_module()
pytestmark = [
    pytest.mark.validation,
    pytest.mark.skipif(core is None, reason=f"compiled core unavailable: {REASON}"),
]

AGREEMENT = 1e-9


def test_the_paper_run_agrees_over_the_whole_run(default_log):
    assert default_log.meta["backend"] == {"name": "compiled", "reason": ""}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        py = build_simulation(paper_scenario({"simulation.backend": "python"})).run()
    assert py.meta["backend"]["name"] == "python"
    assert len(py) == len(default_log) == 10001
    assert list(py.extra) == list(default_log.extra)
    for name in (*REQUIRED, *py.extra):
        diff = float(np.max(np.abs(py[name] - default_log[name]), initial=0.0))
        assert diff <= AGREEMENT, (name, diff)
