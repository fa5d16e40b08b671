"""The ``holoforce`` command line: one module per subcommand, each with ``add_arguments(parser)``
and ``run(args)``; the commands' names, one-line helps and descriptions are one table,
:data:`SUBCOMMANDS`.

Every subcommand calls the same Python API that users call (``holoforce.run``,
``holoforce.simulate`` etc.); the CLI only parses arguments, prints progress and maps holoforce
errors to exit code 2. Messages of the library (``logging``, e.g. the initial state projected
onto the true constraint) are shown on stderr: info and above by default, warnings only with
``-q``, debug too with ``-v``.

Start-up is kept short: a subcommand's module is imported only when that command runs (none
for ``holoforce --help``, which lists the table), each module imports its heavy layers (the
simulation, matplotlib, meshcat, cvxpy) inside the function that runs the command, and
``--version`` imports none of them (:func:`version_text`).
"""

from __future__ import annotations

import argparse
import ctypes
import importlib
import importlib.util
import logging
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import NamedTuple

from ..exceptions import HoloforceError


class Command(NamedTuple):
    """A subcommand: its ``--help`` line and its description; its module
    ``holoforce.cli.<name>`` has ``add_arguments(parser)`` and ``run(args) -> int``."""

    help: str
    description: str


#: Subcommands, in the order ``holoforce --help`` lists them. Add a command by adding an entry
#: and its module.
SUBCOMMANDS = {
    "run": Command(
        "run a scenario and write its log, summary and plots",
        "Simulate a scenario (TOML): the controller on the nominal model against the true "
        "plant. Writes DIR/log.npz and DIR/summary.json, then the plots and view. "
        "`holoforce examples` lists the example scenarios by name.",
    ),
    "design": Command(
        "solve the LMI (22) for a scenario's gains K, Pm, Lambda_f",
        "Design K, Pm, Lambda_f by LMI (22) (Lemma 2) from the givens in the scenario's "
        "[controller.gains]; print them beside the scenario's and the certified γ.",
    ),
    "tune": Command(
        "certify gains over the scenario's [uncertainty_set] and verify them by a sweep",
        "Estimate k̄, d̄3 over the scenario's uncertainty set, solve LMI (22) along a γ grid, "
        "pick a point by a stated rule, verify it (and the scenario's gains) by a sweep over "
        "the set and write certificate.json / certificate.md.",
    ),
    "view": Command(
        "replay a run in 3-D (meshcat), live or as an HTML file",
        "Replay a logged run in meshcat: the robot with its URDF meshes, the true surface "
        "(orange) and the nominal one (blue), the measured force λ (red) and the desired λd "
        "(green) at the contact, the contact's path and the time. Live on a meshcat server "
        "bound to 127.0.0.1, or with --html FILE as one self-contained HTML animation that "
        "plays with no network and no server.",
    ),
    "plot": Command(
        "redraw the plots of a run from its log",
        "Draw tracking (q1 vs q1d, q̇1 vs q̇1d), force (λ vs λd, λ̃), estimates (θ̂ with the "
        "bounds M_i), torques and the constraint residual |φ| of a log; also the paper's "
        "Figs. 2–6 with --paper-figures (default for the paper's example).",
    ),
    "bench": Command(
        "run the benchmark suite and print one table (medians beside their floors)",
        "Time the regressor, constraint step, controller step, plant right-hand side and "
        "simulations (paper arm, 7-DOF Panda, m = 1, 2), each beside the raw Pinocchio calls "
        "it makes, measured in the same run.",
    ),
    "sweep": Command(
        "run a scenario over a grid or random samples of its parameters",
        "Run one full simulation per case of a grid (--vary KEY=lo:hi:n, KEY=a,b,c) or of "
        "--samples N random draws over the given ranges, on a local process pool or on Dask; "
        "write DIR/results.csv as results come (resumable with --resume), plots of the "
        "metrics over the parameters and the worst cases with the command that reruns each "
        "one.",
    ),
    "examples": Command(
        "list the example scenarios (the NAMEs of holoforce run) and scripts",
        "List the example scenarios installed with holoforce, by the name `holoforce run "
        "NAME` takes, and the example scripts and notebooks, one line each.",
    ),
}

#: Prefix of a library message on stderr, by level.
_PREFIX = {logging.DEBUG: "debug", logging.INFO: "note", logging.WARNING: "warning"}

