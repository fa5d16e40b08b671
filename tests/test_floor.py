"""The C++ floor of a compiled step (cpp/floor.cpp): the Pinocchio calls timed in C++.

Only what can fail without timing anything: the entries it returns (the compiled step itself,
"law", when the law is given), and its refusals of states, frames or law inputs that do not
fit (its times are the benchmark's, bench_backends.py).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from holoforce.compiled import core_module
from holoforce.constraints.compiled import core_constraint
from holoforce.control.compiled import core_law
from holoforce.simulation import build_simulation

core, reason = core_module()
pytestmark = pytest.mark.skipif(
    core is None or not hasattr(core, "floor_us"), reason=reason or "core without floor_us"
)

ENTRIES = {"step", "plant", "rnea", "regressor", "crba", "nle", "recursion"}


def _sim():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build_simulation("paper_two_link", overrides={"simulation.duration": 0.01})


def _paper():
    sim = _sim()
    ctrl, plant = sim.controller, sim.plant
    return (ctrl.constraint.robot.model, ctrl.constraint.frame_id, plant.robot.model,
            plant.constraint.frame_id)  # fmt: skip


def _floor(Q, DQ, *, frames=None, psi_calls=2, number=20, repeat=3, **recursion):
    nominal, fid_n, true, fid_t = _paper()
    fid_n, fid_t = frames or (fid_n, fid_t)
    return core.floor_us(nominal.saveToString(), fid_n, true.saveToString(), fid_t, Q, DQ,
                         psi_calls, False, number, repeat, **recursion)  # fmt: skip


@pytest.mark.parametrize(
    "recursion",
    [{}, {"recursive": True, "product_columns": 2},
     {"recursive": True, "product_columns": 1, "shared_placements": True}],
)  # fmt: skip
def test_every_entry_is_a_positive_time(recursion):
    """Both forms of the law's regressor work (the recursion of its products, with the columns
    of W it is asked for, or the two joint torque regressors); one recursion call beside."""
    rng = np.random.default_rng(0)
    times = _floor(rng.uniform(-1, 1, (4, 2)), rng.uniform(-1, 1, (4, 2)), **recursion)
    assert set(times) == ENTRIES
    assert all(math.isfinite(v) and v > 0 for v in times.values())


@pytest.mark.parametrize(
    ("Q", "DQ", "kwargs"),
    [
        (np.zeros((3, 3)), np.zeros((3, 3)), {}),  # the paper's arm has 2 joints
        (np.zeros((3, 2)), np.zeros((2, 2)), {}),  # as many q as dq
        (np.zeros((0, 2)), np.zeros((0, 2)), {}),  # at least one state
        (np.zeros((3, 2)), np.zeros((3, 2)), {"frames": (10_000, 0)}),
        (np.zeros((3, 2)), np.zeros((3, 2)), {"psi_calls": -1}),
        (np.zeros((3, 2)), np.zeros((3, 2)), {"number": 0}),
        (np.zeros((3, 2)), np.zeros((3, 2)), {"recursive": True, "product_columns": -1}),
    ],
)
def test_states_and_frames_that_do_not_fit_are_refused(Q, DQ, kwargs):
    with pytest.raises(ValueError, match="floor: "):
        _floor(Q, DQ, **kwargs)


def _law_inputs(rows: int):
    """The compiled paper law and a t, q, q̇, x per row (near its initial state), λ."""
    ctrl = _sim().controller
    rng = np.random.default_rng(1)
    Q = ctrl.constraint.reference_q + 0.01 * rng.standard_normal((rows, 2))
    X = ctrl.initial_state() + 0.1 * rng.standard_normal((rows, ctrl.state_size))
    return core_law(core, ctrl), np.linspace(0.0, 0.1, rows), Q, rng.standard_normal((rows, 2)), X


def test_the_compiled_step_is_timed_beside_its_floor():
    """Given the compiled law, its step (compute + derivative at each state) is one more
    entry, "law", timed in the same interleaved repeats; the floor's ψ* evaluations are then
    the step's own at each state (their mean, "psi_evaluations"), not psi_calls: those of
    the same ψ solve, counted on a compiled constraint at the same states."""
    law, T, Q, DQ, X = _law_inputs(4)
    times = _floor(Q, DQ, law=law, T=T, X=X, lam=np.array([5.0]), psi_calls=0)
    assert set(times) == ENTRIES | {"law", "psi_evaluations"}
    assert all(math.isfinite(v) and v > 0 for v in times.values())
    cc = core_constraint(core, _sim().controller.constraint)
    counts = []
    for t, q in zip(T, Q, strict=True):
        before = cc.newton_evaluations
        cc.psi_from_state(q, float(t))
        counts.append(cc.newton_evaluations - before)
    assert times["psi_evaluations"] == pytest.approx(np.mean(counts), abs=1e-12)


@pytest.mark.parametrize(
    "change", [{"T": np.zeros(3)}, {"X": np.zeros((4, 2))}, {"lam": np.zeros(2)}],
    ids=["a t short", "x of the wrong size", "two forces for m = 1"],
)
def test_law_inputs_that_do_not_fit_are_refused(change):
    law, T, Q, DQ, X = _law_inputs(4)
    given = {"T": T, "X": X, "lam": np.array([5.0]), **change}
    with pytest.raises(ValueError, match="floor: the law's T, X and lam do not fit"):
        _floor(Q, DQ, law=law, **given)
