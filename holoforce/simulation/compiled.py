"""The compiled backend: the same closed loop run by ``holoforce._core`` (C++, Pinocchio's C++ API).

Python is the reference (rfc/0008-performance.md, Decision 3). ``simulation.backend``
picks the path:

* ``"python"`` — the Python closed loop (:func:`holoforce.simulation.closed_loop.run`);
* ``"compiled"`` — the compiled one, or :class:`~holoforce.exceptions.BackendError` naming what
  it cannot run (the core not built, built against another Pinocchio, a feature not compiled);
* ``"auto"`` (default) — compiled where the scenario allows it, else Python with the reason.

:func:`unsupported` is the ONE place that decides what the compiled path runs; the log's
``meta["backend"]`` and the run's summary say which path ran and why. Both paths share the
model (passed through Pinocchio's serialisation, so locked joints and perturbed true robots
come along), the records of each part (the core builds its parameter structs from their
mappings, field by field, and refuses a field or value it does not know, by name) and the
initial state, and fill the same log arrays; the agreement tests hold kernels, short runs and
whole runs' metrics at stated tolerances (tests/test_core_kernels.py, tests/test_compiled.py).
"""

from __future__ import annotations

import dataclasses
import threading
import time
from dataclasses import dataclass
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from ..compiled import core_module, core_signal, core_struct, flat_terms, unknown_to_core
from ..constraints.compiled import constraint_unsupported, core_constraint
from ..constraints.derivatives import finite_difference_note
from ..control.compiled import core_law, extension_signals, law_unsupported
from ..exceptions import BackendError, DivergenceError, RunInterrupted
from ..scenario.plant import FrictionSpec, TangentialFrictionSpec, UnstructuredSpec
from .closed_loop import ClosedLoop, run_meta
from .disturbance import SignalDisturbance
from .log import Log

if TYPE_CHECKING:  # pragma: no cover
    from .simulate import Simulation

@dataclass(frozen=True)
class Backend:
    """The path a run takes: ``name`` ("compiled" or "python") and why (empty when asked)."""

    name: str
    reason: str = ""

    def describe(self) -> str:
        """``"compiled"`` or ``"python (reason)"`` (the summary line's text)."""
        return self.name if not self.reason else f"{self.name} ({self.reason})"

    def to_dict(self) -> dict:
        return {"name": self.name, "reason": self.reason}


def choose_backend(sim: Simulation) -> Backend:
    """The backend of a built simulation, per ``simulation.backend``.

    Raises:
        BackendError: ``backend = "compiled"`` and the compiled path cannot run it.
    """
    requested = sim.scenario.simulation.backend
    note = finite_difference_note(sim.constraint)  # an opaque φ says so (issue #25, item 6)
    if requested == "python":
        reason = "simulation.backend = 'python'"
        return Backend("python", reason if note is None else f"{reason}; {note}")
    core, reason = core_module()
    if core is not None:
        reason = unsupported(sim) or ""
    if not reason:
        return Backend("compiled")
    if requested == "compiled":
        raise BackendError(
            f"{sim.scenario.source}: simulation.backend = 'compiled' cannot run this scenario: "
            f"{reason}; use backend = 'auto' (falls back to Python) or 'python'"
        )
    return Backend("python", reason if note is None else f"{reason}; {note}")


def unsupported(sim: Simulation) -> str | None:
    """Why the compiled path cannot run this simulation (None when it can).

    The one function that decides it: the typed scenario first, then what only the built
    objects tell (the constraint's kind, the signals' kinds).
    """
    scn = sim.scenario
    plant = scn.plant
    checks = (
        (plant.engine != "ideal", f"plant.engine = {plant.engine!r} (MuJoCo runs in Python)"),
        (
            scn.simulation.solver != "kkt",
            f"simulation.solver = {scn.simulation.solver!r} (the cross-check of the KKT solve "
            "by Pinocchio's own forwardDynamics runs in Python)",
        ),
    )
    for failed, reason in checks:
        if failed:
            return reason
    return _objects_unsupported(sim) or law_unsupported(sim.controller) or _fields_unsupported(sim)


