"""Benchmark: sweep throughput (runs per second) on 1 and 2 workers, and the cost of Dask.

The same cases of the paper example (short runs, with ``l1`` varied) are run, in the same
process and repeats interleaved,

* in this process, one after another (``serial``: the floor — the simulations alone),
* on the local process pool with 1 and with 2 workers,
* on the ``threads`` engine with 1 and with 2 threads of this process (compiled cases: the
  compiled loops run at once, the GIL released; the case's Python — its build, its metrics —
  takes turns),
* on a Dask ``LocalCluster`` with 2 single-threaded workers,

with the engines started once beforehand (``startup_s``: the time to start the pool or the
cluster, without any case) and warmed up with one case per worker. ``dask_overhead`` compares
Dask with a pool of 2 timed beside it (repeats interleaved) after the other rows, so that the
cluster's threads in this process do not slow the serial floor. Each row
gives the median over the repeats of the wall time per run (``median_us``) beside the serial
time per run (``floor_us``), and ``runs_per_s``. ``dask_overhead`` is the Dask time per run over
the local pool's at the same number of workers; ``speedup`` is the serial time over the engine's.
The ``workers=2`` and ``threads=2`` rows' ``ratio`` is their throughput over that of the same
engine with one worker (target ≥ 1.9, issue #27, for a sweep of 100 short cases);
``machine_ratio`` is what this machine gives two processes of a CPU-bound pure-Python loop,
timed beside them (the row ``sweep/paper_two_link/machine (cpu_loop, 2 processes)``): a ratio
below 1.9 there says the machine was busy (the 2-worker rows cannot do better than it).

``sweep/paper_two_link/overhead per case`` is what a case costs beyond its compiled loop, in
this process: the serial time per run less the loop's (``sim.run()`` of the same short case,
timed alone), target ≤ 50 ms; ``build_ms`` is the case's ``build_simulation`` alone.

Run ``python benchmarks/bench_sweep.py``; :func:`run` returns the rows for ``holoforce bench``.
"""

from __future__ import annotations

import contextlib
import logging
import os
import statistics
import time
from pathlib import Path

from holoforce.resources import data_dir
from holoforce.sweep.engines import DaskEngine, Engine, LocalEngine, SerialEngine, ThreadEngine
from holoforce.sweep.runner import OK, SimulationRunner
from holoforce.sweep.sweep import build_spec

SCENARIO = data_dir("examples") / "paper_two_link.toml"

#: Overrides that make each run short (seconds of simulated time).
SHORT = {"simulation.duration": 0.5}
#: 2 workers over 1 (issue #27), and what a case may cost beyond its compiled loop.
TARGET_SPEEDUP, TARGET_OVERHEAD_S = 1.9, 0.05
#: Cases of the sweep (issue #27: "a sweep of 100 short paper cases"), repeats.
CASES, REPEAT = 100, 3
#: Iterations of the machine's control loop (≈ 0.05 s, about a case).
CPU_LOOP = 500_000


@contextlib.contextmanager
def notes_said_once():
    """Within: the library's notes (INFO) are not printed, in this process and in the sweep
    workers it forks.

    The first case's build (``runner.validate``, before this) has said them once; every case
    builds the same scenario and would say them again, and ``holoforce bench``'s OnceFilter
    sees this process's records only, not a worker process's (each worker printed its own copy).
    Warnings still print.
    """
    logger = logging.getLogger("holoforce")
    level = logger.level
    logger.setLevel(logging.WARNING)
    try:
        yield
    finally:
        logger.setLevel(level)


def _cases(count: int, scenario: Path):
    spec = build_spec(scenario, [f"plant.l1=0.95:1.05:{count}"], seed=0, fixed=SHORT)
    return spec.cases()


