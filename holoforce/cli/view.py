"""``holoforce view``: the 3-D replay of a run in meshcat, live or as a self-contained HTML.

Examples::

    holoforce view runs/paper/log.npz                    # live, on a server on 127.0.0.1
    holoforce view runs/paper/log.npz --speed 4 --open   # 4× real time, open a browser
    holoforce view runs/paper/log.npz --html paper.html  # offline animation, no server
    holoforce view runs/paper/log.npz --zmq-url tcp://127.0.0.1:6000   # an existing server

For ``holoforce run``, :func:`add_view_arguments` adds ``--view``, ``--html FILE``,
``--no-html``, ``--speed``, ``--fps``, ``--zmq-url``, ``--open``, ``--no-wait``,
``--no-hold``, ``--no-plots`` and ``--paper-figures``; :func:`handle_view_arguments` acts
on ``--html`` and ``--view`` after the run (the plots and ``DIR/view.html`` are written by
:func:`holoforce.outputs.hooks.write_run_outputs`).
"""

from __future__ import annotations

import argparse
import time
import webbrowser
from pathlib import Path
from typing import TYPE_CHECKING

from ..atomic import check_writable
from ..outputs.settings import DEFAULT_FPS
from .options import add_log_arguments, add_switches, load_log

if TYPE_CHECKING:  # pragma: no cover  (imported where used: `--help` loads no meshcat)
    from ..robot import Robot


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return value


def _add_playback(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--speed",
        type=_positive,
        default=1.0,
        metavar="X",
        help="playback speed: 1 = real time (default), 4 = four times faster",
    )
    parser.add_argument(
        "--fps",
        type=_positive,
        default=DEFAULT_FPS,
        metavar="F",
        help=f"frames per simulated second (default {DEFAULT_FPS})",
    )
    parser.add_argument(
        "--zmq-url",
        metavar="URL",
        help="use the meshcat server at URL (default: start one bound to 127.0.0.1)",
    )
    add_switches(parser, {
        "--open": "open the viewer in a web browser",
        "--no-wait": "replay at once instead of waiting for a browser to open the viewer",
        "--no-hold": "exit after the replay (default: keep the server up until Ctrl-C)",
    })  # fmt: skip


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_log_arguments(parser)
    parser.add_argument(
        "--html", metavar="FILE", help="write the animation to FILE instead of a live replay"
    )
    parser.add_argument(
        "--robot",
        metavar="SPEC",
        help="the run's robot (URDF path or name) if the log's meta does not name it",
    )
    _add_playback(parser)


def run(args: argparse.Namespace) -> int:
    from ..outputs.recording import write_html
    from ..robot import Robot

    if args.html:
        check_writable(args.html, what="--html file")
    log = load_log(args)
    robot = Robot.load(args.robot) if getattr(args, "robot", None) else None
    if args.html:
        path = write_html(log, args.html, fps=args.fps, speed=args.speed, robot=robot)
        print(f"wrote {path}")
        return 0
    return live_replay(log, args, robot)


def live_replay(log, args: argparse.Namespace, robot: Robot | None = None) -> int:
    """Replay ``log`` on a live meshcat viewer as the parsed arguments say."""
    from ..outputs.live import LiveViewer
    from ..outputs.rebuild import scene_from_log

    scene = scene_from_log(log, robot)
    with LiveViewer(zmq_url=getattr(args, "zmq_url", None)) as viewer:
        print(f"meshcat viewer: {viewer.web_url}", flush=True)
        if getattr(args, "open", False):
            webbrowser.open(viewer.web_url, new=2)
        viewer.show(scene)
        if not getattr(args, "no_wait", False):
            print("waiting for a browser to open the viewer (Ctrl-C to stop) ...", flush=True)
            viewer.wait_for_browser()
        speed = getattr(args, "speed", 1.0) or 1.0
        shown = viewer.replay(speed=speed, fps=getattr(args, "fps", DEFAULT_FPS) or DEFAULT_FPS)
        print(f"replayed {scene.duration:.3g} s of simulation at {speed:g}× ({shown} frames)")
        if viewer.server is not None and not getattr(args, "no_hold", False):
            print("the viewer stays up; Ctrl-C to stop", flush=True)
            try:
                while viewer.server.running:
                    time.sleep(0.5)
            except KeyboardInterrupt:
                pass
    return 0


# --- for ``holoforce run`` -----------------------------------------------------------------


def add_view_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the output options of ``holoforce run``: 3-D view, HTML animation, plots."""
    group = parser.add_argument_group("3-D view and plots")
    add_switches(group, {"--view": "replay the run live in meshcat after it ends"})
    group.add_argument(
        "--html", metavar="FILE", help="write the HTML animation to FILE (default DIR/view.html)"
    )
    add_switches(group, {
        "--no-html": "write no HTML animation",
        "--no-plots": "write no PNG plots",
        "--paper-figures": "also draw the paper's Figs. 2–6 (default for the paper's example)",
    })  # fmt: skip
    _add_playback(group)


def handle_view_arguments(log, args: argparse.Namespace) -> list[Path]:
    """After ``holoforce run``: write ``--html FILE`` and replay live with ``--view``.

    Returns the files written.
    """
    written = []
    html = getattr(args, "html", None)
    if html and not getattr(args, "no_html", False):
        from ..outputs.recording import write_html  # here: a run without --html needs no meshcat

        fps = getattr(args, "fps", DEFAULT_FPS)
        written.append(write_html(log, Path(html), fps=fps, speed=getattr(args, "speed", 1.0)))
    if getattr(args, "view", False):
        live_replay(log, args)
    return written
