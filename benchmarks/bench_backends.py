"""Benchmark: the compiled core beside the Python path and their floors, in one run.

Rows (each with a ``backend`` field, "compiled" or "python"; rfc/0008-performance.md):

* ``controller_step/<robot>/m=1`` (both backends; the paper example and ``panda_plane``): the
  example's law, ``compute`` + ``derivative`` at states of a short run; floor: the Pinocchio
  calls the step makes, called from Python (``computeFrameJacobian`` per ψ* evaluation,
  counted, the kinematics with rates, the frame Jacobian and its rate, and two
  ``computeJointTorqueRegressor`` for a Pinocchio regressor). The compiled row is one call into
  ``holoforce._core``; its ``floor_us`` is the Pinocchio calls of the compiled step timed in
  C++ (``_core.floor_us``, cpp/floor.cpp: no binding between them, and no
  ``updateFramePlacements``, which the compiled step does not call: ``getFrameJacobian`` sets
  the contact frame's placement; its ψ* evaluations are those the compiled step makes at each
  state, counted in the core, ``psi_evaluations`` their mean — Newton's and, after a certified
  last step, the one at q_m —; ``floor_python_us`` keeps the Python-called floor). Its
  ``median_us`` is the compiled step timed in C++ too, beside its floor in the same
  ``floor_us`` call (``Law::compute`` + ``Law::derivative`` at the same states:
  ``timed_in = "C++"``), so that step and floor are timed alike; ``python_call_us`` keeps the
  same step called from Python (``law.derivative(t, q, q̇, x, λ)``: the binding's argument
  conversions and result array on top). ``rneas`` is the median in C++ RNEAs of the same
  robot, measured in the same run; for the Panda its targets are ≤ 1.2× the C++ floor and
  ≤ 6 RNEAs. With ``controller.options.regressor = "auto"`` (the default: the compiled
  core's recursion) or ``"recursive"``, the compiled law takes Y θ̂, Yᵀ J* s and E2ᵀ Y from
  the recursion (cpp/regressor_products.cpp), and the C++ floor times that call in place of
  the two joint torque regressors;
* ``controller_step/<robot>/m=1 (compiled, explicit Y)``: the same law with Y formed
  (``regressor = "explicit"``), in the same run, timed in C++ beside the explicit form's C++
  floor (two joint torque regressors); ``recursive_over_explicit`` is the recursive row's
  median over it;
* ``controller_step/<robot>/m=1 (compiled controller)``: the public API a real robot calls,
  ``compile_controller(ctrl).step(measurement, t, dt)`` (input checks, then τ and the
  forward-Euler update of x_c in one call into the core), called from Python, against the same
  C++ floor, with the same targets;
* ``plant_rhs/<robot>/m=1`` (both): ``TruePlant.solve`` / the core's ``Plant.solve``;
  floor: kinematics with rates, ``crba``, ``nonLinearEffects`` (the compiled row's in C++);
* ``floor/<robot>/m=1 (C++)`` — the step's C++ floor itself, and ``rnea/<robot> (C++)`` — one
  C++ RNEA of the nominal robot, the unit of the ``RNEAs`` column (a step's cost that compares
  across machines); each with the C++ regressor (one joint torque regressor), recursion (one
  call of the law's products, one column), crba and nonLinearEffects calls beside it;
* ``simulation/paper_two_link/m=1`` (both) — the paper example, ``duration`` s at 1 ms (RK4):
  µs per step and real-time factor of ``sim.run()`` (the compiled row: the median of
  ``SIM_REPEAT`` runs), its wall split into ``loop_s`` (the loop itself) and ``python_s`` (the
  Python before and after it); the compiled row's target is RTF ≥ 150 (issue #27);
* ``closed_form/paper_two_link/m=1`` (numpy): the independent closed-form model of
  ``tests/validation/paper_closed_form.py`` (a checkout only) at the same step; its row's
  ``ratio`` is its wall time over the compiled run's (target ≥ 3: the generic compiled path
  beats the hand-written special case);
* ``simulation/panda_wipe_plane/m=1`` — the default backend's run of the example (compiled,
  its task-space q1d included; the row says which backend ran and why), split the same way;
  target RTF ≥ 10 (issue #27);
* ``sweep/paper_two_link/workers=1`` and ``workers=2`` (compiled) — the same small sweep of
  compiled paper-example runs (``plant.l1`` varied, ``SWEEP_DURATION`` s each) on the local
  process pool with 1 and with 2 workers, each pool started and warmed up (one case per
  worker) before it is timed, repeats interleaved; ``median_us`` is the wall time per run.
  The 2-worker row's ``floor_us`` is the 1-worker time per run and its ``ratio`` the
  throughput ratio (1-worker time over 2-worker time), target ≥ 1.8; both rows carry the
  1-minute load average (``load_avg_1min``): a ratio measured while other jobs use the cores
  is not the machine's figure;
* ``sweep/cpu_loop/workers=2 (machine)`` — the control of the previous row: a CPU-bound
  pure-Python loop (``CPU_LOOP`` iterations per item, as many items as runs) on the same two
  pools, timed interleaved with the sweep; its ratio is what the machine gives two processes
  at that moment (≈ 2 on a quiet 2-core machine), no target.

Run ``python benchmarks/bench_backends.py [--duration S]``; :func:`run` returns the rows.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sweep import time_per_run
from common import format_table, make_row, measure, time_once

from holoforce.compiled import core_module
from holoforce.control import Measurement
from holoforce.control.compiled import compile_controller, core_law
from holoforce.resources import data_dir
from holoforce.simulation import build_simulation
from holoforce.simulation.compiled import choose_backend, core_plant, unsupported
from holoforce.sweep.engines import LocalEngine
from holoforce.sweep.runner import SimulationRunner
from holoforce.sweep.sweep import build_spec

EXAMPLES = data_dir("examples")
PAPER = EXAMPLES / "paper_two_link.toml"
WIPE = EXAMPLES / "panda_wipe_plane.toml"
#: The closed-form model sits in the validation tests of a checkout (not in a wheel).
CLOSED_FORM = Path(__file__).resolve().parents[1] / "tests" / "validation"

#: the compiled simulations' real-time factors (issue #27)
TARGET_RTF_PAPER = 150.0
TARGET_CLOSED_FORM_RATIO = 3.0
TARGET_RTF_WIPE = 10.0
#: whole runs timed per simulation row of the compiled path (the median is the row's)
SIM_REPEAT = 5
#: controller_step/panda/m=1, compiled: within 1.2× its C++ floor and 6 C++ RNEAs (issue #27)
TARGET_STEP_RATIO, TARGET_STEP_RNEAS = 1.2, 6.0
PANDA = EXAMPLES / "panda_plane.toml"
#: sweep throughput from 1 to 2 workers, compiled runs (issue #13)
TARGET_SWEEP_SPEEDUP = 1.8
#: simulated seconds of each sweep case, and the cases (--quick: fewer, shorter)
SWEEP_DURATION, SWEEP_CASES, SWEEP_REPEAT = 10.0, 8, 3
#: iterations of the control's CPU-bound loop (≈ 0.1–0.2 s, about one sweep run)
CPU_LOOP = 2_000_000

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _build(path: Path, overrides: dict):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build_simulation(path, overrides=overrides)


def _states(sim, samples: int = 100):
    log = _build(sim.scenario.path, {"simulation.duration": 0.2,
                                     "simulation.backend": "python"}).run()  # fmt: skip
    idx = np.linspace(0, len(log) - 1, samples).astype(int)
    return [
        (float(log.t[i]), log.q[i].copy(), log.dq[i].copy(), log.tau[i].copy(),
         np.concatenate([log.theta_hat[i], log.e_f[i]]))
        for i in idx
    ]  # fmt: skip


class _Cycle:
    def __init__(self, states, fn) -> None:
        self.states, self.fn, self.k = states, fn, 0

    def __call__(self):
        s = self.states[self.k]
        self.k = (self.k + 1) % len(self.states)
        return self.fn(*s)


def step_rows(path: Path, name: str, number: int, repeat: int) -> list[dict]:
    """controller_step and plant_rhs of an example, Python and compiled, with their floors."""
    core, reason = core_module()
    sim = _build(path, {"simulation.duration": 0.01})
    states = _states(sim)
    ctrl, plant = sim.controller, sim.plant
    lam = np.full(plant.m, 5.0)
    nominal = ctrl.constraint.robot.model
    nd, fid_n = nominal.createData(), ctrl.constraint.frame_id
    true, td = plant.robot.model, plant.robot.model.createData()
    fid_t = plant.constraint.frame_id
    pinocchio_regressor = not hasattr(ctrl.parameterization, "kappa")
    recursive, columns = _recursion(ctrl)
    zero = np.zeros(plant.n)
    evaluations = []
    for t, q, dq, _, x in states:  # ψ*'s φ evaluations per step, counted
        ctrl.compute(t, q, dq, x)
        evaluations.append(ctrl.constraint.last_psi_evaluations)
    calls = max(1, round(float(np.mean(evaluations))))

    def py_step(t, q, dq, tau, x):
        return ctrl.derivative(ctrl.compute(t, q, dq, x), lam)

    def step_floor(t, q, dq, tau, x):  # ψ*'s evaluations, J̇* at q_m, the regressor
        for _ in range(calls):
            pin.computeFrameJacobian(nominal, nd, q, fid_n, _LWA)
        pin.computeJointJacobiansTimeVariation(nominal, nd, q, dq)
        pin.updateFramePlacements(nominal, nd)
        pin.getFrameJacobian(nominal, nd, fid_n, _LWA)
        pin.getFrameJacobianTimeVariation(nominal, nd, fid_n, _LWA)
        if pinocchio_regressor:  # the explicit form's two regressors (the Python-called floor)
            pin.computeJointTorqueRegressor(nominal, nd, q, dq, zero)
            pin.computeJointTorqueRegressor(nominal, nd, q, dq, zero)

    def py_plant(t, q, dq, tau, x):
        return plant.solve(t, q, dq, tau)

    def plant_floor(t, q, dq, tau, x):
        pin.computeJointJacobiansTimeVariation(true, td, q, dq)
        pin.updateFramePlacements(true, td)
        pin.getFrameJacobian(true, td, fid_t, _LWA)
        pin.getFrameJacobianTimeVariation(true, td, fid_t, _LWA)
        pin.crba(true, td, q)
        pin.nonLinearEffects(true, td, q, dq)

    fns = [py_step, step_floor, py_plant, plant_floor]
    compiled = core is not None and not unsupported(sim)
    if compiled:
        law, cplant = core_law(core, ctrl), core_plant(core, plant)
        fast = compile_controller(ctrl)
        fast.reset()
        measurements = {id(s[1]): Measurement(s[1], s[2], lam) for s in states}

        def fast_step(t, q, dq, tau, x):  # the public API: check, τ, x_c += dt ẋ_c
            return fast.step(measurements[id(q)], t, 1e-3)

        fns += [lambda t, q, dq, tau, x: law.derivative(t, q, dq, x, lam),
                lambda t, q, dq, tau, x: cplant.solve(t, q, dq, tau), fast_step]  # fmt: skip
        if recursive:  # the same law with Y formed (options.regressor = "explicit")
            explicit = core_law(core, _build(path, {"simulation.duration": 0.01,
                                                    "controller.options.regressor": "explicit"},
                                              ).controller)  # fmt: skip
            fns.append(lambda t, q, dq, tau, x: explicit.derivative(t, q, dq, x, lam))
    medians = measure([_Cycle(states, f) for f in fns], number, repeat)
    cpp = cpp_explicit = None
    if compiled and hasattr(core, "floor_us"):  # the same calls timed in C++, this run
        args = (nominal.saveToString(), fid_n, true.saveToString(), fid_t,
                np.array([st[1] for st in states]), np.array([st[2] for st in states]),
                calls, pinocchio_regressor, number * 5, repeat)  # fmt: skip
        # the compiled step itself timed in C++ beside its floor ("law"), at the same states
        at = {"T": np.array([st[0] for st in states]), "X": np.array([st[4] for st in states]),
              "lam": lam}  # fmt: skip
        # the law's recursion reads the placements of ψ*'s first evaluation: so does the floor
        shared = bool(getattr(law, "share_placements", False))
        cpp = core.floor_us(*args, recursive=recursive, product_columns=columns,
                            shared_placements=shared, law=law, **at)  # fmt: skip
        if recursive:
            cpp_explicit = core.floor_us(*args, law=explicit, **at)
    s, sf, p, pf = medians[:4]
    extra = {"psi_evaluations": calls}
    rows = [
        make_row(f"controller_step/{name}/m=1", s, sf, backend="python", **extra),
        make_row(f"plant_rhs/{name}/m=1", p, pf, backend="python"),
    ]
    if not compiled:
        why = reason or unsupported(sim)
        skipped = make_row(f"controller_step/{name}/m=1 (compiled)", float("nan"), sf,
                           backend="compiled", skipped=why)  # fmt: skip
        return [*rows, skipped]
    cs, cp, cc = medians[4:7]
    extra["regressor_form"] = "recursive" if recursive else "explicit"
    if cpp is not None and "psi_evaluations" in cpp:  # the compiled step's own, counted
        extra["psi_evaluations"] = cpp["psi_evaluations"]
    if cpp is None:  # a core without cpp/floor.cpp: the Python-called floor
        cpp = {"step": sf, "plant": pf}
        extra["floor_note"] = "the core has no C++ floor: floor_us is the Python-called one"
    units = {}
    if "rnea" in cpp:
        units = {"rnea_us": cpp["rnea"], "floor_rneas": cpp["step"] / cpp["rnea"]}
    # the step timed in C++ (Law::compute + derivative) against the floor timed in C++; the
    # same step called from Python (law.derivative: the binding's conversions) is a column
    step_us, timed = (cpp["law"], "C++") if "law" in cpp else (cs, "Python")
    row = make_row(f"controller_step/{name}/m=1 (compiled)", step_us, cpp["step"],
                   backend="compiled", timed_in=timed, python_call_us=cs,
                   floor_python_us=sf, **units, **extra)  # fmt: skip
    api = make_row(f"controller_step/{name}/m=1 (compiled controller)", cc, cpp["step"],
                   backend="compiled", floor_python_us=sf, **units, **extra)  # fmt: skip
    if units:
        row["python_call_rneas"] = cs / cpp["rnea"]
    for r in (row, api):
        if units:
            r["rneas"] = r["median_us"] / cpp["rnea"]
        if name == "panda":  # the target rows
            r["target_ratio"], r["target_rneas"] = TARGET_STEP_RATIO, TARGET_STEP_RNEAS
            r["met"] = bool(r["ratio"] <= TARGET_STEP_RATIO
                            and r.get("rneas", math.inf) <= TARGET_STEP_RNEAS)  # fmt: skip
    cplant_row = make_row(f"plant_rhs/{name}/m=1 (compiled)", cp, cpp["plant"],
                          backend="compiled", floor_python_us=pf, **units)  # fmt: skip
    if units:
        cplant_row["rneas"] = cp / cpp["rnea"]
    rows += [row, api, cplant_row]
    if recursive and cpp_explicit is not None:  # the explicit form in the same run, its floor
        ce_python = medians[7]
        ce = cpp_explicit.get("law", ce_python)
        formed = make_row(f"controller_step/{name}/m=1 (compiled, explicit Y)", ce,
                          cpp_explicit["step"], backend="compiled", regressor_form="explicit",
                          timed_in=timed, python_call_us=ce_python, rnea_us=cpp["rnea"],
                          floor_rneas=cpp_explicit["step"] / cpp["rnea"],
                          rneas=ce / cpp["rnea"], recursive_over_explicit=step_us / ce,
                          psi_evaluations=cpp_explicit.get("psi_evaluations", calls),
                          )  # fmt: skip
        rows.append(formed)
    if units:
        calls_us = {k: cpp[k] for k in ("regressor", "recursion", "crba", "nle") if k in cpp}
        floor_row = make_row(f"floor/{name}/m=1 (C++)", cpp["step"], sf, backend="compiled",
                             rneas=cpp["step"] / cpp["rnea"], plant_us=cpp["plant"],
                             **calls_us, **extra)  # fmt: skip
        rnea_row = make_row(f"rnea/{name} (C++)", cpp["rnea"], None, backend="compiled",
                            rneas=1.0, **calls_us)  # fmt: skip
        rows += [floor_row, rnea_row]
    return rows


def _recursion(ctrl) -> tuple[bool, int]:
    """(whether the compiled law takes Y's products from the recursion — under "auto" or
    "recursive" —, the columns of its W): J* s when adapting, E2 (m) when the rows E2ᵀ Y are
    used (cpp/law.cpp)."""
    from holoforce.robot.regressor_product import products_unsupported

    options = getattr(ctrl, "options", None)
    if options is None or options.regressor == "explicit" or getattr(ctrl, "kind", "") == (
        "computed_torque"
    ) or products_unsupported(ctrl.parameterization) is not None:  # fmt: skip
        return False, 0
    rows = options.y2_norm == "online" or options.force_extension in (
        "composite", "normal_adaptive")  # fmt: skip
    return True, int(getattr(ctrl, "adapt", True)) + (ctrl.m if rows else 0)


def _simulation_row(path: Path, name: str, duration: float, backend: str, target: float | None,
                    repeat: int = 1):  # fmt: skip
    """One simulation row; ``target`` (an RTF) is the compiled path's, None for a reference.

    ``sim.run()`` is timed ``repeat`` times, each on a fresh build; the row's wall time is the
    median, split into the loop (the log's ``meta["wall_time"]``: the compiled core's chunks or
    the Python loop) and the Python before and after it (``python_s``: the core's structs from
    the records, the noise draws, the metadata, the log)."""
    walls, loops = [], []
    for _ in range(repeat):
        sim = _build(path, {"simulation.duration": duration, "simulation.backend": backend})
        chosen = choose_backend(sim)
        start = time.perf_counter()
        log = sim.run()
        walls.append(time.perf_counter() - start)
        loops.append(log.meta["wall_time"])
    wall, loop = statistics.median(walls), statistics.median(loops)
    python = statistics.median([w - lp for w, lp in zip(walls, loops, strict=True)])
    rtf = duration / wall
    label = f"simulation/{name}/m=1" + (" (compiled)" if chosen.name == "compiled" else "")
    row = make_row(label, wall / sim.options.n_steps * 1e6, None, backend=chosen.name,
                   backend_reason=chosen.reason, realtime_factor=rtf, step=sim.options.step,
                   duration=duration, wall_s=wall, loop_s=loop, python_s=python, repeat=repeat,
                   target_rtf=target)  # fmt: skip
    if target is not None:
        row["met"] = bool(rtf >= target)
    return row


def simulation_rows(duration: float, wipe_duration: float, repeat: int = SIM_REPEAT) -> list[dict]:
    """The paper example through both backends and the closed form; panda_wipe_plane (auto).
    The default-backend rows are the medians of ``repeat`` runs, the Python reference one."""
    rows = [
        _simulation_row(PAPER, "paper_two_link", duration, "python", None),  # the reference
        _simulation_row(PAPER, "paper_two_link", duration, "auto", TARGET_RTF_PAPER, repeat),
    ]
    compiled = rows[-1]
    if (CLOSED_FORM / "paper_closed_form.py").is_file():
        sys.path.insert(0, str(CLOSED_FORM))
        import paper_closed_form as cf

        wall = time_once(lambda: cf.simulate(duration=duration, h=1e-3))
        steps = round(duration / 1e-3)
        row = make_row("closed_form/paper_two_link/m=1", wall / steps * 1e6, None,
                       backend="numpy", realtime_factor=duration / wall, wall_s=wall,
                       target_speedup_of_default=TARGET_CLOSED_FORM_RATIO)  # fmt: skip
        # ratio: the closed form's wall time over the default (compiled) run's, ≥ 3 wanted
        row["ratio"] = wall / compiled["wall_s"]
        row["met"] = bool(compiled["backend"] == "compiled" and row["ratio"] >= 3.0)
        rows.append(row)
    rows.append(
        _simulation_row(WIPE, "panda_wipe_plane", wipe_duration, "auto", TARGET_RTF_WIPE, repeat)
    )
    return rows


def _cpu_loop(iterations: int) -> int:
    """A CPU-bound pure-Python loop: the machine's own 1 → 2 process scaling."""
    total = 0
    for i in range(iterations):
        total += i * i
    return total


