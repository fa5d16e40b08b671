"""``holoforce bench [--json FILE] [--quick] [--only PATTERN]``: the benchmark suite, one table.

Runs ``run()`` of every ``benchmarks/bench_*.py`` (installed with the package; not a package:
each script is imported from its file) and prints one table on this machine: name,
median µs, floor µs (the raw Pinocchio calls the timed code makes, measured in the same run,
repeats interleaved), their ratio, the real-time factor of the simulations, the target and
whether it is met, then what the columns mean and that the targets assume an idle machine
(:data:`COLUMNS`). A library note repeated by the benchmarks (the same scenario built many
times) is printed once, with the count of the repeats (:class:`OnceFilter`). ``--json FILE``
also writes the rows, a list of
``{"name", "median_us", "floor_us", ...}`` (plus ``"realtime_factor"`` for simulations),
atomically (:mod:`holoforce.atomic`).

``--quick`` asks each script for fewer calls per repeat and shorter simulations (the figures
are noisier; the floors are still measured beside them). ``--only PATTERN`` keeps the rows
whose name matches the shell-style PATTERN (a plain word matches as a substring, e.g.
``--only panda`` or ``--only 'controller_step/*'``); scripts that accept ``only`` skip the
cases it excludes.

Examples::

    holoforce bench
    holoforce bench --quick --only regressor
    holoforce bench --json runs/bench.json
"""

from __future__ import annotations

import argparse
import fnmatch
import importlib.util
import inspect
import json
import logging
import math
import sys
import time
from pathlib import Path
from types import ModuleType

from ..atomic import write_text
from ..exceptions import HoloforceError
from ..resources import data_dir
from .options import add_switches

#: The benchmark scripts (``benchmarks/``: installed with the package, see holoforce.resources).
BENCHMARKS_DIR = data_dir("benchmarks")


def benchmarks_dir(path: str | Path | None = None) -> Path:
    """The folder of the benchmark scripts (default: the project's ``benchmarks/``)."""
    folder = Path(path) if path is not None else BENCHMARKS_DIR
    if not folder.is_dir() or not any(folder.glob("bench_*.py")):
        raise HoloforceError(
            f"no benchmark scripts found: {folder} has no bench_*.py. `holoforce bench` runs "
            "the project's benchmarks/ (installed with the package, or a checkout's); "
            "reinstall holoforce or pass --dir"
        )
    return folder


#: Scripts that are not benchmarks of their own (``bench_all.py`` runs this command).
NOT_BENCHMARKS = ("bench_all.py",)


def scripts(folder: Path) -> list[Path]:
    """The benchmark scripts, in name order."""
    return sorted(p for p in folder.glob("bench_*.py") if p.name not in NOT_BENCHMARKS)


