"""Benchmark: a user's φ as an expression, compiled, beside the built-in kinds (issue #25).

Rows (``realtime_factor`` per run, medians of interleaved repeats; ``ratio`` is the
expression's RTF over the built-in's, measured in the same run; ``cpu_ratio`` the same from
the process's CPU time, steadier than wall time when other work shares the cores; the 1-minute
load average before and after):

* ``simulation/paper_ellipse/m=1 (compiled)`` — examples/paper_ellipse.toml (the ellipse as an
  expression) against ``paper_two_link`` (the built-in line kind), both compiled, same duration;
  target ratio ≥ 0.8;
* ``simulation/panda_cylinder/m=1 (compiled)`` — examples/panda_cylinder.toml (a cylinder as an
  expression, a task-space path) against ``panda_plane`` (the built-in plane), both compiled;
  target ratio ≥ 0.8;
* ``expression/first_use_compile`` — building the ellipse's constraint with an empty cache
  (SymPy's derivatives, the C source, one compiler call): target ≤ 10 s; its ``second_build_s``
  and ``set_build_s`` fields are a second build and a build with another parameter value
  (``--set``), and ``recompiled`` says whether either compiled anything (target: no).

Run ``python benchmarks/bench_expression.py [--duration S]``; :func:`run` returns the rows.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import format_table, make_row, time_once

from holoforce import cache as user_cache
from holoforce.compiled import core_module
from holoforce.constraints import build_constraint
from holoforce.resources import data_dir
from holoforce.robot import Robot
from holoforce.scenario import load_scenario
from holoforce.simulation import build_simulation
from holoforce.simulation.compiled import choose_backend

EXAMPLES = data_dir("examples")
#: (expression example, built-in example it is measured against)
PAIRS = (("paper_ellipse", "paper_two_link"), ("panda_cylinder", "panda_plane"))
TARGET_RATIO = 0.8
TARGET_FIRST_USE_S = 10.0


def _sim(name: str, duration: float):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build_simulation(
            EXAMPLES / f"{name}.toml",
            overrides={"simulation.duration": duration, "simulation.backend": "auto"},
        )


def pair_row(expression: str, built_in: str, duration: float, repeat: int) -> dict:
    """The expression example's RTF over the built-in example's, repeats interleaved."""
    load_before = os.getloadavg()[0]
    sims = {n: _sim(n, duration) for n in (expression, built_in)}
    backends = {n: choose_backend(s) for n, s in sims.items()}
    walls: dict[str, list[float]] = {n: [] for n in sims}
    cpus: dict[str, list[float]] = {n: [] for n in sims}
    for _ in range(repeat):
        for n, s in sims.items():
            start = time.process_time()  # the process's CPU time of the same run
            walls[n].append(time_once(s.run))
            cpus[n].append(time.process_time() - start)
    rtf = {n: duration / statistics.median(w) for n, w in walls.items()}
    cpu_rtf = {n: duration / statistics.median(c) for n, c in cpus.items()}
    wall = statistics.median(walls[expression])
    row = make_row(
        f"simulation/{expression}/m=1 (compiled)",
        wall / sims[expression].options.n_steps * 1e6,
        statistics.median(walls[built_in]) / sims[built_in].options.n_steps * 1e6,
        backend=backends[expression].name,
        backend_reason=backends[expression].reason,
        built_in=built_in,
        built_in_backend=backends[built_in].name,
        realtime_factor=rtf[expression],
        built_in_realtime_factor=rtf[built_in],
        duration=duration,
        target_rtf_ratio=TARGET_RATIO,
        cpu_ratio=cpu_rtf[expression] / cpu_rtf[built_in],
        load_avg_1min_before=load_before,
        load_avg_1min=os.getloadavg()[0],
    )
    row["ratio"] = rtf[expression] / rtf[built_in]  # the expression's RTF over the built-in's
    row["met"] = bool(row["ratio"] >= TARGET_RATIO)
    return row


def compile_row() -> dict:
    """First use with an empty cache, then a second build and a --set: nothing recompiled."""
    robot = Robot.load("paper_two_link")
    definition = load_scenario(EXAMPLES / "paper_ellipse.toml").constraint.definition
    saved = os.environ.get(user_cache.CACHE_ENV)
    with tempfile.TemporaryDirectory() as folder:
        os.environ[user_cache.CACHE_ENV] = folder
        try:
            start = time.perf_counter()
            first = build_constraint(definition, robot)
            first_s = time.perf_counter() - start
            start = time.perf_counter()
            second = build_constraint(definition, robot)
            second_s = time.perf_counter() - start
            changed = {**definition, "true": {**definition["true"], "a": 1.6}}
            start = time.perf_counter()
            third = build_constraint(changed, robot)
            set_s = time.perf_counter() - start
        finally:
            if saved is None:
                os.environ.pop(user_cache.CACHE_ENV, None)
            else:
                os.environ[user_cache.CACHE_ENV] = saved
    recompiled = second.nominal.functions.compiled_now or third.true.functions.compiled_now
    row = make_row(
        "expression/first_use_compile", first_s * 1e6, None,
        backend=first.nominal.functions.backend, first_use_s=first_s,
        compiled=first.nominal.functions.compiled_now, second_build_s=second_s,
        set_build_s=set_s, recompiled=recompiled, target_us=TARGET_FIRST_USE_S * 1e6,
        load_avg_1min=os.getloadavg()[0],
    )  # fmt: skip
    row["met"] = bool(first_s <= TARGET_FIRST_USE_S and not recompiled)
    return row


def run(duration: float = 5.0, repeat: int = 3, quick: bool = False, only=None) -> list[dict]:
    """All rows (see the module docstring). ``quick``: 1 s simulations, 3 repeats."""
    if quick:
        duration, repeat = min(duration, 1.0), 3
    rows = []
    core, reason = core_module()
    for expression, built_in in PAIRS:
        name = f"simulation/{expression}/m=1 (compiled)"
        if only is not None and not only(name):
            continue
        if core is None:
            rows.append(make_row(name, float("nan"), None, note=f"skipped: {reason}"))
            continue
        rows.append(pair_row(expression, built_in, duration, repeat))
    if only is None or only("expression/first_use_compile"):
        rows.append(compile_row())
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated s (default 5)")
    parser.add_argument("--repeat", type=int, default=3, help="interleaved repeats (default 3)")
    args = parser.parse_args()
    print(format_table(run(duration=args.duration, repeat=args.repeat)))


if __name__ == "__main__":
    main()
