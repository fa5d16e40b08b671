"""The compiled core over whole runs of every example, against the Python reference.

The paper example's default run (``default_log``) takes the compiled path when the core is
built (``backend = "auto"``); the Python run of the same scenario must agree with it in every
logged array to 1e-9 (rfc/0008-performance.md: at h = 1 ms the largest difference reached is
≈ 1e-12, in λ). Every other example that the compiled path runs is run on both paths over
``WHOLE_RUN`` seconds (each example's own duration by default) and held to the same figure;
rfc/0008's agreement table records the max |difference| reached per array. paper_ellipse's
constraint is a user's Python φ: it stays on the Python path (tests/test_compiled.py).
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

#: The length of the examples' runs (s): None runs each example's own duration (10 s: ≈ 6 min
#: of CI time for the three Panda/UR5 examples, their Python runs most of it); a number
#: shortens every run to it.
WHOLE_RUN: float | None = None

#: The examples beside the paper's that the compiled path runs (tests/test_compiled.py).
EXAMPLES = ["panda_plane", "panda_slot_line", "panda_wipe_plane", "ur5_sphere"]


def max_differences(py, cc) -> dict[str, float]:
    """max |py − cc| per logged array (required and extra), after the names and shapes."""
    assert list(py.extra) == list(cc.extra)
    out = {}
    for name in (*REQUIRED, *py.extra):
        assert py[name].shape == cc[name].shape, name
        out[name] = float(np.max(np.abs(py[name] - cc[name]), initial=0.0))
    return out


def test_the_paper_run_agrees_over_the_whole_run(default_log):
    assert default_log.meta["backend"] == {"name": "compiled", "reason": ""}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        py = build_simulation(paper_scenario({"simulation.backend": "python"})).run()
    assert py.meta["backend"]["name"] == "python"
    assert len(py) == len(default_log) == 10001
    diffs = max_differences(py, default_log)
    print("paper_two_link", diffs)
    for name, diff in diffs.items():
        assert diff <= AGREEMENT, (name, diff)


#: The law's options and force extensions compiled after the paper example (rfc/0008).
OPTIONS = [
    {"controller.options.evaluate_at": "nominal_manifold"},
    {"controller.force_extension": "integral"},
    {"controller.force_extension": "composite"},
    {"controller.force_extension": "normal_adaptive"},
    {"controller.kind": "computed_torque"},
    {"plant.noise.q": 1e-4, "plant.noise.lam": 0.05, "plant.noise.force_lowpass_hz": 50.0},
]


@pytest.mark.parametrize("example, duration", [("paper_two_link", 3.0), ("panda_plane", 1.0)])
@pytest.mark.parametrize("options", OPTIONS, ids=lambda o: "-".join(map(str, o.values())))
def test_the_law_options_agree(example, duration, options):
    """paper_two_link (3 s) and panda_plane (1 s) with each option: every array within 1e-9."""
    logs = {}
    for backend in ("python", "compiled"):
        overrides = {**options, "simulation.duration": duration, "simulation.backend": backend}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            logs[backend] = build_simulation(example, overrides=overrides).run()
    py, cc = logs["python"], logs["compiled"]
    assert cc.meta["backend"] == {"name": "compiled", "reason": ""}
    assert len(py) == len(cc)
    assert list(py.extra) == list(cc.extra)
    for name in (*REQUIRED, *py.extra):
        diff = float(np.max(np.abs(py[name] - cc[name]), initial=0.0))
        assert diff <= AGREEMENT, (name, diff)


@pytest.mark.parametrize("name", EXAMPLES)
def test_the_example_agrees_over_the_whole_run(name):
    """Compiled (``auto``) against Python over the whole run: every logged array to 1e-9."""
    overrides = {} if WHOLE_RUN is None else {"simulation.duration": WHOLE_RUN}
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
