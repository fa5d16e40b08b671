"""The compiled core over whole runs of every example, against the Python reference.

The paper example's default run (``default_log``) takes the compiled path when the core is
built (``backend = "auto"``); the Python run of the same scenario must agree with it in every
logged array to 1e-9 (rfc/0008-performance.md: at h = 1 ms the largest difference reached is
≈ 1e-12, in λ). Every other example that the compiled path runs is run on both paths over
``WHOLE_RUN`` seconds (each example's own duration by default) and held to the same figure;
three do not reach it over 10 s (``NOT_REACHED``: expected failures, with the cause), and two
of those reach it without the cause (``CASES``). rfc/0008's agreement table records the max
|difference| reached per array. paper_ellipse's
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

#: Why an example's own whole run does not reach 1e-9 (measured over 10 s, rfc/0008's
#: "Agreement reached"), and the time (s) from which an array first differs by more: a run
#: that long is an expected failure (strict: a fix shows).
NOT_REACHED = {
    "panda_plane": (
        4.719,
        "from t ≈ 4.7 s six joints are stuck at once: the Karnopp system S (7×7, cond ≤ 1e10 "
        "accepted by stiction.solve_sticking) amplifies round-off (Eigen's LLT and LU beside "
        "LAPACK's) and the stick–slip transitions that follow part the runs (λ 0.19 N, τ 1e-2)",
    ),
    "panda_wipe_plane": (
        0.0,  # its q1d is built for the run's duration: 10 s part at 0.0315 s, 0.03 s at once
        "sign(q̇ᵢ) of the joints at rest (q̇ᵢ = ±1e-20, round-off) in the base model's Coulomb "
        "columns, which θ̂ integrates (λ 1.6e-6, τ 2.7e-6)",
    ),
    "ur5_sphere": (
        1.27,
        "sign(q̇ᵢ) of wrist 3, which does not move tool0's origin (τ 1.5e-4, θ̂ 3.2e-5), and "
        "one step whose φ lands on either side of the projection's tolerance 1e-12 (λ 1.6e-9)",
    ),
}

#: The overrides that drop the joint friction columns sign(q̇ᵢ) of an example's base model.
WITHOUT_SIGN = {"robot.parameterization.friction": "none"}

#: The comparisons: (example, overrides, the plant's projection tolerance or None). Each
#: example's own settings; then the two whose gap is sign(q̇) of joints at rest, without those
#: columns (and, for the sphere, with the projection's tolerance at 1e-14, so that the step
#: that lands on either side of it moves λ by β² (A M⁻¹ Aᵀ)⁻¹ · 1e-14 only).
CASES = [
    ("panda_plane", {}, None),
    ("panda_slot_line", {}, None),
    ("panda_wipe_plane", {}, None),
    ("ur5_sphere", {}, None),
    ("panda_wipe_plane", WITHOUT_SIGN, None),
    ("ur5_sphere", WITHOUT_SIGN, 1e-14),
]


def case_params():
    for name, overrides, tol in CASES:
        marks = []
        if name in NOT_REACHED and not overrides:
            since, reason = NOT_REACHED[name]
            long_run = WHOLE_RUN is None or since <= WHOLE_RUN
            marks = [pytest.mark.xfail(long_run, reason=reason, strict=True)]
        label = name + ("" if not overrides else "-without_sign")
        yield pytest.param(name, overrides, tol, marks=marks, id=label)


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


@pytest.mark.parametrize("name, overrides, tol", list(case_params()))
def test_the_example_agrees_over_the_whole_run(name, overrides, tol):
    """Compiled (``auto``) against Python over the whole run: every logged array to 1e-9."""
    overrides = dict(overrides)
    if WHOLE_RUN is not None:
        overrides["simulation.duration"] = WHOLE_RUN
    logs = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for backend in ("auto", "python"):
            sim = build_simulation(name, overrides={**overrides, "simulation.backend": backend})
            if tol is not None:
                sim.plant.projection_tol = tol  # read by both paths (core_plant)
            logs[backend] = sim.run()
    cc, py = logs["auto"], logs["python"]
    assert cc.meta["backend"] == {"name": "compiled", "reason": ""}
    assert py.meta["backend"]["name"] == "python"
    assert len(py) == len(cc) and cc.t[-1] == py.t[-1]
    assert abs(cc.t[-1] - (sim.options.t0 + sim.options.duration)) < 1e-9  # the whole run
    diffs = max_differences(py, cc)
    print(name, overrides, diffs)
    for key, diff in diffs.items():
        assert diff <= AGREEMENT, (key, diff)
