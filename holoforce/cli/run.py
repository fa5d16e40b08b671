"""``holoforce run [SCENARIO] [--out DIR] [--force] [--set KEY=VALUE ...]``: run a scenario.

The command is :func:`holoforce.run` (:mod:`holoforce.outputs.run`) with its flags: it writes
``DIR/log.npz`` and ``DIR/summary.json`` (each atomically), the plots and ``view.html``, and
``report.md`` (``--outputs`` picks some of them; the plots and view are drawn on one process
per core, ``--jobs``), then prints a short summary. ``DIR`` defaults to
``runs/<scenario name>`` and the overrides (``runs/paper_two_link+controller.kind=no_robust``);
an existing non-empty ``DIR`` is refused before any work unless ``--force``, which replaces
the files of the run that wrote ``DIR`` before (its manifest ``.holoforce-files.json``: no older
plot is left beside the new ones) and keeps every other file.

Examples::

    holoforce run                                    # examples/paper_two_link.toml
    holoforce run examples/panda_plane.toml --out runs/panda --force
    holoforce run --set simulation.duration=2 --set plant.friction.viscous=0.3
    holoforce run --outputs log,summary,plots        # no view.html, no report.md
"""

from __future__ import annotations

import argparse
import sys

from ..atomic import check_writable
from ..outputs.settings import DEFAULT_OUTPUTS
from .options import (
    add_figure_arguments,
    add_scenario_arguments,
    add_switches,
    overrides_of,
)
from .view import add_view_arguments, handle_view_arguments


def add_report_arguments(parser: argparse.ArgumentParser) -> None:
    """The report options of ``holoforce run`` (``report.md`` of every run)."""
    add_switches(parser.add_argument_group("report"), {
        "--baselines": "also run the scenario with the baseline controllers (no_robust, "
        "no_adaptation, computed_torque; and the paper's law without a force extension) and "
        "compare them in report.md (three or four more runs)",
        "--no-report": "write no report.md",
    })  # fmt: skip


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_scenario_arguments(parser)
    parser.add_argument(
        "--out", metavar="DIR",
        help="output folder (default: runs/<name>, with +KEY=VALUE for each --set)",
    )  # fmt: skip
    add_switches(parser, {
        "--force": "write into DIR even if it is not empty (the previous run's files there are "
        "replaced, other files kept)",
        "--no-progress": "no progress bar",
    })  # fmt: skip
    which = parser.add_mutually_exclusive_group()
    which.add_argument(
        "--outputs",
        metavar="LIST",
        help="what to write, comma-separated, of " + ",".join(DEFAULT_OUTPUTS)
        + " (default: all)",
    )  # fmt: skip
    which.add_argument(
        "--log-only",
        action="store_true",
        help="write only log.npz and summary.json (--outputs log,summary)",
    )
    parser.add_argument(
        "--jobs", type=_count, metavar="N",
        help="processes drawing the plots and the view (default: one per core)",
    )  # fmt: skip
    add_report_arguments(parser)
    add_view_arguments(parser)
    add_figure_arguments(parser.add_argument_group("figure files"))


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a number ≥ 1, got {text!r}")
    return value


def run(args: argparse.Namespace) -> int:
    from ..outputs.run import run as run_scenario  # here: `run --help` imports no simulation
    from ..outputs.summary import format_summary
    from ..simulation.progress import ProgressBar

    if getattr(args, "html", None) and not args.no_html:
        args.html = str(check_writable(args.html, what="--html file").absolute())  # before work
    with ProgressBar(enabled=not (args.no_progress or getattr(args, "quiet", False))) as bar:
        result = run_scenario(
            args.scenario,
            args.out,
            overrides=overrides_of(args),
            force=args.force,
            progress=bar,
            outputs=args.outputs if args.outputs is not None else not args.log_only,
            plots=not args.no_plots,
            paper_figures=args.paper_figures,
            html=not (args.no_html or args.html),
            report=not args.no_report,
            baselines=args.baselines,
            fps=args.fps,
            speed=args.speed,
            format=args.format,
            dpi=args.dpi,
            workers=args.jobs,
            on_baseline=lambda kind: print(f"baseline {kind} ...", file=sys.stderr),
        )
    written = list(result.files)
    if not args.log_only:
        written += handle_view_arguments(result.log, args)
    print(f"{result.log.meta.get('scenario_name', '')}: {result.out}")
    print(format_summary(result.summary))
    print("wrote " + ", ".join(p.name for p in written))
    return 0