def time_per_run(engine: Engine, runner, cases) -> float:
    """Wall time per run of the cases on a started engine (a case that fails raises)."""
    start = time.perf_counter()
    results = [result for _, result in engine.imap_unordered(runner, cases)]
    elapsed = time.perf_counter() - start
    bad = [r for r in results if r.status != OK]
    if bad:
        raise RuntimeError(f"benchmark case {bad[0].index} did not finish: {bad[0].error}")
    return elapsed / len(cases)


def _measure(engines: dict[str, Engine], runner, cases, repeat: int):
    """Start and warm up the engines, then time them, repeats interleaved; close them."""
    startup, times = {}, {name: [] for name in engines}
    try:
        for name, engine in engines.items():
            t0 = time.perf_counter()
            engine.start()
            startup[name] = time.perf_counter() - t0
            # One warm-up case per worker: imports and first-call costs are not throughput.
            list(engine.imap_unordered(runner, cases[: engine.workers]))
        for _ in range(repeat):
            for name, engine in engines.items():
                times[name].append(time_per_run(engine, runner, cases))
    finally:
        for engine in engines.values():
            engine.close()
    return startup, {name: statistics.median(values) for name, values in times.items()}


def cpu_loop(iterations: int) -> int:
    """A CPU-bound pure-Python loop: the machine's own 1 → 2 process scaling (module level)."""
    total = 0
    for i in range(iterations):
        total += i * i
    return total


def machine_loops(count: int, repeat: int) -> tuple[float, float]:
    """The median seconds per :func:`cpu_loop` on 1 and on 2 workers (repeats interleaved)."""
    engines = {1: LocalEngine(1), 2: LocalEngine(2)}
    items = [CPU_LOOP] * count
    times: dict[int, list[float]] = {w: [] for w in engines}
    try:
        for engine in engines.values():
            list(engine.imap_unordered(cpu_loop, items[: engine.workers]))  # warm-up
        for _ in range(repeat):
            for workers, engine in engines.items():
                start = time.perf_counter()
                list(engine.imap_unordered(cpu_loop, items))
                times[workers].append((time.perf_counter() - start) / count)
    finally:
        for engine in engines.values():
            engine.close()
    return statistics.median(times[1]), statistics.median(times[2])


def loop_and_build(runner: SimulationRunner, case, repeat: int) -> tuple[float, float]:
    """Median seconds of one case's compiled loop (``sim.run()``) and of its build."""
    from holoforce.simulation import build_simulation

    loops, builds = [], []
    for _ in range(repeat):
        start = time.perf_counter()
        sim = build_simulation(runner._source(), overrides=dict(case.overrides))
        built = time.perf_counter()
        sim.run()
        loops.append(time.perf_counter() - built)
        builds.append(built - start)
    return statistics.median(loops), statistics.median(builds)


