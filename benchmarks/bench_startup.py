"""Benchmark: start-up of the command line and of ``import holoforce``, in fresh interpreters.

Rows (``median_us`` is the median wall time of a fresh ``python`` process, µs; ``floor_us`` is
``python -c pass`` timed in the same run, repeats interleaved, so ``ratio`` is the start-up's
cost in empty interpreters):

* ``startup/python -c pass`` — the floor itself,
* ``startup/holoforce --version`` — target ≤ 0.3 s on an idle machine,
* ``startup/holoforce run --help`` — target ≤ 0.5 s,
* ``startup/import holoforce`` — target ≤ 0.5 s.

The command is what the ``holoforce`` entry point runs (``holoforce.cli.main``) with this
interpreter. The targets are idle-machine figures: under load the ratios are the comparable
numbers. Run ``python benchmarks/bench_startup.py``; :func:`run` returns the rows.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import make_row, print_rows

#: The entry point's code (what the installed ``holoforce`` script runs).
_CLI = "import sys; from holoforce.cli import main; sys.exit(main())"

#: name → (argv after the interpreter, target in seconds or None).
CASES = {
    "python -c pass": (["-c", "pass"], None),
    "holoforce --version": (["-c", _CLI, "--version"], 0.3),
    "holoforce run --help": (["-c", _CLI, "run", "--help"], 0.5),
    "import holoforce": (["-c", "import holoforce"], 0.5),
}


def wall(argv: list[str]) -> float:
    """Wall time (s) of one fresh interpreter running ``argv``."""
    start = time.perf_counter()
    subprocess.run([sys.executable, *argv], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def run(repeat: int = 15, quick: bool = False, only=None) -> list[dict]:
    """The rows above, medians of ``repeat`` interleaved repeats (after one warm-up each)."""
    repeat = 7 if quick else repeat
    names = [n for n in CASES if only is None or only(f"startup/{n}") or n == "python -c pass"]
    for name in names:
        wall(CASES[name][0])  # warm-up: the page cache, the .pyc files
    samples: dict[str, list[float]] = {name: [] for name in names}
    for _ in range(repeat):
        for name in names:
            samples[name].append(wall(CASES[name][0]))
    medians = {name: statistics.median(s) for name, s in samples.items()}
    floor = medians["python -c pass"]
    load = os.getloadavg()[0]
    rows = []
    for name in names:
        target = CASES[name][1]
        rows.append(
            make_row(
                f"startup/{name}", medians[name] * 1e6, floor * 1e6,
                None if target is None else target * 1e6, load_avg_1min=load,
            )
        )  # fmt: skip
    return rows


def main() -> None:
    print_rows(run())


if __name__ == "__main__":
    main()
