"""``holoforce sweep``: grids and Monte Carlo samples of full simulations of a scenario.

Example (the paper's uncertainty set: link length and wall motion amplitude)::

    holoforce sweep examples/paper_two_link.toml \\
        --vary plant.l1=0.95:1.05:11 --vary constraint.amplitude=0:0.02:5 --out runs/sweep
    holoforce sweep examples/paper_two_link.toml --vary plant.l1=0.95:1.05 --samples 200 \\
        --seed 1 --engine dask --scheduler tcp://scheduler:8786 --out runs/mc
    holoforce sweep examples/paper_two_link.toml --set-from uncertainty_set --out runs/set
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..sweep.engines import ENGINES, make_engine
from ..sweep.spec import DEFAULT_SEED_KEY, SweepSpecError, parse_assignment
from .options import add_switches


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "scenario", metavar="SCENARIO", help="the scenario TOML, or the name of one in examples/"
    )
    parser.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="KEY=SPEC",
        help="a varied parameter: KEY=lo:hi:n (grid; with --samples the range [lo, hi]), "
        "KEY=lo:hi (with --samples), or KEY=a,b,c (values). KEY is a dotted scenario key or an "
        "alias of the scenario's [sweep.aliases]. Repeat for more parameters.",
    )
    parser.add_argument(
        "--set-from",
        metavar="TABLE",
        help="the cases of the scenario's [uncertainty_set] (its keys, ranges and sampling "
        "rule; --samples and --seed override its size and seed) instead of --vary",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        dest="fixed",
        help="an override applied to every case (e.g. simulation.duration=2)",
    )
    parser.add_argument(
        "--alias",
        action="append",
        default=[],
        metavar="NAME=KEY",
        help="a short name for a dotted key, besides the scenario's [sweep.aliases]",
    )
    parser.add_argument("--samples", type=int, metavar="N", help="N random cases, not the grid")
    parser.add_argument(
        "--seed", type=int, metavar="S", help="sweep seed (default 0; --set-from: the set's)"
    )
    add_switches(parser, {
        "--common-seed": "give every case the sweep seed (the same noise), not a seed of its own"
    })  # fmt: skip
    parser.add_argument(
        "--seed-key",
        default=DEFAULT_SEED_KEY,
        metavar="KEY",
        help=f"scenario key that receives each case's seed (default {DEFAULT_SEED_KEY}; "
        "'none' sets no seed)",
    )
    add_engine_arguments(parser)
    parser.add_argument("--out", metavar="DIR", help="output folder (default runs/STEM_sweep)")
    add_switches(parser, {"--resume": "continue a sweep in DIR", "--force": "start DIR over"})
    parser.add_argument(
        "--transient",
        type=float,
        metavar="T",
        help="seconds excluded from the after-transient metrics; the same as --set "
        "simulation.transient=T (default: the scenario's)",
    )
    parser.add_argument("--rank-by", metavar="METRIC", help="metric that orders the worst cases")
    parser.add_argument("--worst", type=int, default=5, metavar="K", help="worst cases listed")
    add_switches(parser, {
        "--allow-large": "start a sweep larger than the scenario's sweep.max_cases or "
        "sweep.max_hours",
        "--no-progress": "no progress bar",
        "--fail-on-diverged": "exit with status 1 if any run diverged or failed",
    })  # fmt: skip


def add_engine_arguments(parser: argparse.ArgumentParser) -> None:
    """``--engine``, ``--workers`` and ``--scheduler``: where the runs of a sweep go."""
    parser.add_argument("--engine", choices=ENGINES, default="local", help="default: local")
    parser.add_argument("--workers", type=int, metavar="W", help="workers (default: all cores)")
    parser.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler address")


def run(args: argparse.Namespace) -> int:
    from ..scenario import load_scenario  # here: `sweep --help` runs nothing
    from ..sweep.sweep import (
        all_failed,
        build_spec,
        check_workers,
        spec_from_set,
        sweep_scenario,
    )

    scenario = Path(args.scenario)
    fixed = dict(parse_assignment(text) for text in args.fixed)
    if args.transient is not None:
        fixed["simulation.transient"] = args.transient  # so that the rerun commands carry it
    aliases = dict(_alias(text) for text in args.alias)
    seed_key = None if args.seed_key.lower() == "none" else args.seed_key
    if args.set_from and args.vary:
        raise SweepSpecError("give --vary or --set-from, not both")
    if args.set_from:
        spec = spec_from_set(
            scenario, args.set_from, size=args.samples, seed=args.seed, fixed=fixed,
            seed_key=seed_key, common_seed=args.common_seed,
        )  # fmt: skip
    else:
        spec = build_spec(
            scenario,
            args.vary,
            samples=args.samples,
            seed=0 if args.seed is None else args.seed,
            fixed=fixed,
            aliases=aliases,
            seed_key=seed_key,
            common_seed=args.common_seed,
        )
    workers = args.workers
    if args.engine != "serial" and args.scheduler is None:  # processes of this machine
        limits = load_scenario(scenario, overrides=dict(spec.case(0).overrides)).sweep
        workers, note = check_workers(workers, len(spec.cases()), limits=limits)
        if note:
            print(f"note: {note}", file=sys.stderr)
    engine = make_engine(args.engine, workers=workers, scheduler=args.scheduler)
    out = Path(args.out) if args.out else Path("runs") / f"{scenario.stem}_sweep"
    outcome = sweep_scenario(
        scenario,
        spec,
        out,
        engine=engine,
        resume=args.resume,
        force=args.force,
        progress=not args.no_progress,
        rank_by=args.rank_by,
        worst=args.worst,
        allow_large=args.allow_large,
    )
    print(f"{outcome.summary}")
    print(f"results: {out / 'results.csv'}")
    print(f"report:  {out / 'report.md'}")
    if all_failed(outcome):
        print(
            f"error: every one of the {len(outcome.rows)} runs diverged or failed "
            f"(see {out / 'report.md'})",
            file=sys.stderr,
        )
        return 1
    bad = outcome.count("diverged") + outcome.count("failed")
    return 1 if args.fail_on_diverged and bad else 0


def _alias(text: str) -> tuple[str, str]:
    name, eq, key = text.partition("=")
    if not eq or not name.strip() or not key.strip():
        raise SweepSpecError(f"bad --alias {text!r}: write NAME=dotted.scenario.key")
    return name.strip(), key.strip()
