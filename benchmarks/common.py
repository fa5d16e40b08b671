"""Timing helpers shared by the ``benchmarks/bench_*.py`` scripts and ``holoforce bench``.

Every figure is a median over ``repeat`` (≥ 7) repeats of ``number`` calls, timed with
:mod:`timeit` (which disables the garbage collector while it times), after a warm-up call.
A benchmark and its floor are timed *interleaved* (repeat k of every function before repeat
k + 1 of any), so load on this shared machine hits both alike and their ratio stays meaningful.

A row is a dict ``{"name": "<what>/<robot>/m=<m>", "median_us", "floor_us", "ratio",
"target_us", "met", "backend"}`` (plus ``"realtime_factor"`` for simulations; ``backend`` is
"python" unless the row says "compiled", bench_backends.py); :func:`format_table` prints
a list of them.
"""

from __future__ import annotations

import gc
import math
import statistics
import timeit
from collections.abc import Callable, Sequence

import numpy as np

#: Fewest repeats whose median is reported.
MIN_REPEAT = 7


def per_call_us(fn: Callable[[], object], number: int) -> float:
    """µs per call of ``fn`` over ``number`` calls (gc disabled by :mod:`timeit`)."""
    return timeit.Timer(fn).timeit(number=number) / number * 1e6


def measure(
    fns: Sequence[Callable[[], object]], number: int, repeat: int = MIN_REPEAT
) -> list[float]:
    """Median µs per call of each function, repeats interleaved, after one warm-up each."""
    repeat = max(int(repeat), MIN_REPEAT)
    for fn in fns:
        fn()  # warm-up: caches, lazy imports, first-call allocations
    samples: list[list[float]] = [[] for _ in fns]
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            samples[k].append(per_call_us(fn, number))
    return [statistics.median(s) for s in samples]


def measure_pair(
    fn: Callable[[], object], floor: Callable[[], object], number: int, repeat: int = MIN_REPEAT
) -> tuple[float, float]:
    """Median µs per call of ``fn`` and of its ``floor``, repeats interleaved."""
    median_us, floor_us = measure([fn, floor], number, repeat)
    return median_us, floor_us


def time_once(fn: Callable[[], object]) -> float:
    """Wall time (s) of one call of ``fn`` with the garbage collector disabled."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        start = timeit.default_timer()
        fn()
        return timeit.default_timer() - start
    finally:
        if enabled:
            gc.enable()


def cycle(states: Sequence):
    """A function returning the next item of ``states`` on each call, forever."""
    index = [0]
    count = len(states)

    def next_state():
        k = index[0]
        index[0] = k + 1 if k + 1 < count else 0
        return states[k]

    return next_state


def trajectory(constraint, steps: int = 2000, dt: float = 1e-3, amplitude: float = 0.1):
    """States ``(t, q, q̇, q1)`` on ``constraint``: q1 = q1_ref + a sin(ωt + phase_i), one period
    of q1 in ``steps`` steps of ``dt``.

    Time runs forward over the cycle; the last step is one period of q1 after the first, so
    cycling the states (:func:`cycle`) only jumps in t (the surface motion), as a long run
    would drift anyway.
    """
    q1_ref = constraint.reference_q[constraint.partition.q1]
    omega = 2 * math.pi / (steps * dt)
    phases = np.linspace(0.0, 2 * math.pi, len(q1_ref), endpoint=False)
    states = []
    constraint.reset_warm_start()
    for k in range(steps):
        t = k * dt
        q1 = q1_ref + amplitude * np.sin(omega * t + phases)
        dq1 = amplitude * omega * np.cos(omega * t + phases)
        q = constraint.on_manifold(q1, t)
        J, v = constraint.velocity_map(q1, t)
        states.append((t, q, J @ dq1 + v, q1))
    constraint.reset_warm_start()
    return states


def make_row(
    name: str,
    median_us: float,
    floor_us: float | None,
    target_us: float | None = None,
    **extra,
) -> dict:
    """A benchmark row; ``met`` is ``None`` without a target."""
    ratio = median_us / floor_us if floor_us else math.nan
    row = {
        "name": name,
        "median_us": float(median_us),
        "floor_us": None if floor_us is None else float(floor_us),
        "ratio": ratio,
        "target_us": target_us,
        "met": None if target_us is None else bool(median_us <= target_us),
    }
    row.update(extra)
    row.setdefault("backend", "python")  # which implementation ran ("compiled": holoforce._core)
    return row


#: The targets a row may carry, in the order the target column lists them: key → its text.
TARGETS = {
    "target_us": "≤ {:g} µs",
    "target_ratio": "≤ {:g}× floor",
    "target_rneas": "≤ {:g} RNEAs",
    "target_rtf": "RTF ≥ {:g}",
    "target_speedup": "throughput 1 → 2 workers ≥ {:g}×",
    "target_rtf_ratio": "RTF ≥ {:g}× the built-in kind's",
    "target_speedup_of_default": "default run ≥ {:g}× faster",
}


def target_text(row: dict) -> str:
    """The target column of a row: ``≤ 40 µs: met``, ``RTF ≥ 10: NOT met`` or empty."""
    parts = [text.format(row[key]) for key, text in TARGETS.items() if row.get(key) is not None]
    if not parts:
        return ""
    met = row.get("met")
    verdict = "" if met is None else ("met" if met else "NOT met")
    return f"{', '.join(parts)}: {verdict}"


def format_table(rows: Sequence[dict]) -> str:
    """One plain-text table: name, median µs, floor µs, ratio, RTF, RNEAs (the median in C++
    RNEAs of the same robot, measured in the same run), target and met?."""
    width = max([40] + [len(r["name"]) + 1 for r in rows])
    lines = [
        f"{'name':{width}s} {'median µs':>11s} {'floor µs':>10s} {'ratio':>7s} {'RTF':>7s}"
        f" {'RNEAs':>6s}  target"
    ]
    for r in rows:
        floor = "" if r.get("floor_us") is None else f"{r['floor_us']:10.2f}"
        ratio = r.get("ratio")
        ratio_text = "" if ratio is None or not math.isfinite(ratio) else f"{ratio:7.2f}"
        rtf = r.get("realtime_factor")
        rtf_text = "" if rtf is None else f"{rtf:7.2f}"
        rneas = r.get("rneas")
        rnea_text = "" if rneas is None else f"{rneas:6.1f}"
        lines.append(
            f"{r['name']:{width}s} {r['median_us']:11.2f} {floor:>10s} {ratio_text:>7s} "
            f"{rtf_text:>7s} {rnea_text:>6s}  {target_text(r)}"
        )
    return "\n".join(lines)


def print_rows(rows: Sequence[dict]) -> None:
    """A script's ``main``: its rows as :func:`format_table`, then the load they were measured
    under (the first row's ``load_avg_1min``)."""
    print(format_table(rows))
    print(f"(1-minute load average: {rows[0]['load_avg_1min']:.2f})")


def print_breakdown(table: str, title: str, parts, width: int) -> None:
    """A script's ``main`` with a breakdown: its ``table`` of rows, then ``title`` and one line
    per ``(label, µs)`` of ``parts`` (labels ``width`` wide)."""
    print(table)
    print()
    print(title)
    for label, us in parts:
        print(f"  {label:{width}s} {us:8.2f}")
