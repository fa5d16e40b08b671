"""The ``holoforce`` command line: one module per subcommand, each with ``register(sub)``.

Every subcommand calls the same Python API that users call (``holoforce.run``,
``holoforce.simulate`` etc.); the CLI only parses arguments, prints progress and maps holoforce
errors to exit code 2. Messages of the library (``logging``, e.g. the initial state projected
onto the true constraint) are shown on stderr: info and above by default, warnings only with
``-q``, debug too with ``-v``.
"""

from __future__ import annotations

import argparse
import logging
import sys

from ..exceptions import HoloforceError
from . import bench, design, examples, plot, run, sweep, view

#: Subcommand modules, in the order ``holoforce --help`` lists them.
SUBCOMMANDS = (run, design, view, plot, bench, sweep, examples)

#: Prefix of a library message on stderr, by level.
_PREFIX = {logging.DEBUG: "debug", logging.INFO: "note", logging.WARNING: "warning"}


def build_parser() -> argparse.ArgumentParser:
    from .. import __version__

    parser = argparse.ArgumentParser(
        prog="holoforce",
        description="Robust adaptive motion/force control on uncertain holonomic constraints "
        "(Chiu, Lian & Wu, Automatica 2004).",
    )
    parser.add_argument("--version", action="version", version=f"holoforce {__version__}")
    loud = parser.add_mutually_exclusive_group()
    loud.add_argument(
        "-q", "--quiet", action="store_true", help="show only warnings and errors on stderr"
    )
    loud.add_argument(
        "-v", "--verbose", action="store_true", help="also show debug messages on stderr"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in SUBCOMMANDS:
        module.register(sub)
    return parser


class _Prefixed(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        prefix = _PREFIX.get(record.levelno, record.levelname.lower())
        return f"{prefix}: {record.getMessage()}"


def configure_logging(quiet: bool = False, verbose: bool = False) -> logging.Handler:
    """A stderr handler on the ``holoforce`` logger at the level the flags ask for.

    Returns the handler (:func:`main` removes it when the command ends).
    """
    level = logging.WARNING if quiet else logging.DEBUG if verbose else logging.INFO
    from .messages import BarSafeHandler  # notes above a progress bar, never inside it

    handler = BarSafeHandler(sys.stderr)
    handler.setFormatter(_Prefixed())
    logger = logging.getLogger("holoforce")
    logger.addHandler(handler)
    logger.setLevel(level)
    return handler


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    handler = configure_logging(args.quiet, args.verbose)
    try:
        return int(args.func(args) or 0)
    except HoloforceError as exc:
        print(f"holoforce {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"holoforce {args.command}: interrupted", file=sys.stderr)
        return 130
    finally:
        logger = logging.getLogger("holoforce")
        logger.removeHandler(handler)
        logger.setLevel(logging.NOTSET)


if __name__ == "__main__":
    sys.exit(main())
