"""``holoforce tune [SCENARIO]``: gains certified over the scenario's uncertainty set.

Reads the scenario's ``[uncertainty_set]`` (ranges of scenario keys and a sampling rule),
estimates the bounds k̄, d̄3 over the set (sampling, then a local search for the worst case),
solves LMI (22) along a grid of γ, picks a point of the trade-off by a stated rule, verifies it
by a sweep over the set (and the scenario's own gains on the same cases), and writes
``certificate.json`` and ``certificate.md`` (with the figures) into ``--out``. ``--write`` puts
the tuned K, Pm, Lambda_f, gamma (and k_bar, d3_bar) into the scenario file.

Examples::

    holoforce tune paper_two_link --out runs/paper_tune
    holoforce tune my_robot.toml --rule knee --samples 400 --workers 2 --write
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .options import add_scenario_arguments, overrides_of

#: The pick rules (kept here so that ``holoforce --help`` imports nothing heavy).
RULES = ("torque", "knee", "gamma")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_scenario_arguments(parser)
    parser.add_argument("--out", metavar="DIR", help="output folder (default runs/NAME_tune)")
    parser.add_argument(
        "--samples", type=int, metavar="N", help="verification cases (default: the set's size)"
    )
    parser.add_argument(
        "--seed", type=int, metavar="S", help="verification seed (default: the set's)"
    )
    parser.add_argument(
        "--rule",
        choices=RULES,
        default="torque",
        help="how the trade-off's point is picked (default torque)",
    )
    parser.add_argument(
        "--gammas", metavar="G,G,...", help="the γ grid (default 9 points from γ/4 to 4γ)"
    )
    parser.add_argument(
        "--lmi-margin", type=float, default=1.0, help="μ in P − γ²Q ⪰ μI (default 1)"
    )
    parser.add_argument(
        "--cost", type=float, default=0.25, help="the knee rule's allowance (default 0.25)"
    )
    parser.add_argument(
        "--bound-points",
        type=int,
        default=24,
        help="points of the set sampled for the bounds (default 24)",
    )
    parser.add_argument(
        "--bound-samples", type=int, default=50, help="(q1, t) samples per point (default 50)"
    )
    parser.add_argument(
        "--search",
        type=int,
        default=30,
        help="evaluations of the worst-case search per bound (default 30)",
    )
    parser.add_argument(
        "--iterations",
        type=int,
        default=2,
        help="re-designs after a failed verification (default 2)",
    )
    parser.add_argument("--engine", choices=("local", "dask", "serial"), default="local")
    parser.add_argument("--workers", type=int, metavar="W", help="workers (default: all cores)")
    parser.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler address")
    parser.add_argument(
        "--no-curve-runs",
        action="store_true",
        help="no run per γ of the curve (then not --rule torque)",
    )
    parser.add_argument("--no-plots", action="store_true", help="no figures")
    parser.add_argument("--progress", action="store_true", help="progress bars of the sweeps")
    parser.add_argument(
        "--write", action="store_true", help="write the tuned gains into the scenario file"
    )


def _gammas(text: str | None) -> list[float] | None:
    from ..exceptions import ScenarioError

    if text is None:
        return None
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise ScenarioError(f"--gammas {text!r}: expected numbers separated by commas") from None
    if not values or any(not v > 0 for v in values):
        raise ScenarioError(f"--gammas {text!r}: every γ must be > 0")
    return values


def run(args) -> int:
    from ..exceptions import ScenarioError
    from ..scenario import scenario_path
    from ..sweep.engines import make_engine
    from ..tuning import GUARANTEE, tune

    path = scenario_path(args.scenario)
    if args.write and not Path(args.scenario).is_file():
        raise ScenarioError(
            f"--write edits the scenario file, and {args.scenario!r} names the example {path}; "
            f"copy it and give the copy's path (cp {path} my_scenario.toml)"
        )
    engine = make_engine(args.engine, workers=args.workers, scheduler=args.scheduler)
    cert = tune(
        path,
        args.out,
        overrides=overrides_of(args),
        size=args.samples,
        seed=args.seed,
        rule=args.rule,
        gammas=_gammas(args.gammas),
        margin=args.lmi_margin,
        cost=args.cost,
        bound_points=args.bound_points,
        bound_samples=args.bound_samples,
        search=args.search,
        iterations=args.iterations,
        engine=engine,
        curve_runs=not args.no_curve_runs,
        progress=args.progress,
        plots=not args.no_plots,
    )
    print(GUARANTEE)
    if args.write:
        _write(path, cert)
    return 0 if cert.passed else 1


def _write(path: Path, cert) -> None:
    from ..atomic import write_text
    from ..tuning.verify import GAIN_KEYS
    from .design import set_gain_values

    g = cert.gains
    values = {k: g[k] for k in GAIN_KEYS}
    values |= {"k_bar": cert.bounds["k_bar"], "d3_bar": cert.bounds["d3_bar"]}
    write_text(path, set_gain_values(path.read_text(), values))
    print(f"wrote {', '.join(values)} into {path} [controller.gains]")
