"""holoforce.simulation.compiled: the backend choice and runs of a few hundred steps, compiled
against Python.

The second stage of the agreement (rfc/0008, Decision 6; the kernels are the first,
tests/test_core_kernels.py, whole runs by their metrics the third, the ``slow`` set in
tests/validation): for every example the compiled path supports, the two logs of a run of
100–300 steps agree to 1e-9 in every array — 300 steps of kernels that agree to 1e-12, through
a closed loop that grows a difference by at most a few times over 0.3 s, with room for λ and
τ of tens of N. The examples it does not support run in Python under ``auto`` with the reason;
``compiled`` then raises BackendError; divergence keeps a partial log on both paths.
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from holoforce.compiled import core_module
from holoforce.exceptions import BackendError, DivergenceError
from holoforce.resources import data_dir
from holoforce.scenario import load_scenario
from holoforce.simulation import build_simulation
from holoforce.simulation.compiled import choose_backend, unsupported
from holoforce.simulation.log import REQUIRED

#: The module (holoforce.simulation.simulate is also the name of its function).
simulate_module = importlib.import_module("holoforce.simulation.simulate")
compiled_module = importlib.import_module("holoforce.simulation.compiled")

core, REASON = core_module()
needs_core = pytest.mark.skipif(core is None, reason=f"compiled core unavailable: {REASON}")

#: Agreement of the compiled and Python logs over a run of a few hundred steps (every array,
#: absolute; the figures reached are ≈ 1e-12).
AGREEMENT = 1e-9

#: The examples the compiled path does not run, and the reason ``auto`` gives: the
#: constraint of paper_ellipse_python is a user's Python φ (``kind = "python"``), which by issue
#: #13's own terms stays on the Python path (the core cannot call back into a user's function
#: per evaluation); paper_ellipse's same ellipse as an expression is compiled (issue #25).
NOT_COMPILED = {
    "paper_ellipse_python": "constraint kind CustomConstraint",
}

#: The examples the compiled path runs (constraint kind; the task-space q1d for the last three).
COMPILED = {
    "paper_two_link", "panda_plane", "panda_slot_line", "panda_wipe_plane", "ur5_sphere",
    "paper_ellipse", "panda_cylinder", "paper_joint_space",
}  # fmt: skip


def examples() -> list[str]:
    return sorted(p.stem for p in data_dir("examples").glob("*.toml"))


def run_both(name: str, overrides: dict):
    logs = {}
    for backend in ("python", "compiled"):
        sim = build_simulation(name, overrides={**overrides, "simulation.backend": backend})
        logs[backend] = sim.run()
    return logs["python"], logs["compiled"]


def diverge_on_both(name: str, overrides: dict) -> tuple[DivergenceError, DivergenceError]:
    """The DivergenceError of the Python and of the compiled run of one scenario."""
    errors = {}
    for backend in ("python", "compiled"):
        sim = build_simulation(name, overrides={**overrides, "simulation.backend": backend})
        with pytest.raises(DivergenceError) as err:
            sim.run()
        errors[backend] = err.value
    return errors["python"], errors["compiled"]


def max_differences(a, b) -> dict[str, float]:
    """max |a − b| per logged array (required and extra), after checking names and shapes."""
    assert list(a.extra) == list(b.extra)
    out = {}
    for name in (*REQUIRED, *a.extra):
        x, y = a[name], b[name]
        assert x.shape == y.shape and x.dtype == y.dtype, name
        out[name] = float(np.max(np.abs(x - y), initial=0.0))
    return out


def test_every_example_is_listed():
    """Each example is compiled or listed with its reason (a new example must pick a side)."""
    assert set(examples()) == COMPILED | set(NOT_COMPILED)
    assert not COMPILED & set(NOT_COMPILED)


@needs_core
@pytest.mark.parametrize("name", sorted(COMPILED))
def test_auto_compiles_the_example(name):
    sim = build_simulation(name, overrides={"simulation.duration": 0.01})
    assert choose_backend(sim).name == "compiled", unsupported(sim)


def test_a_python_constraint_stays_on_python():
    """paper_ellipse_python's φ is a user's Python function: auto runs it on Python, says why."""
    sim = build_simulation("paper_ellipse_python", overrides={"simulation.duration": 0.01})
    backend = choose_backend(sim)
    assert backend.name == "python"
    if core is not None:
        assert backend.reason.startswith("the nominal constraint kind CustomConstraint")
        assert "compiled: 'plane', 'line', 'sphere', 'point', 'expression'" in backend.reason


@pytest.mark.parametrize("name", sorted(NOT_COMPILED))
def test_auto_falls_back_with_the_reason(name):
    sim = build_simulation(name, overrides={"simulation.duration": 0.01})
    backend = choose_backend(sim)
    assert backend.name == "python"
    assert NOT_COMPILED[name] in backend.reason if core is not None else backend.reason


@pytest.mark.parametrize("name", sorted(NOT_COMPILED))
def test_compiled_refuses_what_it_does_not_run(name):
    sim = build_simulation(
        name, overrides={"simulation.duration": 0.01, "simulation.backend": "compiled"}
    )
    with pytest.raises(BackendError, match=r"simulation\.backend = 'compiled' cannot run"):
        sim.run()


def test_python_backend_is_the_reference():
    overrides = {"simulation.duration": 0.01, "simulation.backend": "python"}
    sim = build_simulation("paper_two_link", overrides=overrides)
    assert choose_backend(sim).name == "python"
    log = sim.run()
    assert log.meta["backend"]["name"] == "python"


def test_backend_key_is_checked():
    from holoforce.exceptions import ScenarioError

    with pytest.raises(ScenarioError, match="auto"):
        load_scenario("paper_two_link", overrides={"simulation.backend": "fortran"})


@pytest.mark.parametrize(
    "reason, overrides",
    [
        ("simulation.solver", {"simulation.solver": "pinocchio"}),
    ],
)
def test_unsupported_features_are_named(reason, overrides):
    sim = build_simulation("paper_two_link", overrides={"simulation.duration": 0.01, **overrides})
    assert reason in (unsupported(sim) or "")


@needs_core
@pytest.mark.parametrize(
    "overrides",
    [
        {},
        {"simulation.control_rate": 500.0},  # the zero-order hold
        {"controller.kind": "no_robust"},
        {"controller.kind": "no_adaptation"},
        {"controller.options.jacobian_at": "measured", "simulation.integrator": "rk2"},
        {"plant.tangential_friction.direction": "normal", "simulation.log_every": 7,
         "plant.unstructured.mass": 0.1, "plant.unstructured.coriolis": -0.2},
        {"controller.options.evaluate_at": "nominal_manifold"},
        {"controller.force_extension": "integral", "simulation.control_rate": 500.0},
        {"controller.force_extension": "composite"},
        {"controller.force_extension": "normal_adaptive"},
        {"controller.kind": "computed_torque"},
        # measurement noise (the same draws, passed in) and the force low-pass
        {"plant.noise.q": 1e-4, "plant.noise.dq": 1e-3, "plant.noise.lam": 0.05},
        {"plant.noise.q": 1e-4, "plant.noise.lam": 0.05, "simulation.control_rate": 500.0},
        {"plant.noise.force_lowpass_hz": 50.0},
        {"plant.noise.force_lowpass_hz": 50.0, "plant.noise.lam": 0.05,
         "simulation.control_rate": 500.0},
    ],
)  # fmt: skip
def test_paper_run_agrees(overrides):
    """The paper example, 0.3 s: every logged array within 1e-9 of the Python run."""
    py, cc = run_both("paper_two_link", {"simulation.duration": 0.3, **overrides})
    assert py.meta["backend"]["name"] == "python"
    assert cc.meta["backend"] == {"name": "compiled", "reason": ""}
    diffs = max_differences(py, cc)
    assert max(diffs.values()) <= AGREEMENT, diffs
    assert len(cc) == len(py)


@needs_core
@pytest.mark.parametrize(
    "overrides",
    [{}, {"robot.parameterization.kind": "standard"}, {"plant.friction.model": "sign"}],
)
def test_panda_plane_run_agrees(overrides):
    """The Panda (base parameters, stick–slip friction, surface friction), 0.2 s, to 1e-9."""
    py, cc = run_both("panda_plane", {"simulation.duration": 0.2, **overrides})
    assert cc.meta["backend"]["name"] == "compiled"
    diffs = max_differences(py, cc)
    assert max(diffs.values()) <= AGREEMENT, diffs


@needs_core
@pytest.mark.parametrize("name", ["panda_slot_line", "ur5_sphere", "panda_wipe_plane"])
def test_task_space_examples_agree(name):
    """The line (m = 2), the sphere and the task-space plane, 0.1 s: every array to 1e-9 (the
    wipe's joints at rest, q̇ᵢ = ±1e-20, inside its Coulomb band: rfc/0008)."""
    py, cc = run_both(name, {"simulation.duration": 0.1})
    assert cc.meta["backend"] == {"name": "compiled", "reason": ""}
    diffs = max_differences(py, cc)
    assert max(diffs.values()) <= AGREEMENT, diffs
    assert len(cc) == len(py) == 201


@needs_core
def test_a_trajectory_error_is_the_same_divergence(monkeypatch):
    """The task-space q1d asked past the time it was built for: the same TrajectoryError
    inside the run, time and partial log on both paths (the pre-run check is switched off,
    as in test_a_plant_error_is_the_same_divergence)."""
    monkeypatch.setattr(simulate_module, "_check_desired", lambda scn, controller: None)
    overrides = {"simulation.duration": 0.12, "desired.q1.duration": 0.02}
    sim = build_simulation("panda_slot_line", overrides=overrides)
    assert sim.controller.q1d.t_end < 0.12
    py, cc = diverge_on_both("panda_slot_line", overrides)
    assert "TrajectoryError: the task-space q1d was built for t in [0, " in str(py)
    assert str(py) == str(cc)
    assert py.time == cc.time
    assert max(max_differences(py.log, cc.log).values()) <= AGREEMENT


@needs_core
def test_the_log_is_the_cores_own_arrays_taken_once():
    """The core logs each signal in one block of its own (Run.layout: the Python side's
    _layout), and the Log's arrays are those blocks without a copy: contiguous, sharing one
    buffer, the rows the run logged; a second take raises."""
    sim = build_simulation("paper_two_link", overrides={"simulation.duration": 0.05})
    runner = compiled_module.core_run(core, sim)
    assert runner.layout() == [w for _, w in compiled_module._layout(sim.loop)]
    runner.advance(10**6)
    assert runner.done and not runner.status and runner.n_rows == 51
    blocks = runner.take_log()
    assert [b.shape for b in blocks] == [(51, w) for w in runner.layout()]
    assert all(b.flags.c_contiguous for b in blocks)
    assert len({id(b.base) for b in blocks}) == 1  # one owner of the buffer
    np.testing.assert_array_equal(blocks[0][:, 0], np.arange(51) * 1e-3)
    with pytest.raises(RuntimeError, match="already taken"):
        runner.take_log()
    log = sim.run()
    assert all(log[name].flags.c_contiguous for name in (*REQUIRED, *log.extra))
    np.testing.assert_array_equal(log.q, blocks[1])  # the same run, the same rows


@needs_core
def test_auto_takes_the_compiled_path_and_says_so():
    sim = build_simulation("paper_two_link", overrides={"simulation.duration": 0.01})
    assert choose_backend(sim).name == "compiled"
    from holoforce.outputs.summary import format_summary, summarize

    log = sim.run()
    assert "backend: compiled" in format_summary(summarize(log))


@needs_core
def test_divergence_keeps_a_partial_log_on_both():
    """A torque bound hit at 0.05 s: the same exception, time and rows on both paths."""
    py, cc = diverge_on_both(
        "paper_two_link", {"simulation.duration": 0.3, "simulation.max_torque": 30.0}
    )
    assert str(py) == str(cc)
    assert py.time == cc.time and py.log is not None and cc.log is not None
    assert max(max_differences(py.log, cc.log).values()) <= AGREEMENT
    assert cc.log.meta["diverged"]["message"] == py.log.meta["diverged"]["message"]


@needs_core
def test_a_plant_error_is_the_same_divergence(monkeypatch):
    """ψ* out of reach (a wall beyond the arm): ControlError inside the run on both paths.

    build_simulation refuses this desired motion before the run (its check of q1d at spaced
    times, tested in test_simulate.py); the check is switched off here to reach the run-time
    path, which a motion leaving the region between two check times still takes."""
    monkeypatch.setattr(simulate_module, "_check_desired", lambda scn, controller: None)
    py, cc = diverge_on_both(
        "paper_two_link",
        {"simulation.duration": 0.3, "desired.q1.amplitude": 3.0,
         "simulation.max_residual": 10.0, "simulation.max_torque": 1e9},
    )  # fmt: skip
    assert str(py).split(":")[1] == str(cc).split(":")[1]  # the same exception class name
    assert py.time == cc.time
    assert len(py.log) == len(cc.log)


@needs_core
def test_another_pinocchio_makes_the_core_unavailable(monkeypatch):
    """ABI safety: a core compiled against another Pinocchio is not used, and auto says why."""
    monkeypatch.setattr(core, "PINOCCHIO_VERSION", "0.0.1")
    module, reason = core_module()
    assert module is None and "built against Pinocchio 0.0.1" in reason
    sim = build_simulation("paper_two_link", overrides={"simulation.duration": 0.01})
    backend = choose_backend(sim)
    assert backend.name == "python" and "0.0.1" in backend.reason


def test_a_missing_core_falls_back_in_one_line(monkeypatch):
    """No extension (a machine without a compiler): auto runs Python and says so."""
    import sys

    import holoforce

    monkeypatch.delattr(holoforce, "_core", raising=False)
    monkeypatch.setitem(sys.modules, "holoforce._core", None)  # the import fails
    module, reason = core_module()
    assert module is None and reason.startswith("the compiled core is not built")
    assert "\n" not in reason
    sim = build_simulation(
        "paper_two_link", overrides={"simulation.duration": 0.01, "simulation.backend": "compiled"}
    )
    with pytest.raises(BackendError, match="not built"):
        sim.run()


def test_off_the_main_thread_a_run_is_one_core_call_and_gives_the_same_log():
    import threading

    from holoforce.simulation.compiled import PROGRESS_CHUNKS, chunk_steps

    assert chunk_steps(10_000) == 10_000 // PROGRESS_CHUNKS  # the main thread: Ctrl-C between
    assert chunk_steps(10_000, progress=print) == 10_000 // PROGRESS_CHUNKS
    assert chunk_steps(7) == 1
    got: dict = {}

    def in_a_thread():
        got["chunk"] = chunk_steps(10_000)
        got["with_progress"] = chunk_steps(10_000, progress=print)
        got["log"] = _short_compiled().run()

    worker = threading.Thread(target=in_a_thread)
    worker.start()
    worker.join()
    assert got["chunk"] == 10_000 and got["with_progress"] == 10_000 // PROGRESS_CHUNKS
    here = _short_compiled().run()
    for name in ("q", "dq", "lam", "tau", "theta_hat"):
        np.testing.assert_array_equal(getattr(got["log"], name), getattr(here, name))


def _short_compiled():
    if core_module()[0] is None:
        pytest.skip("the compiled core is not built")
    paper = data_dir("examples") / "paper_two_link.toml"
    return build_simulation(
        paper, overrides={"simulation.duration": 0.3, "simulation.backend": "compiled"}
    )
