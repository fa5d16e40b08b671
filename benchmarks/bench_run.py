"""Benchmark: ``holoforce run paper_two_link`` end to end, and where its wall time goes.

Rows (``median_us``: median wall time in µs over ``repeat`` fresh interpreters, repeats
interleaved with ``python -c pass``, the ``floor_us`` of every row):

* ``run/paper_two_link/end to end`` — the command with today's default outputs (log, summary,
  plots and the paper's figures, view.html, report.md) into a fresh folder; target ≤ 4 s on an
  idle 2-core machine;
* ``run/paper_two_link/end to end, --outputs log,summary`` — the same without the drawing;
* ``run/paper_two_link/end to end, CPU`` — the CPU time (user + system) of the first row's
  command and of every process it started (the drawing pool), against that of
  ``python -c pass``: what a loaded machine changes least (the wall time of a pool is not);
* ``run/paper_two_link/<part>`` — the split, timed inside one fresh interpreter that does what
  the command does: ``imports`` (the command's modules), ``build`` (the simulation, with the
  drawing pool started before it, as the command starts it), ``simulate``, ``log+summary``,
  ``outputs, pool`` (every output drawn the way the command draws them: one process per core,
  the report here meanwhile); then, for comparison, ``imports, drawing`` (matplotlib and the
  view's modules, which the command's process leaves to its pool) and each output drawn alone
  in turn here (``plot <name>``, ``view``, ``report``), and ``outputs, serial`` (their sum).

``run/machine/2 processes (control)``: two CPU-bound loops in two forked processes against the
same two in one, timed in the same run: its ``ratio`` is what the machine gives the pool at that
moment (≈ 2 on an idle 2-core machine; ≈ 1 when other jobs hold the other core, and then the
pool cannot beat the serial outputs). Each row carries the 1-minute load average: under load the
ratios are the figures to compare.
Every timed process runs as an installed copy runs: with its modules' bytecode cached. The
cache is a folder of this run (``PYTHONPYCACHEPREFIX``; nothing is written beside the
sources), filled by one untimed run of the command first; ``PYTHONDONTWRITEBYTECODE``, which
would make each process compile holoforce's sources again (≈ 0.3 s), is not passed on.
Run ``python benchmarks/bench_run.py``; :func:`run` returns the rows.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import make_row, print_rows

TARGET_S = 4.0
_CLI = "import sys; from holoforce.cli import main; sys.exit(main())"

#: The split, in a fresh interpreter: prints one JSON object {part: seconds}.
_SPLIT = r"""
import json, sys, time, tempfile
from pathlib import Path
t = {}
start = time.perf_counter()
import holoforce.cli.run
from holoforce.outputs.run import write_log_and_summary
from holoforce.outputs import render
from holoforce.outputs.hooks import write_report, is_paper_run
from holoforce.scenario import load_scenario
from holoforce.simulation.simulate import build_simulation
mark = time.perf_counter(); t["imports"] = mark - start
tasks = render.output_tasks(plots=True, paper_figures=True, view=True)
with render.output_pool(len(tasks)) as pool:  # as the command: started before the build
    sim = build_simulation(load_scenario("paper_two_link"))
    now = time.perf_counter(); t["build"] = now - mark; mark = now
    log = sim.run()
    now = time.perf_counter(); t["simulate"] = now - mark; mark = now
    out = Path(tempfile.mkdtemp())
    write_log_and_summary(log, out)
    now = time.perf_counter(); t["log+summary"] = now - mark; mark = now
    tasks = render.output_tasks(plots=True, paper_figures=is_paper_run(log), view=True)
    (out / "pool").mkdir()
    render.render_outputs(log, out / "pool", tasks, pool=pool,
                          alongside=lambda: write_report(log, out / "pool", simulation=sim))
    now = time.perf_counter(); t["outputs, pool"] = now - mark; mark = now
import matplotlib.figure, matplotlib.backends.backend_agg, holoforce.outputs.recording
now = time.perf_counter(); t["imports, drawing"] = now - mark; mark = now
(out / "serial").mkdir()
for task in tasks:
    render.render_one(log, out / "serial", task)
    now = time.perf_counter(); t["view" if task == render.VIEW else f"plot {task}"] = now - mark
    mark = now
write_report(log, out / "serial", simulation=sim)
now = time.perf_counter(); t["report"] = now - mark; mark = now
print(json.dumps(t))
"""


#: Iterations of the control's CPU-bound loop (about 0.2 s on this machine).
CPU_LOOP = 2_000_000


def _spin(count: int) -> int:
    total = 0
    for i in range(count):
        total += i
    return total


def machine_ratio() -> tuple[float, float]:
    """Seconds of two CPU loops here, and in two forked processes at once."""
    import multiprocessing

    start = time.perf_counter()
    _spin(CPU_LOOP), _spin(CPU_LOOP)
    serial = time.perf_counter() - start
    with multiprocessing.get_context("fork").Pool(2) as pool:
        pool.map(_spin, [1, 1])  # started before the clock
        start = time.perf_counter()
        pool.map(_spin, [CPU_LOOP, CPU_LOOP])
        both = time.perf_counter() - start
    return serial, both


def _environment(cache: str) -> dict[str, str]:
    """The timed processes' environment: this one's, with the bytecode cached in ``cache``."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = cache
    return env


