"""Every compiled example beside the paper's, over its whole run, against the Python reference.

Each example that the compiled path runs is run on both paths over ``WHOLE_RUN`` seconds (each
example's own duration by default) and held to 1e-9 in every logged array; three do not reach
it over 10 s (``NOT_REACHED``: strict expected failures from the time their gap first exceeds
it, with the cause), and all three reach it without the cause (``CASES``). rfc/0008's
agreement table records the max |difference| reached per array. paper_ellipse's constraint is
a user's Python φ: it stays on the Python path (tests/test_compiled.py). A file of its own so
that the suite's workers run it beside test_compiled_agreement.py.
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

#: Why an example's own whole run does not reach 1e-9 (measured over 10 s, rfc/0008's
#: "Agreement reached"), and the time (s) from which an array first differs by more: a run
#: that long is an expected failure (strict: a fix shows).
NOT_REACHED = {
    "panda_plane": (
        4.721,
        "the surface's Coulomb friction ϑ3 w/‖w‖ (0.5 N) as the tool comes to rest along the "
        "plane (‖w‖ ≈ 1e-5 m/s from t ≈ 4.71 s, a gain ϑ3/‖w‖ ≈ 5e4 N·s/m): the stick–slip "
        "chatter of six joints held in the Karnopp band amplifies round-off ×10 every few "
        "steps (λ 0.11 N, τ 1e-2); the Python run itself parts so from a 1e-14 change",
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

#: The override that drops the surface's Coulomb friction ϑ3 w/‖w‖ (its viscous part stays).
WITHOUT_SURFACE_COULOMB = {"plant.tangential_friction.coulomb": 0.0}

#: The test ids' suffixes of the overrides.
LABELS = {"": "", repr(WITHOUT_SIGN): "-without_sign",
          repr(WITHOUT_SURFACE_COULOMB): "-without_surface_coulomb"}  # fmt: skip

#: The comparisons: (example, overrides, the plant's projection tolerance or None). Each
#: example's own settings; then the two whose gap is sign(q̇) of joints at rest, without those
#: columns (and, for the sphere, with the projection's tolerance at 1e-14, so that the step
#: that lands on either side of it moves λ by β² (A M⁻¹ Aᵀ)⁻¹ · 1e-14 only), and the plane
#: without the surface's Coulomb friction (its stick–slip episodes of six joints stay).
CASES = [
    ("panda_plane", {}, None),
    ("panda_slot_line", {}, None),
    ("panda_wipe_plane", {}, None),
    ("ur5_sphere", {}, None),
    ("panda_wipe_plane", WITHOUT_SIGN, None),
    ("ur5_sphere", WITHOUT_SIGN, 1e-14),
    ("panda_plane", WITHOUT_SURFACE_COULOMB, None),
]


def case_params():
    for name, overrides, tol in CASES:
        marks = []
        if name in NOT_REACHED and not overrides:
            since, reason = NOT_REACHED[name]
            long_run = WHOLE_RUN is None or since <= WHOLE_RUN
            marks = [pytest.mark.xfail(long_run, reason=reason, strict=True)]
        label = name + LABELS[repr(overrides) if overrides else ""]
        yield pytest.param(name, overrides, tol, marks=marks, id=label)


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
