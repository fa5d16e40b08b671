"""The compiled core over whole runs of the paper example and under each law option.

The paper example's default run (``default_log``) takes the compiled path when the core is
built (``backend = "auto"``); the Python run of the same scenario must agree with it by the
run's metrics (``framework_runs.check_metrics``: RMS e_m, RMS λ̃, max |φ|, θ̂ at the end,
1e-6 relative). paper_two_link (3 s) and panda_plane (1 s) run on both paths under each law
option the core compiles (and under noise with the force low-pass), held the same way. The
other examples' whole runs: test_compiled_examples_planes.py and
test_compiled_examples_line_sphere.py. The module is ``slow``: out of ``make test``, run by
``pytest -m slow tests/validation``.
"""

from __future__ import annotations

import warnings

import pytest
from framework_runs import check_metrics, paper_scenario

from holoforce.compiled import core_module
from holoforce.simulation import build_simulation

core, REASON = core_module()
pytestmark = [
    pytest.mark.slow,
    pytest.mark.validation,
    pytest.mark.skipif(core is None, reason=f"compiled core unavailable: {REASON}"),
]

def test_the_paper_run_agrees_over_the_whole_run(default_log):
    assert default_log.meta["backend"] == {"name": "compiled", "reason": ""}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        py = build_simulation(paper_scenario({"simulation.backend": "python"})).run()
    assert py.meta["backend"]["name"] == "python"
    assert len(py) == len(default_log) == 10001
    check_metrics(py, default_log, "paper_two_link")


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
    """paper_two_link (3 s) and panda_plane (1 s) with each option: the same metrics."""
    logs = {}
    for backend in ("python", "compiled"):
        overrides = {**options, "simulation.duration": duration, "simulation.backend": backend}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            logs[backend] = build_simulation(example, overrides=overrides).run()
    py, cc = logs["python"], logs["compiled"]
    assert cc.meta["backend"] == {"name": "compiled", "reason": ""}
    assert len(py) == len(cc)
    check_metrics(py, cc, f"{example} {options}")