def _wall(argv: list[str], cwd: str, env: dict[str, str], cpu: list | None = None) -> float:
    """Seconds of wall time of ``python argv``; its CPU seconds (user + system, its own and
    its children's) appended to ``cpu``."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([sys.executable, *argv], check=True, cwd=cwd, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, env=env)  # fmt: skip
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if cpu is not None:
        cpu.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return wall


#: The two end-to-end rows, the first one's CPU row and the machine's control row.
ENDS = ("end to end", "end to end, --outputs log,summary")
CPU = "end to end, CPU"
MACHINE = "run/machine/2 processes (control)"


def row_names() -> list[str]:
    """Every row name :func:`run` can return (an ``only`` that matches none skips the runs)."""
    from holoforce.outputs import render

    tasks = render.output_tasks(plots=True, paper_figures=True, view=True)
    parts = [*ENDS, CPU, "imports", "build", "simulate", "log+summary", "report", "outputs, pool",
             "imports, drawing", "outputs, serial",
             *("view" if t == render.VIEW else f"plot {t}" for t in tasks)]  # fmt: skip
    return [*(f"run/paper_two_link/{part}" for part in parts), MACHINE]


def run(repeat: int = 3, quick: bool = False, only=None) -> list[dict]:
    """The rows above (``quick``: one repeat); nothing is run when ``only`` rejects them all."""
    if only is not None and not any(map(only, row_names())):
        return []
    repeat = 1 if quick else repeat
    ends = {name: [] for name in ENDS}
    split: dict[str, list[float]] = {}
    floor, control, cpu_floor, cpu = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        env = _environment(os.path.join(tmp, "bytecode"))
        _wall(["-c", _CLI, "-q", "run", "--no-progress", "--out", "warm-up"], tmp, env)
        for k in range(repeat):
            floor.append(_wall(["-c", "pass"], tmp, env, cpu_floor))
            ends["end to end"].append(_wall(
                ["-c", _CLI, "-q", "run", "--no-progress", "--out", f"all{k}"], tmp, env, cpu
            ))  # fmt: skip
            ends["end to end, --outputs log,summary"].append(_wall(
                ["-c", _CLI, "-q", "run", "--no-progress", "--out", f"log{k}",
                 "--outputs", "log,summary"], tmp, env,
            ))  # fmt: skip
            done = subprocess.run([sys.executable, "-c", _SPLIT], check=True, cwd=tmp,
                                  capture_output=True, text=True, env=env)  # fmt: skip
            for part, seconds in json.loads(done.stdout.splitlines()[-1]).items():
                split.setdefault(part, []).append(seconds)
            control.append(machine_ratio())
    load = os.getloadavg()[0]
    floor_us = statistics.median(floor) * 1e6
    medians = {part: statistics.median(s) for part, s in split.items()}
    drawn = [p for p in medians if p.startswith("plot ") or p in ("view", "report")]
    medians["outputs, serial"] = sum(medians[p] for p in drawn)
    rows = [
        make_row(f"run/paper_two_link/{name}", statistics.median(s) * 1e6, floor_us,
                 TARGET_S * 1e6 if name == "end to end" else None, load_avg_1min=load)
        for name, s in ends.items()
    ]  # fmt: skip
    rows.append(make_row(f"run/paper_two_link/{CPU}", statistics.median(cpu) * 1e6,
                         statistics.median(cpu_floor) * 1e6, load_avg_1min=load))  # fmt: skip
    rows += [
        make_row(f"run/paper_two_link/{part}", seconds * 1e6, floor_us, load_avg_1min=load)
        for part, seconds in medians.items()
    ]
    serial = statistics.median(c[0] for c in control)
    both = statistics.median(c[1] for c in control)
    machine = make_row(MACHINE, both * 1e6, serial * 1e6, load_avg_1min=load)
    machine["ratio"] = serial / both  # the throughput ratio of two processes over one
    rows.append(machine)
    unnamed = {r["name"] for r in rows} - set(row_names())
    if unnamed:  # row_names() must know every row, or an --only could skip a row it matches
        raise RuntimeError(f"bench_run: rows missing from row_names(): {sorted(unnamed)}")
    return [r for r in rows if only is None or only(r["name"])]


def main() -> None:
    print_rows(run())


if __name__ == "__main__":
    main()
