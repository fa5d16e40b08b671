"""``holoforce plot``: redraw the plots of a run from its log.

Example::

    holoforce plot runs/paper/log.npz                     # PNGs beside the log
    holoforce plot runs/paper/log.npz --out figs --paper-figures --format pdf
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from ..atomic import check_writable
from .options import add_figure_arguments, add_log_arguments, load_log

LOGGER = logging.getLogger("holoforce.cli")


def register(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "plot",
        help="redraw the plots of a run from its log",
        description="Draw tracking (q1 vs q1d, q̇1 vs q̇1d), force (λ vs λd, λ̃), estimates "
        "(θ̂ with the bounds M_i), torques and the constraint residual |φ| of a log; also the "
        "paper's Figs. 2–6 with --paper-figures (default for the paper's example).",
    )
    parser.add_argument("log", metavar="LOG", help="the run's log.npz")
    parser.add_argument("--out", metavar="DIR", help="output folder (default: the log's folder)")
    parser.add_argument(
        "--paper-figures",
        action="store_true",
        help="also draw the paper's Figs. 2–6 (fig2_position ...; default for the paper's "
        "example)",
    )
    # the old name of --paper-figures, kept working for a release
    parser.add_argument("--paper", action="store_true", help=argparse.SUPPRESS)
    add_figure_arguments(parser)
    add_log_arguments(parser)
    parser.set_defaults(func=run)
    return parser


def run(args: argparse.Namespace) -> int:
    from ..outputs.hooks import is_paper_run  # here: `plot --help` imports no matplotlib
    from ..outputs.plots import paper_figures, plot_run

    if args.paper:
        LOGGER.warning("plot --paper is deprecated: use --paper-figures (as holoforce run does)")
    log = load_log(args)
    out = Path(args.out) if args.out else Path(args.log).resolve().parent
    check_writable(out, folder=True, what="plot folder")
    written = plot_run(log, out, format=args.format, dpi=args.dpi)
    if args.paper_figures or args.paper or is_paper_run(log):
        written += paper_figures(log, out, format=args.format, dpi=args.dpi)
    for path in written:
        print(path)
    return 0