def _phases(runner, cases, repeat: int):
    """The two phases of :func:`run`, and the loop and build of one case."""
    local = {"serial": SerialEngine(), "workers=1": LocalEngine(1), "workers=2": LocalEngine(2),
             "threads=1": ThreadEngine(1), "threads=2": ThreadEngine(2)}  # fmt: skip
    startup, per_run = _measure(local, runner, cases, repeat)
    machine = machine_loops(max(8, len(cases) // 10), repeat)
    loop, build = loop_and_build(runner, cases[0], max(repeat, 5))
    try:
        import dask.distributed  # noqa: F401 (the optional extra)
    except ImportError:
        dask_phase = None
    else:
        pair = {"workers=2": LocalEngine(2), "dask/workers=2": DaskEngine(workers=2)}
        dask_phase = _measure(pair, runner, cases, repeat)
    return startup, per_run, machine, loop, build, dask_phase


def run(count: int = CASES, repeat: int = REPEAT, scenario: Path = SCENARIO) -> list[dict]:
    """Rows ``{name, median_us, floor_us, runs_per_s, speedup, ...}``, one per engine.

    Two phases: (1) serial, pool of 1, pool of 2, with no Dask cluster alive (its scheduler and
    client threads would share this process's GIL with the serial runs); (2) pool of 2 against
    Dask with 2 workers, interleaved: ``dask_overhead`` compares the two of phase 2.
    """
    runner = SimulationRunner(scenario)
    cases = _cases(count, scenario)
    runner.validate(cases)  # says the scenario's notes once
    with notes_said_once():
        startup, per_run, machine, loop, build, dask_phase = _phases(runner, cases, repeat)
    load = os.getloadavg()[0]  # other work on the machine skews the 2-worker rows: say how much
    floor = per_run["serial"]

    def row(name: str, value: float, start: float) -> dict:
        return {
            "name": f"sweep/paper_two_link/{name}",
            "median_us": value * 1e6,
            "floor_us": floor * 1e6,
            "runs_per_s": 1.0 / value,
            "speedup": floor / value,
            "startup_s": start,
            "runs": count,
            "load_avg_1min": load,
        }

    rows = [row(name, value, startup[name]) for name, value in per_run.items()]
    for engine in ("workers", "threads"):
        two = next(r for r in rows if r["name"].endswith(f"/{engine}=2"))
        two["ratio"] = per_run[f"{engine}=1"] / per_run[f"{engine}=2"]
        two["target_speedup"] = TARGET_SPEEDUP
        two["met"] = bool(two["ratio"] >= TARGET_SPEEDUP)
        two["machine_ratio"] = machine[0] / machine[1]
    overhead = per_run["serial"] - loop
    rows.append({
        "name": "sweep/paper_two_link/overhead per case", "median_us": overhead * 1e6,
        "floor_us": loop * 1e6, "ratio": overhead / loop, "loop_ms": loop * 1e3,
        "build_ms": build * 1e3, "target_us": TARGET_OVERHEAD_S * 1e6,
        "met": bool(overhead <= TARGET_OVERHEAD_S), "runs": count, "load_avg_1min": load,
        "runs_per_s": 1.0 / per_run["serial"], "speedup": 1.0, "startup_s": 0.0,
    })  # fmt: skip
    one, two = machine
    rows.append({
        "name": "sweep/paper_two_link/machine (cpu_loop, 2 processes)", "median_us": two * 1e6,
        "floor_us": one * 1e6, "ratio": one / two, "runs_per_s": 1 / two, "speedup": one / two,
        "startup_s": 0.0, "iterations": CPU_LOOP, "load_avg_1min": load,
    })  # fmt: skip
    if dask_phase is not None:
        start2, times2 = dask_phase
        dask = row("dask/workers=2", times2["dask/workers=2"], start2["dask/workers=2"])
        dask["local_us"] = times2["workers=2"] * 1e6
        dask["dask_overhead"] = times2["dask/workers=2"] / times2["workers=2"]
        rows.append(dask)
    return rows


def format_table(rows: list[dict]) -> str:
    """A plain-text table of :func:`run`'s rows."""
    lines = [
        f"{'name':36s} {'runs/s':>8s} {'ms/run':>8s} {'floor ms':>9s} {'speedup':>8s} "
        f"{'start s':>8s}  dask/local"
    ]
    for r in rows:
        over = f"{r['dask_overhead']:.3f}" if "dask_overhead" in r else ""
        lines.append(
            f"{r['name']:36s} {r['runs_per_s']:8.3f} {r['median_us'] / 1e3:8.1f} "
            f"{r['floor_us'] / 1e3:9.1f} {r['speedup']:8.2f} {r['startup_s']:8.2f}  {over}"
        )
    if rows:
        lines.append(f"(1-minute load average at the end: {rows[0]['load_avg_1min']:.2f})")
    return "\n".join(lines)


def main() -> None:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=CASES, help=f"cases (default {CASES})")
    parser.add_argument("--repeat", type=int, default=REPEAT, help=f"repeats (default {REPEAT})")
    args = parser.parse_args()
    print(format_table(run(args.cases, args.repeat)))


if __name__ == "__main__":
    main()