def _fields_unsupported(sim: Simulation) -> str | None:
    """A field or enumerated value of the plant's or the run's records the core does not know
    (the law's: :func:`~holoforce.control.compiled.law_unsupported`), named by its key."""
    core, _ = core_module()
    if core is None:
        return None
    return plant_fields_unsupported(core, sim.plant) or unknown_to_core(
        core.RunOptions, dataclasses.asdict(sim.options), "simulation"
    )


def _objects_unsupported(sim: Simulation) -> str | None:
    """The part of :func:`unsupported` that reads the built constraint, plant and signals."""
    for label, c in (("nominal", sim.constraint.nominal), ("true", sim.constraint.true)):
        reason = constraint_unsupported(c, label)
        if reason:
            return reason
    plant = sim.plant
    if plant.constraint.robot is not plant.robot:
        return "the true constraint is written on another robot than the plant's"
    d = plant.disturbance
    if d is not None and (type(d) is not SignalDisturbance or flat_terms(d.signal) is None):
        return f"the disturbance {type(d).__name__}"
    return None


def plant_record(plant) -> dict[str, dict | None]:
    """The plant's records as mappings, by part (None for a part it does not have): its own
    numbers (Baumgarte α, β, the projection), ``[plant.unstructured]``, ``[plant.friction]``
    and ``[plant.tangential_friction]`` (every key of the scenario's table, resolved by the
    Python part, plus surface friction's resolved constant normal)."""
    f, tf = plant.friction, plant.tangential_friction
    return {
        "params": {
            "baumgarte_alpha": plant.alpha, "baumgarte_beta": plant.beta,
            "projection_tol": plant.projection_tol,
            "projection_iterations": plant.projection_iterations,
            "projection_one_step": plant.projection_one_step,
            "stiction_alpha": plant.stiction_alpha, "stiction_release": plant.stiction_release,
        },
        "unstructured": _values(plant.unstructured, UnstructuredSpec),
        "friction": None if f is None else _values(f, FrictionSpec),
        "tangential_friction": None if tf is None else {
            **_values(tf, TangentialFrictionSpec), "normal": tf.normal,
        },
    }  # fmt: skip


def _values(obj, spec) -> dict:
    """The values of a Python part by the field names of its scenario table ``spec``."""
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(spec)}


#: The core's struct of each part of :func:`plant_record`, and the scenario key it is read from.
PLANT_PARTS = {
    "params": ("PlantParams", "plant"),
    "unstructured": ("UnstructuredParams", "plant.unstructured"),
    "friction": ("JointFrictionParams", "plant.friction"),
    "tangential_friction": ("TangentialFrictionParams", "plant.tangential_friction"),
}


def plant_fields_unsupported(core: ModuleType, plant) -> str | None:
    """A field or enumerated value of the plant's records the core does not know, by name."""
    for part, values in plant_record(plant).items():
        cls, label = PLANT_PARTS[part]
        reason = None if values is None else unknown_to_core(getattr(core, cls), values, label)
        if reason:
            return reason
    return None


def core_plant(core: ModuleType, plant):
    """A ``_core.Plant`` of the plant's records: the true robot's model, friction, surface
    friction, disturbance."""
    record = plant_record(plant)
    parts = {
        part: None if values is None else core_struct(getattr(core, PLANT_PARTS[part][0]), values)
        for part, values in record.items()
    }
    d = plant.disturbance
    return core.Plant(
        core_constraint(core, plant.constraint), plant.robot.model.saveToString(),
        parts["params"], parts["unstructured"], parts["friction"], parts["tangential_friction"],
        None if d is None else core_signal(core, d.signal, plant.n),
    )  # fmt: skip


# --- the run ----------------------------------------------------------------------------------


def _layout(loop: ClosedLoop) -> list[tuple[str, int]]:
    """The log's signals of the compiled run (cpp/loop.cpp Run::layout), name and width."""
    n, m = loop.n, loop.m
    ctrl = loop.controller
    n1, r = n - m, ctrl.r
    return [
        ("t", 1), ("q", n), ("dq", n), ("lam", m), ("lam_d", m), ("q1d", n1), ("dq1d", n1),
        ("tau", n), ("theta_hat", r), ("e_m", n1), ("s", n1), ("e_f", m), ("phi", m),
        ("lam_meas", m), ("v_a", n1), *extension_signals(ctrl),
    ]  # fmt: skip