def _loop_time(engine: LocalEngine, items) -> float:
    """Wall time per item of the control loop on a started engine."""
    start = time.perf_counter()
    for _ in engine.imap_unordered(_cpu_loop, items):
        pass
    return (time.perf_counter() - start) / len(items)


def sweep_rows(duration: float = SWEEP_DURATION, count: int = SWEEP_CASES,
               repeat: int = SWEEP_REPEAT) -> list[dict]:  # fmt: skip
    """The same sweep of compiled paper-example runs on 1 and on 2 workers (see the module
    docstring); skipped (one row saying why) when the compiled path cannot run it."""
    fixed = {"simulation.duration": duration, "simulation.backend": "compiled"}
    spec = build_spec(PAPER, [f"plant.l1=0.95:1.05:{count}"], seed=0, fixed=fixed)
    cases = spec.cases()
    runner = SimulationRunner(PAPER)
    name = "sweep/paper_two_link/workers={} (compiled)"
    sim = _build(PAPER, {"simulation.duration": duration, "simulation.backend": "auto"})
    core, reason = core_module()
    reason = reason if core is None else unsupported(sim)
    if reason:
        return [make_row(name.format(2), float("nan"), None, backend="compiled", skipped=reason,
                         target_speedup=TARGET_SWEEP_SPEEDUP)]  # fmt: skip
    runner.validate(cases)
    engines = {1: LocalEngine(1), 2: LocalEngine(2)}
    times: dict[int, list[float]] = {w: [] for w in engines}
    loops: dict[int, list[float]] = {w: [] for w in engines}
    items = [CPU_LOOP] * count
    load_start = os.getloadavg()[0]
    try:
        for engine in engines.values():
            engine.start()
            list(engine.imap_unordered(runner, cases[: engine.workers]))  # warm-up
        for _ in range(max(1, repeat)):
            for workers, engine in engines.items():
                times[workers].append(time_per_run(engine, runner, cases))
                loops[workers].append(_loop_time(engine, items))
    finally:
        for engine in engines.values():
            engine.close()
    load = max(load_start, os.getloadavg()[0])
    per_run = {w: statistics.median(v) for w, v in times.items()}
    common = {"backend": "compiled", "runs": count, "duration": duration,
              "load_avg_1min": load}  # fmt: skip
    one = make_row(name.format(1), per_run[1] * 1e6, None, runs_per_s=1.0 / per_run[1],
                   **common)  # fmt: skip
    two = make_row(name.format(2), per_run[2] * 1e6, per_run[1] * 1e6,
                   runs_per_s=1.0 / per_run[2], target_speedup=TARGET_SWEEP_SPEEDUP,
                   **common)  # fmt: skip
    two["ratio"] = per_run[1] / per_run[2]  # the throughput ratio, 2 workers over 1
    two["met"] = bool(two["ratio"] >= TARGET_SWEEP_SPEEDUP)
    per_item = {w: statistics.median(v) for w, v in loops.items()}
    control = make_row("sweep/cpu_loop/workers=2 (machine)", per_item[2] * 1e6,
                       per_item[1] * 1e6, backend="python", items=count,
                       iterations=CPU_LOOP, load_avg_1min=load)  # fmt: skip
    control["ratio"] = per_item[1] / per_item[2]
    return [one, two, control]


