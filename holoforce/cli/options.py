"""Options shared by the subcommands: on/off switches, the scenario argument and ``--set``;
figure files; logs.

Every subcommand that takes a scenario takes it the same way (a TOML file or the name of one
in ``examples/``, with ``--set KEY=VALUE`` overrides), and every one that draws figures
takes ``--format`` and ``--dpi``.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from typing import Any

from ..outputs.settings import DEFAULT_DPI, FORMATS


def add_switches(parser, switches: Mapping[str, str]) -> None:
    """On/off flags (``store_true``): ``{"--flag": "what it does", ...}``."""
    for flag, text in switches.items():
        parser.add_argument(flag, action="store_true", help=text)


def add_scenario_arguments(parser: argparse.ArgumentParser, *, optional: bool = True) -> None:
    """``SCENARIO`` (a file or a name of ``examples/``; the paper's by default) and ``--set``.

    An omitted optional ``SCENARIO`` is ``None``: the scenario layer's default
    (:func:`holoforce.scenario.load_scenario`), which ``--help`` does not import.
    """
    parser.add_argument(
        "scenario",
        metavar="SCENARIO",
        nargs="?" if optional else None,
        default=None,
        help="the scenario TOML, or the name of an example (`holoforce examples` lists them)"
        + (" (default: the paper's example)" if optional else ""),
    )
    parser.add_argument(
        "--set",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        dest="overrides",
        help="override a scenario key (VALUE a TOML literal), e.g. simulation.duration=2; "
        "repeatable",
    )


def overrides_of(args: argparse.Namespace) -> dict[str, Any]:
    """The ``--set`` overrides as a dict (dotted key → value)."""
    from ..scenario import parse_override

    return dict(parse_override(text) for text in getattr(args, "overrides", []))


def _dpi(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a dpi (a number), got {text!r}") from None
    if not 10 <= value <= 2000:
        raise argparse.ArgumentTypeError(f"expected a dpi between 10 and 2000, got {text!r}")
    return value


def add_figure_arguments(parser) -> None:
    """``--format png|svg|pdf`` and ``--dpi`` of the figures."""
    parser.add_argument(
        "--format", choices=FORMATS, default="png", help="figure file format (default png)"
    )
    parser.add_argument(
        "--dpi", type=_dpi, metavar="N",
        help=f"resolution of PNG figures (default {DEFAULT_DPI})",
    )  # fmt: skip


def add_log_arguments(parser: argparse.ArgumentParser) -> None:
    """``LOG`` and how a command reads it (``view``, ``plot``): a log is data."""
    parser.add_argument("log", metavar="LOG", help="the run's log.npz")
    parser.add_argument(
        "--trust-code",
        action="store_true",
        help="let the rebuild of the run import and run the Python code its scenario names "
        "(a python constraint's factory file); without it such a log is refused, naming the "
        "file",
    )
    parser.add_argument(
        "--max-log-mb",
        type=float,
        default=None,
        metavar="MB",
        help="largest log read, by its arrays' declared sizes (default: the log layer's "
        "simulation.log.MAX_LOG_MB)",
    )


def load_log(args: argparse.Namespace):
    """The log of ``args.log``, read as :func:`add_log_arguments` says."""
    from ..simulation.log import MAX_LOG_MB, Log

    max_mb = getattr(args, "max_log_mb", None)
    return Log.load(
        args.log, trust_code=getattr(args, "trust_code", False),
        max_mb=MAX_LOG_MB if max_mb is None else max_mb,
    )  # fmt: skip