def _log(loop: ClosedLoop, runner, meta: dict) -> Log:
    """The :class:`Log` of the compiled run (the same arrays, shapes and order as Python's):
    the core's own arrays, one per signal, taken without a copy."""
    layout = _layout(loop)
    if runner.layout() != [width for _, width in layout]:  # the two sides' one contract
        raise BackendError(
            f"the compiled log's layout {runner.layout()} is not the Python side's {layout}"
        )
    arrays = dict(zip((name for name, _ in layout), runner.take_log(), strict=True))
    arrays["t"] = arrays["t"][:, 0]
    names = ("lam_meas", "v_a", *(k for k, _ in extension_signals(loop.controller)))
    extra = {k: arrays.pop(k) for k in names}
    return Log(**arrays, extra=extra, meta=meta)


#: Chunks of a run advanced between progress reports (about 200 reports a run).
PROGRESS_CHUNKS = 200


def chunk_steps(n_steps: int, progress=None) -> int:
    """Steps the core advances per call (each call releases the GIL and takes it back).

    In the main thread the run goes in :data:`PROGRESS_CHUNKS` chunks: the progress callback
    is called, and a Ctrl-C is seen, between two of them. In any other thread (the cases of a
    sweep run from a thread pool) no signal is ever delivered, so without a progress callback
    the whole run is one call: each time a thread takes the GIL back it may wait for another
    thread's Python (up to the interpreter's switch interval, 5 ms), and 200 such waits would
    cost more than the loop itself.
    """
    if progress is None and threading.current_thread() is not threading.main_thread():
        return max(1, n_steps)
    return max(1, n_steps // PROGRESS_CHUNKS)


def core_run(core: ModuleType, sim: Simulation):
    """The ``_core.Run`` of ``sim``: its law, plant, initial state and loop settings, the same
    noise draws as the Python loop's and its force sensor (closed_loop.ClosedLoop)."""
    loop, options = sim.loop, sim.options
    xc0 = np.asarray(loop.controller.initial_state(), dtype=float).reshape(-1)
    runner = core.Run(
        core_law(core, loop.controller), core_plant(core, loop.plant),
        loop.initial_state(options.t0, sim.q0, sim.dq0, xc0),
        core_struct(core.RunOptions, dataclasses.asdict(options)), options.n_steps,
        options.steps_per_sample,
    )  # fmt: skip
    sensor = loop.force_sensor
    runner.measurement(
        loop.noise_draws(options.n_steps, options.steps_per_sample),
        0.0 if sensor is None else sensor.omega,
    )
    return runner


def run_compiled(sim: Simulation, progress=None, core: ModuleType | None = None) -> Log:
    """The closed loop of ``sim`` run by the compiled core (the same contract as
    :func:`holoforce.simulation.closed_loop.run`: a DivergenceError keeps the partial log).
    """
    if core is None:
        core, reason = core_module()
        if core is None:
            raise BackendError(reason)
    loop, options = sim.loop, sim.options
    runner = core_run(core, sim)
    meta = run_meta(loop, options, sim.meta)
    h, n_steps, t0 = options.step, options.n_steps, options.t0
    report_every = chunk_steps(n_steps, progress)
    wall = time.perf_counter()

    def partial(message: str) -> Log | None:
        meta["wall_time"] = time.perf_counter() - wall
        meta["diverged"] = {"time": runner.t, "message": message}
        return _log(loop, runner, meta) if runner.n_rows else None

    try:
        while not runner.done:
            runner.advance(report_every)
            if progress is not None and not runner.done:
                progress(t0 + runner.k * h, t0 + n_steps * h)
    except KeyboardInterrupt as exc:  # Ctrl-C between chunks: keep what was simulated
        log = partial("interrupted (Ctrl-C)")
        t = runner.t
        raise RunInterrupted(f"interrupted at t = {t:.6g} s", log=log, time=t) from exc
    if runner.status:
        message = runner.message if runner.status == "diverged" else (
            f"{runner.status}: {runner.message}"
        )  # fmt: skip
        raise DivergenceError(
            f"the run diverged at t = {runner.t:.6g} s: {message}", log=partial(message),
            time=runner.t,
        )  # fmt: skip
    meta["wall_time"] = time.perf_counter() - wall
    if progress is not None:
        progress(runner.t, runner.t)
    return _log(loop, runner, meta)
