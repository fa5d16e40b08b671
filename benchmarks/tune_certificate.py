"""The wall time of a certificate: ``holoforce tune`` on a scenario, each stage timed.

``python benchmarks/tune_certificate.py panda_plane --samples 200 --workers 2`` runs the whole
tuning and prints the time of each stage (bounds, trade-off, the two verification sweeps) and,
for a smaller ``--samples`` than ``--target``, the verification's time per case and the
projected wall time of ``--target`` cases (the bounds and the trade-off do not grow with the
sample). Each progress line of the tuning is printed as it comes with the wall and CPU
seconds so far (this process and its finished workers: ``resource.getrusage``), so that on a
shared machine the CPU time tells what the run needs of 2 quiet cores (CPU / 2 for the parallel
stages) even when the wall time is the load's. The 1-minute load average is printed at the
start and the end. ``--json FILE`` writes the run as one row of ``holoforce bench --json``
(``median_us``: this one run's wall; target ≤ 15 min for 200 cases on 2 cores, issue #26), for
``results_page.py``. It has no ``run()``: ``holoforce bench`` skips it (it takes minutes).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import resource
import sys
import tempfile
import time
import warnings

#: Issue #26: a certificate over ≥ 200 cases in ≤ 15 min on 2 cores.
TARGET_CASES, TARGET_S = 200, 15 * 60.0


def cpu_seconds() -> float:
    """User + system CPU seconds of this process and of its workers that have ended."""
    own, done = (resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))
    return own.ru_utime + own.ru_stime + done.ru_utime + done.ru_stime


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="panda_plane")
    parser.add_argument("--samples", type=int, default=200, help="verification cases")
    parser.add_argument("--target", type=int, default=200, help="cases to project to")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--bound-points", type=int, default=24)
    parser.add_argument("--search", type=int, default=30)
    parser.add_argument("--out", help="certificate folder (default: a temporary one)")
    parser.add_argument("--json", metavar="FILE", help="also write the run as a bench row")
    args = parser.parse_args(argv)

    from holoforce.sweep import LocalEngine
    from holoforce.tuning import tune

    warnings.simplefilter("ignore")
    logging.disable(logging.INFO)
    out = args.out or tempfile.mkdtemp(prefix="tune_bench_")
    t0 = time.perf_counter()
    print(f"load average at the start: {os.getloadavg()[0]:.2f}", flush=True)

    def log(*parts, **_):
        wall, cpu = time.perf_counter() - t0, cpu_seconds()
        print(f"[{wall:7.1f} s wall, {cpu:7.1f} s CPU]", *parts, flush=True)

    cert = tune(
        args.scenario,
        out,
        size=args.samples,
        bound_points=args.bound_points,
        search=args.search,
        engine=LocalEngine(args.workers),
        plots=False,
        log=log,
    )
    total = time.perf_counter() - t0
    print(f"{args.scenario}: {args.samples} cases, {args.workers} workers, total {total:.1f} s")
    for stage, seconds in cert.timings.items():
        print(f"  {stage:20s} {seconds:8.1f} s")
    sweeps = sum(v for k, v in cert.timings.items() if k.startswith("verify"))
    fixed = total - sweeps
    per_case = sweeps / (args.samples * (len(cert.iterations) + 1))
    projected = fixed + per_case * args.target * (len(cert.iterations) + 1)
    print(f"  verification: {per_case:.2f} s per case (all workers), fixed part {fixed:.1f} s")
    print(f"  projected for {args.target} cases: {projected / 60:.1f} min")
    print(f"  passed: {cert.passed}; certificate in {out}")
    cpu = cpu_seconds()
    if args.json:
        from holoforce.atomic import write_text

        row = {
            "name": f"tune/{args.scenario}/{args.samples} cases, {args.workers} workers",
            "backend": "compiled",
            "median_us": total * 1e6,
            "target_us": TARGET_S * 1e6 if args.samples >= TARGET_CASES else None,
            "met": bool(total <= TARGET_S) if args.samples >= TARGET_CASES else None,
            "cpu_s": cpu,
            "verify_s_per_case": per_case,
            "stages_s": dict(cert.timings),
            "passed": cert.passed,
            "load_avg_1min": os.getloadavg()[0],
        }
        write_text(args.json, json.dumps([row], indent=1))
    print(
        f"  CPU {cpu:.1f} s (÷ {args.workers} = {cpu / args.workers / 60:.1f} min); load average "
        f"at the end {os.getloadavg()[0]:.2f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