def run(duration: float = 10.0, number: int = 200, repeat: int = 7, quick: bool = False,
        only=None) -> list[dict]:  # fmt: skip
    """All rows (see the module docstring). ``quick``: 1 s simulations, fewer calls."""
    wipe = 10.0
    if quick:
        duration, wipe, number = min(duration, 1.0), 0.5, max(number // 4, 50)
    rows: list[dict] = []
    for path, name in ((PAPER, "paper_two_link"), (PANDA, "panda")):
        names = (f"controller_step/{name}/m=1", f"plant_rhs/{name}/m=1",
                 f"floor/{name}/m=1 (C++)", f"rnea/{name} (C++)")  # fmt: skip
        if only is None or any(only(n) for n in names):
            rows += step_rows(path, name, number, repeat)
    if only is None or only("simulation/paper_two_link/m=1") or only("closed_form"):
        rows += simulation_rows(duration, wipe, 2 if quick else SIM_REPEAT)
    sweep_names = [f"sweep/paper_two_link/workers={w} (compiled)" for w in (1, 2)]
    sweep_names.append("sweep/cpu_loop/workers=2 (machine)")
    if only is None or any(only(n) for n in sweep_names):
        rows += sweep_rows(*((2.0, 4, 2) if quick else ()))
    return [r for r in rows if only is None or only(r["name"])]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="simulated s (default 10)")
    args = parser.parse_args()
    print(format_table(run(duration=args.duration)))


if __name__ == "__main__":
    main()
