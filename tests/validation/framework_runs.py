"""The framework's side of the validation: the paper's scenario and its smooth variant, built
through holoforce's public API (``load_scenario``, ``build_simulation``, ``make_controller``,
``ClosedLoop``, ``run``). The closed-form side is ``paper_closed_form`` (no holoforce import).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from holoforce.compiled import core_module
from holoforce.control import make_controller
from holoforce.models import PaperTwoLinkParameterization
from holoforce.robot import CustomParameterization
from holoforce.scenario import load_scenario
from holoforce.simulation import ClosedLoop, build_simulation, run
from holoforce.simulation.log import REQUIRED

#: Overrides that remove every discontinuous or fast term of the paper's plant
#: (docs/example.md#disturbance): Coulomb and Stribeck joint friction, Coulomb friction on the
#: wall, d0 = 0.2 sin 200t.
#: Viscous friction (joint and wall) and the moving wall stay.
SMOOTH_PLANT = {
    "plant.friction.coulomb": 0.0,
    "plant.friction.stribeck_magnitude": 0.0,
    "plant.tangential_friction.coulomb": 0.0,
    "plant.disturbance": 0.0,
}

#: Baselines of the controller issue, run on the same scenario as the paper's law.
BASELINES = ("no_robust", "no_adaptation", "computed_torque")


def paper_scenario(overrides=None):
    """examples/paper_two_link.toml with dotted-key overrides."""
    return load_scenario(None, overrides=overrides)


def smooth_parameterization(kappa: float = 0.8) -> CustomParameterization:
    """The paper's regressor with its sign(q̇) column set to zero (a smooth law, θ̂6 frozen)."""
    paper = PaperTwoLinkParameterization(kappa=kappa)

    def regressor(q, dq, u, du):
        Y = paper.regressor(q, dq, u, du)
        Y[:, 5] = 0.0
        return Y

    return CustomParameterization(regressor, paper.parameters(), paper.names, nv=2)


def build_smooth(overrides=None):
    """The paper's scenario, smooth plant, with the sign column removed from the law's Y.

    Returns ``(simulation, loop)``: the framework's Simulation (plant, constraint, signals)
    and a ClosedLoop whose controller is the generic law on the smooth regressor.
    """
    sim = build_simulation(paper_scenario({**SMOOTH_PLANT, **(overrides or {})}))
    section = sim.scenario.controller
    controller = make_controller(
        "paper",
        robot=sim.robot,
        parameterization=smooth_parameterization(sim.scenario.robot.parameterization.kappa),
        constraint=sim.constraint.nominal,
        q1d=sim.q1d,
        lambda_d=sim.lambda_d,
        gains=section.gains,
        options=section.options,
    )
    loop = ClosedLoop(sim.plant, controller, sim.q1d, sim.lambda_d)
    return sim, loop


def run_smooth(step: float, duration: float = 10.0, log_every: int = 1):
    """The framework's smooth closed loop (see :func:`build_smooth`) at a given step."""
    sim, loop = build_smooth(
        {"simulation.step": step, "simulation.duration": duration,
         "simulation.log_every": log_every}
    )  # fmt: skip
    return run(loop, sim.q0, sim.dq0, sim.options, meta=sim.meta)


def max_differences(py, cc) -> dict[str, float]:
    """max |py − cc| per logged array (required and extra) of two logs of one scenario (the
    compiled and Python paths), after their names and shapes."""
    assert list(py.extra) == list(cc.extra)
    out = {}
    for name in (*REQUIRED, *py.extra):
        assert py[name].shape == cc[name].shape, name
        out[name] = float(np.max(np.abs(py[name] - cc[name]), initial=0.0))
    return out


#: Whole runs are held by their metrics (issue #24, "agreement by stage"): RMS e_m, RMS λ̃,
#: max |φ| and θ̂ at the end, each within this figure relative to its size (max |φ| to
#: this figure absolute: it is round-off, ≈ 1e-16, on both paths). The kernels are held at
#: 1e-12 (tests/test_core_kernels.py) and runs of a few hundred steps at 1e-9 in every array
#: (tests/test_compiled.py); over 10 s a sign(q̇) switching one step apart on the two paths
#: moves the arrays more than that, but not what the run measures.
METRICS_AGREEMENT = 1e-6

#: The metrics a whole run is held by (outputs/summary.py keys).
WHOLE_RUN_METRICS = ("rms_e_m", "rms_lam_err", "max_phi", "theta_hat_final")

#: The length of the examples' whole-run comparisons (s): None runs each example's own
#: duration (10 s); a number shortens every run to it (test_compiled_examples_*.py).
WHOLE_RUN: float | None = None


def compiled_marks() -> list:
    """The marks of a whole-run comparison module: ``slow`` (out of ``make test``; run them with
    ``pytest -m slow tests/validation``), validation, and skipped (with the reason) where the
    core is not built."""
    core, reason = core_module()
    return [
        pytest.mark.slow,
        pytest.mark.validation,
        pytest.mark.skipif(core is None, reason=f"compiled core unavailable: {reason}"),
    ]


def metric_differences(py, cc) -> dict[str, float]:
    """‖py − cc‖∞ / max(‖py‖∞, 1e-300) per whole-run metric (θ̂ at the end as a vector: relative
    to its size, not entry by entry — an entry the run leaves at round-off, e.g. 3e-44 on
    panda_slot_line, has no relative digits to agree in); max |φ| absolute."""
    from holoforce.outputs.summary import summarize

    a, b = summarize(py), summarize(cc)
    out = {}
    for key in WHOLE_RUN_METRICS:
        x, y = np.atleast_1d(np.asarray(a[key], float)), np.atleast_1d(np.asarray(b[key], float))
        scale = 1.0 if key == "max_phi" else max(float(np.abs(x).max()), 1e-300)
        out[key] = float(np.abs(x - y).max() / scale)
    return out


def check_metrics(py, cc, label: str) -> dict[str, float]:
    """Assert the two whole runs agree by their metrics (:data:`METRICS_AGREEMENT`); print
    those differences and the largest per-array one (for the record, not asserted)."""
    diffs = metric_differences(py, cc)
    arrays = max_differences(py, cc)
    print(label, diffs, "largest array difference:", max(arrays.items(), key=lambda kv: kv[1]))
    for key, diff in diffs.items():
        assert diff <= METRICS_AGREEMENT, (key, diff)
    return diffs


def check_the_whole_run(name: str, duration: float | None = WHOLE_RUN) -> dict[str, float]:
    """Run example ``name`` compiled (``auto``) and in Python over its whole run (or
    ``duration`` s), assert their metrics agree (:func:`check_metrics`) and return the
    relative difference per metric."""
    overrides = {} if duration is None else {"simulation.duration": duration}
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
    return check_metrics(py, cc, name)