def load_script(path: Path) -> ModuleType:
    """Import a benchmark script from its file (its folder first on ``sys.path``, for common)."""
    folder = str(path.parent)
    if folder not in sys.path:
        sys.path.insert(0, folder)
    name = f"holoforce_benchmarks_{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise HoloforceError(f"cannot import the benchmark script {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    if not callable(getattr(module, "run", None)):
        raise HoloforceError(f"benchmark script {path} has no run() -> list[dict]")
    return module


def matches(name: str, pattern: str | None) -> bool:
    """Whether a row name matches ``--only``: a glob, or a substring for a plain word."""
    if pattern is None:
        return True
    if any(ch in pattern for ch in "*?["):
        return fnmatch.fnmatchcase(name, pattern)
    return pattern in name


def run_script(module: ModuleType, quick: bool, only: str | None, stem: str = "") -> list[dict]:
    """``module.run(...)`` with ``quick``/``only`` passed where its signature accepts them.

    A script whose ``run`` takes no ``only`` is skipped under ``--only`` unless the pattern
    matches its name without ``bench_`` (e.g. ``--only sweep`` runs ``bench_sweep.py``).
    """
    params = inspect.signature(module.run).parameters
    kwargs = {}
    if "quick" in params:
        kwargs["quick"] = quick
    if only is not None:
        if "only" in params:
            kwargs["only"] = lambda name: matches(name, only)
        elif not matches(stem.removeprefix("bench_"), only) and not matches(stem, only):
            return []
    rows = module.run(**kwargs)
    return [r for r in rows if matches(str(r.get("name", "")), only)]


def _jsonable(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if hasattr(value, "item"):  # NumPy scalars
        return _jsonable(value.item())
    return value


def write_json(rows: list[dict], path: str | Path) -> Path:
    """Write the rows as JSON atomically (:func:`holoforce.atomic.write_text`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_text(path, json.dumps(_jsonable(rows), indent=2) + "\n")


#: What the table's columns mean, printed under it.
COLUMNS = """\
columns: median µs — the median time of one call of the timed code; floor µs — the raw
Pinocchio calls that code makes, timed in the same run (repeats interleaved); ratio —
median / floor, the cost of holoforce's own work on top of Pinocchio; RTF — real-time factor
of the simulations (simulated seconds per wall second); target — the project's goal for the
row and whether this run met it.
The targets assume an idle machine: on a loaded or shared one (other jobs, CI, a laptop on
battery) the medians rise and a row may read NOT met; the ratios, measured in the same run,
move less. Rerun on an idle machine before reading a NOT met row as a regression."""


class OnceFilter(logging.Filter):
    """Lets each distinct library message through once (the benchmarks build the same
    scenario many times: its notes would repeat), counting the repeats it drops."""

    def __init__(self) -> None:
        super().__init__()
        self.seen: set[tuple[int, str]] = set()
        self.dropped = 0

    def filter(self, record: logging.LogRecord) -> bool:
        key = (record.levelno, record.getMessage())
        if key in self.seen:
            self.dropped += 1
            return False
        self.seen.add(key)
        return True


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    add_switches(parser, {"--quick": "fewer repeats and 1 s simulations (noisier)"})
    parser.add_argument(
        "--only", metavar="PATTERN", help="only rows matching PATTERN (glob or substring)"
    )
    parser.add_argument("--dir", metavar="DIR", help="folder of bench_*.py (default: checkout)")


def run(args: argparse.Namespace) -> int:
    folder = benchmarks_dir(args.dir)
    sys.path.insert(0, str(folder))
    from common import format_table  # benchmarks/common.py

    rows: list[dict] = []
    once = OnceFilter()
    # on the handlers: a logger's own filters never see its children's records
    handlers = logging.getLogger("holoforce").handlers or logging.getLogger().handlers
    for handler in handlers:
        handler.addFilter(once)
    try:
        _run_all(folder, args, rows)
    finally:
        for handler in handlers:
            handler.removeFilter(once)
    if once.dropped:
        print(
            f"holoforce bench: {once.dropped} repeats of the notes above not shown",
            file=sys.stderr,
        )
    if not rows:
        raise HoloforceError(f"no benchmark row matches --only {args.only!r}")
    print(format_table(rows))
    print(COLUMNS)
    if args.json:
        print(f"wrote {write_json(rows, args.json)}", file=sys.stderr)
    return 0


def _run_all(folder: Path, args: argparse.Namespace, rows: list[dict]) -> None:
    """Run every script into ``rows``, saying on stderr which one runs and how long it took."""
    for path in scripts(folder):
        start = time.perf_counter()
        print(f"holoforce bench: {path.name} ...", file=sys.stderr, flush=True)
        got = run_script(load_script(path), args.quick, args.only, path.stem)
        for row in got:
            row.setdefault("script", path.stem)
        rows += got
        print(
            f"holoforce bench: {path.name}: {len(got)} rows in {time.perf_counter() - start:.1f} s",
            file=sys.stderr,
            flush=True,
        )
