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
from .options import (
    add_figure_arguments,
    add_log_arguments,
    add_switches,
    load_log,
)

LOGGER = logging.getLogger("holoforce.cli")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_log_arguments(parser)
    parser.add_argument("--out", metavar="DIR", help="output folder (default: the log's folder)")
    add_switches(parser, {
        "--paper-figures": "also draw the paper's Figs. 2–6 (fig2_position ...; default for "
        "the paper's example)",
        "--paper": argparse.SUPPRESS,  # the old name of --paper-figures, kept for a release
    })  # fmt: skip
    add_figure_arguments(parser)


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