#: Options of ``holoforce`` itself that take no value (they may stand before the command).
_TOP_FLAGS = ("-q", "--quiet", "-v", "--verbose")


def _pinocchio_version() -> str:
    """The installed Pinocchio's version, from its package metadata (no import)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("pin")
    except PackageNotFoundError:
        return "not installed"


def _load_libpinocchio() -> None:
    """Make the core's libpinocchio loadable: the ``pin`` wheel's library, loaded globally
    (what ``import pinocchio`` would do, without its Python binding); else import it."""
    spec = importlib.util.find_spec("pinocchio")
    if spec is not None and spec.origin:  # <prefix>/lib/pythonX.Y/site-packages/pinocchio
        lib = Path(spec.origin).parents[3] / "libpinocchio_default.so"
        if lib.is_file():
            ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
            return
    import pinocchio  # noqa: F401


def core_text() -> str:
    """Whether the compiled core is built, and the Pinocchio it was compiled against."""
    if importlib.util.find_spec("holoforce._core") is None:
        return "compiled core: not built (pip install -e . builds it)"
    try:
        _load_libpinocchio()
        from .. import _core  # type: ignore[attr-defined]
    except (ImportError, OSError) as exc:
        return f"compiled core: present but not loadable ({exc})"
    text = f"compiled core: built against Pinocchio {_core.PINOCCHIO_VERSION}"
    if _pinocchio_version() != _core.PINOCCHIO_VERSION:  # holoforce.compiled then refuses it
        text += " (not the installed one: reinstall holoforce to rebuild it)"
    return text


def version_text() -> str:
    """``holoforce --version``: holoforce's version, the compiled core's, Pinocchio's."""
    from .. import __version__

    return "\n".join(
        [f"holoforce {__version__}", core_text(), f"Pinocchio {_pinocchio_version()}"]
    )


class _Version(argparse.Action):
    """``--version``: print :func:`version_text` (computed only when asked) and exit."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, **kwargs):
        kwargs.setdefault("help", "show the versions of holoforce, its compiled core, Pinocchio")
        super().__init__(option_strings, dest=dest, default=argparse.SUPPRESS, nargs=0, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        print(version_text())
        parser.exit()


def command_of(argv: Iterable[str]) -> str | None:
    """The subcommand named in ``argv`` (its first token past the top-level flags), if any."""
    for token in argv:
        if token not in _TOP_FLAGS:
            return None if token.startswith("-") else token
    return None


def build_parser(
    commands: Iterable[str] | None = None, *, listed: bool = False
) -> argparse.ArgumentParser:
    """The ``holoforce`` parser with the subcommands ``commands`` (default: every one of
    :data:`SUBCOMMANDS`; only their modules are imported). ``listed``: every command is
    listed by its help line, those of ``commands`` alone get their arguments."""
    parser = argparse.ArgumentParser(
        prog="holoforce",
        description="Robust adaptive motion/force control on uncertain holonomic constraints "
        "(Chiu, Lian & Wu, Automatica 2004).",
    )
    parser.add_argument("--version", action=_Version)
    loud = parser.add_mutually_exclusive_group()
    loud.add_argument(
        "-q", "--quiet", action="store_true", help="show only warnings and errors on stderr"
    )
    loud.add_argument(
        "-v", "--verbose", action="store_true", help="also show debug messages on stderr"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    wanted = set(SUBCOMMANDS if commands is None else commands)
    for name, command in SUBCOMMANDS.items():
        if name not in wanted and not listed:
            continue
        child = sub.add_parser(name, help=command.help, description=command.description)
        if name in wanted:
            module = importlib.import_module(f"{__name__}.{name}")
            module.add_arguments(child)
            child.set_defaults(func=module.run)
    return parser


def parser_for(argv: list[str]) -> argparse.ArgumentParser:
    """The parser ``argv`` needs: its command's alone, none for a bare ``--version``, else
    every command listed, none imported (``holoforce --help``; an unknown command gets
    argparse's message)."""
    name = command_of(argv)
    if name in SUBCOMMANDS:
        return build_parser([name])
    if name is None and "--version" in argv and not {"-h", "--help"} & set(argv):
        return build_parser(())
    return build_parser((), listed=True)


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
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = parser_for(argv)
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
