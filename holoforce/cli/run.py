"""``holoforce run [SCENARIO] [--out DIR] [--force] [--set KEY=VALUE ...]``: run a scenario.

The command is :func:`holoforce.run` (:mod:`holoforce.outputs.run`) with its flags: it writes
``DIR/log.npz`` and ``DIR/summary.json`` (each atomically), the plots and ``view.html``, and
``report.md``, then prints a short summary. ``DIR`` defaults to
``runs/<scenario name>`` and the overrides (``runs/paper_two_link+controller.kind=no_robust``);
an existing non-empty ``DIR`` is refused before any work unless ``--force``, which replaces
the files of the run that wrote ``DIR`` before (its manifest ``.holoforce-files.json``: no older
plot is left beside the new ones) and keeps every other file.

Examples::

    holoforce run                                    # examples/paper_two_link.toml
    holoforce run examples/panda_plane.toml --out runs/panda --force
    holoforce run --set simulation.duration=2 --set plant.friction.viscous=0.3
"""

from __future__ import annotations

import argparse
import sys

from ..atomic import check_writable
from ..outputs.run import run as run_scenario
from ..outputs.summary import format_summary
from ..simulation.progress import ProgressBar
from .options import add_figure_arguments, add_scenario_arguments, overrides_of
from .view import add_view_arguments, handle_view_arguments


def add_report_arguments(parser: argparse.ArgumentParser) -> None:
    """The report options of ``holoforce run`` (``report.md`` of every run)."""
    group = parser.add_argument_group("report")
    group.add_argument(
        "--baselines",
        action="store_true",
        help="also run the scenario with the baseline controllers (no_robust, no_adaptation, "
        "computed_torque; and the paper's law without a force extension) and compare them in "
        "report.md (three or four more runs)",
    )
    group.add_argument("--no-report", action="store_true", help="write no report.md")


def register(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "run",
        help="run a scenario and write its log, summary and plots",
        description="Simulate a scenario (TOML): the controller on the nominal model against "
        "the true plant. Writes DIR/log.npz and DIR/summary.json, then the plots and view. "
        "`holoforce examples` lists the example scenarios by name.",
    )
    add_scenario_arguments(parser)
    parser.add_argument(
        "--out", metavar="DIR",
        help="output folder (default: runs/<name>, with +KEY=VALUE for each --set)",
    )  # fmt: skip
    parser.add_argument(
        "--force",
        action="store_true",
        help="write into DIR even if it is not empty (the previous run's files there are "
        "replaced, other files kept)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument(
        "--log-only",
        action="store_true",
        help="write only log.npz and summary.json (no plots, no 3-D view)",
    )
    add_report_arguments(parser)
    add_view_arguments(parser)
    add_figure_arguments(parser.add_argument_group("figure files"))
    parser.set_defaults(func=run)
    return parser


def run(args: argparse.Namespace) -> int:
    if getattr(args, "html", None) and not args.no_html:
        args.html = str(check_writable(args.html, what="--html file").absolute())  # before work
    with ProgressBar(enabled=not (args.no_progress or getattr(args, "quiet", False))) as bar:
        result = run_scenario(
            args.scenario,
            args.out,
            overrides=overrides_of(args),
            force=args.force,
            progress=bar,
            outputs=not args.log_only,
            plots=not args.no_plots,
            paper_figures=args.paper_figures,
            html=not (args.no_html or args.html),
            report=not args.no_report,
            baselines=args.baselines,
            fps=args.fps,
            speed=args.speed,
            format=args.format,
            dpi=args.dpi,
            on_baseline=lambda kind: print(f"baseline {kind} ...", file=sys.stderr),
        )
    written = list(result.files)
    if not args.log_only:
        written += handle_view_arguments(result.log, args)
    print(f"{result.log.meta.get('scenario_name', '')}: {result.out}")
    print(format_summary(result.summary))
    print("wrote " + ", ".join(p.name for p in written))
    return 0
