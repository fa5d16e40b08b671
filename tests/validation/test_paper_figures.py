"""The paper run's figures are today's: its metrics and θ̂(10) as recorded before the resolved
records (rfc/0017-resolved-records.md), to 1e-9 relative, on both backends.

``paper_figures.json`` holds the summary of ``holoforce run paper_two_link`` on each backend
(``--set simulation.backend=python`` and the compiled default) at the commit it names. A change
of the records' plumbing (how a gain reaches the law, a default reaches the plant) must not move
a figure; a change of the physics does, and then records new figures with its reason.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from framework_runs import paper_scenario

from holoforce.compiled import core_module
from holoforce.outputs.summary import summarize
from holoforce.simulation import build_simulation

pytestmark = pytest.mark.validation

REFERENCE = json.loads((Path(__file__).parent / "paper_figures.json").read_text())

#: Figures compared relatively (max |φ| is round-off, ≈ 4e-16: compared absolutely).
RELATIVE = 1e-9
PHI_ABSOLUTE = 1e-12


def _run(backend: str) -> dict:
    sim = build_simulation(paper_scenario({"simulation.backend": backend}))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        log = sim.run()
    assert log.meta["backend"]["name"] == backend
    return summarize(log)


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_the_paper_run_keeps_its_figures(backend):
    if backend == "compiled" and core_module()[0] is None:
        pytest.skip(f"the compiled core is not available: {core_module()[1]}")
    got, want = _run(backend), REFERENCE[backend]
    assert got["samples"] == want["samples"]
    for name, value in want.items():
        if name in ("samples", "max_phi"):
            continue
        np.testing.assert_allclose(got[name], value, rtol=RELATIVE, atol=0.0, err_msg=name)
    assert abs(got["max_phi"] - want["max_phi"]) <= PHI_ABSOLUTE
