"""Every compiled example beside the paper's, over its whole run, against the Python reference.

Each example that the compiled path runs is run on both paths over ``WHOLE_RUN`` seconds (each
example's own duration by default) and held to 1e-9 in every logged array (the stick–slip
examples with the surface's Coulomb boundary layer, ``plant.tangential_friction.coulomb_band``:
without it panda_plane parts from t ≈ 4.72 s, rfc/0008's "Agreement reached", item (a)).
rfc/0008's agreement table records the max |difference| reached per array. paper_ellipse's
constraint is a user's Python φ: it stays on the Python path (tests/test_compiled.py). A file
of its own so that the suite's workers run it beside test_compiled_agreement.py.
"""

from __future__ import annotations

import warnings

import pytest
from framework_runs import max_differences

from holoforce.compiled import core_module
from holoforce.simulation import build_simulation

core, REASON = core_module()
pytestmark = [
    pytest.mark.validation,
    pytest.mark.skipif(core is None, reason=f"compiled core unavailable: {REASON}"),
]

AGREEMENT = 1e-9

#: The length of the examples' runs (s): None runs each example's own duration (10 s: ≈ 6 min
#: of CI time for the three Panda/UR5 examples, their Python runs most of it); a number
#: shortens every run to it.
WHOLE_RUN: float | None = None

#: The examples compared, each with its own settings.
CASES = ["panda_plane", "panda_slot_line", "panda_wipe_plane", "ur5_sphere"]


@pytest.mark.parametrize("name", CASES)
def test_the_example_agrees_over_the_whole_run(name):
    """Compiled (``auto``) against Python over the whole run: every logged array to 1e-9."""
    overrides = {}
    if WHOLE_RUN is not None:
        overrides["simulation.duration"] = WHOLE_RUN
    logs = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for backend in ("auto", "python"):
            sim = build_simulation(name, overrides={**overrides, "simulation.backend": backend})
            logs[backend] = sim.run()
    cc, py = logs["auto"], logs["python"]
    assert cc.meta["backend"] == {"name": "compiled", "reason": ""}
    assert py.meta["backend"]["name"] == "python"
    assert len(py) == len(cc) and cc.t[-1] == py.t[-1]
    assert abs(cc.t[-1] - (sim.options.t0 + sim.options.duration)) < 1e-9  # the whole run
    diffs = max_differences(py, cc)
    print(name, diffs)
    for key, diff in diffs.items():
        assert diff <= AGREEMENT, (key, diff)
