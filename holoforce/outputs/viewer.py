"""The 3-D view of a run in meshcat: a live replay on a local server, or a self-contained HTML.

* :func:`write_html` records the scene in memory (a :class:`SceneRecorder` stands in for the
  meshcat server), adds a ``meshcat.animation.Animation`` of the run (robot poses, surfaces,
  force arrows, trail visibility, at ``fps`` frames per second of simulated time) and writes
  ``vis.static_html()``: one file with the viewer's JavaScript inlined and every command
  embedded, which plays with no network and no server.
* :class:`LiveViewer` starts a meshcat server bound to 127.0.0.1 (or connects to one) and
  :meth:`LiveViewer.replay` poses the scene in real time or ``speed`` times faster.

meshcat 0.3.2's own server listens for web clients on all interfaces
(``tornado.web.Application.listen(port)``); :data:`SERVER_SCRIPT` runs the same bridge with
``listen(port, address="127.0.0.1")`` and a ZeroMQ socket on 127.0.0.1, and its start is
waited for (it prints its URLs, then must answer a ZeroMQ request) before anything is sent.
"""

from __future__ import annotations

import base64
import contextlib
import html
import io
import json
import math
import selectors
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import meshcat
import numpy as np
import umsgpack
import zmq
from meshcat.animation import Animation
from meshcat.servers.tree import SceneTree, find_node, walk

from .. import atomic
from ..exceptions import HoloforceError, LogError, ViewerError
from ..robot import Robot
from .plots import log_meta, run_title
from .scene import (
    DESIRED_FORCE_COLOR,
    FORCE_COLOR,
    NOMINAL_SURFACE_COLOR,
    TIME_PATH,
    TRAIL_COLOR,
    TRAIL_PATH,
    TRUE_SURFACE_COLOR,
    FramePainter,
    LivePainter,
    RunScene,
    SceneDrawing,
    homogeneous,
    text_object,
    trail_line,
)

#: Frames per second of simulated time in the HTML animation.
DEFAULT_FPS = 30
#: At most this many animation frames (a longer run gets a lower frame rate).
MAX_FRAMES = 6000
#: At most this many trail pieces in the HTML animation (each appears when reached).
MAX_TRAIL_CHUNKS = 150

# --- offline: the scene in memory, rendered to one HTML file ----------------------------------


def _viewer_js() -> str:
    from meshcat.servers.zmqserver import VIEWER_ROOT

    return (Path(VIEWER_ROOT) / "main.min.js").read_text(encoding="utf-8")


class SceneRecorder:
    """A meshcat "window" that keeps the scene tree in memory, like the server does.

    Give it to ``meshcat.Visualizer(window=SceneRecorder())``; then ``vis.static_html()``
    returns a page that replays every command. Unlike the server's page (which ``fetch``-es
    each command from a data: URL, asynchronously), the commands are decoded and applied in
    order, synchronously, and the animation last.
    """

    def __init__(self) -> None:
        self.tree = SceneTree()
        self.web_url = None
        self.overlay_html = ""
        self.overlay_script = ""

    def send(self, command) -> None:
        data = command.lower()
        kind = data["type"]
        path = [p for p in data.get("path", "").split("/") if p]
        packed = umsgpack.packb(data)
        if kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        else:
            raise ViewerError(f"the scene recorder cannot store a {kind!r} command")

    def commands(self) -> list[bytes]:
        """Every stored command (msgpack) in the order the page applies them."""
        first, last = [], []
        for node in walk(self.tree):
            if node.object is not None:
                first.append(node.object)
            first.extend(node.properties)
            if node.transform is not None:
                first.append(node.transform)
            if node.animation is not None:
                last.append(node.animation)
        return first + last

    def get_scene(self) -> str:
        """The self-contained HTML page (what ``Visualizer.static_html()`` returns)."""
        payload = json.dumps([base64.b64encode(c).decode("ascii") for c in self.commands()])
        return _PAGE.format(
            viewer_js=_viewer_js(),
            commands=payload,
            overlay_html=self.overlay_html,
            overlay_script=self.overlay_script,
        )

    def wait(self):  # meshcat API: nothing to wait for offline
        return None

    def close(self) -> None:
        return None


_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>holoforce — MeshCat</title>
<style>
  body {{ margin: 0; }}
  #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
  #holoforce-overlay {{ position: absolute; left: 10px; top: 10px; padding: 6px 10px;
    font: 14px sans-serif; color: #fff; background: rgba(0, 0, 0, 0.45); border-radius: 4px;
    pointer-events: none; }}
  #holoforce-overlay .swatch {{ display: inline-block; width: 10px; height: 10px;
    margin: 0 4px 0 8px; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
{overlay_html}
<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = {commands};
  for (var i = 0; i < commands.length; i++) {{
    var bytes = Uint8Array.from(atob(commands[i]), function (c) {{ return c.charCodeAt(0); }});
    viewer.handle_command_bytearray(bytes);
  }}
}})();
{overlay_script}
</script>
</body>
</html>
"""


def _swatch(color: int) -> str:
    return f'<span class="swatch" style="background:#{color:06x}"></span>'


def _overlay(scene: RunScene, drawing: SceneDrawing, speed: float, fps: float) -> tuple[str, str]:
    """The HTML overlay (title, time readout, legend) and the script that updates it."""
    lines = []
    if scene.title:
        lines.append(f'<div style="font-weight:bold">{html.escape(scene.title)}</div>')
    lines.append('<div id="holoforce-time">t = 0.00 s</div>')
    if drawing.force is not None:
        scale = f" (1 N = {1000 * drawing.force_scale:.3g} mm)" if drawing.force_scale > 0 else ""
        lines.append(
            f"<div>{_swatch(FORCE_COLOR)}λ measured{_swatch(DESIRED_FORCE_COLOR)}λd desired"
            f"{html.escape(scale)}</div>"
        )
    surfaces = []
    if drawing.true_surface is not None:
        surfaces.append(f"{_swatch(TRUE_SURFACE_COLOR)}true surface")
    if drawing.nominal_surface is not None:
        surfaces.append(f"{_swatch(NOMINAL_SURFACE_COLOR)}nominal surface")
    if surfaces:
        lines.append(f"<div>{''.join(surfaces)}{_swatch(TRAIL_COLOR)}path</div>")
    overlay = '<div id="holoforce-overlay">' + "".join(lines) + "</div>"
    info = {"t0": scene.t0, "duration": scene.duration, "fps": fps, "speed": speed}
    script = f"""
window.holoforce = {json.dumps(info)};
viewer.animator.mixer.timeScale = window.holoforce.speed;
window.holoforce.animationTime = function () {{
  return viewer.animator.actions.reduce(function (a, x) {{ return Math.max(a, x.time); }}, 0);
}};
(function tick() {{
  var t = window.holoforce.t0 + window.holoforce.animationTime();
  document.getElementById("holoforce-time").textContent = "t = " + t.toFixed(2) + " s";
  requestAnimationFrame(tick);
}})();
window.holoforce.ready = true;
"""
    return overlay, script


def _frame_rate(scene: RunScene, fps: float) -> float:
    if not (np.isfinite(fps) and fps > 0):
        raise ViewerError(f"fps must be a positive number, got {fps!r}")
    if scene.duration * fps > MAX_FRAMES:
        return MAX_FRAMES / scene.duration
    return float(fps)


def build_animation(scene: RunScene, drawing: SceneDrawing, vis, fps: float) -> Animation:
    """The run as a meshcat animation: keyframes at ``fps`` per simulated second.

    Animation time τ = t − t0 (the first logged time). The trail is split into pieces that
    become visible when the contact point reaches their end.
    """
    anim = Animation(default_framerate=fps)
    times = scene.frame_times(fps)
    frames = (times - scene.t0) * fps
    contacts = []
    for t, f in zip(times, frames, strict=True):
        state = scene.state(t)
        with anim.at_frame(vis, float(f)) as frame:
            drawing.pose(FramePainter(frame), state)
        contacts.append(state.contact)
    if len(times) >= 2 and all(c is not None for c in contacts):
        _animate_trail(anim, vis, np.asarray(contacts), frames)
    return anim


def _animate_trail(anim: Animation, vis, points: np.ndarray, frames: np.ndarray) -> None:
    k = len(points)
    per = max(1, int(np.ceil((k - 1) / MAX_TRAIL_CHUNKS)))
    last = float(frames[-1])
    for i, start in enumerate(range(0, k - 1, per)):
        end = min(start + per, k - 1)
        path = f"{TRAIL_PATH}/{i:04d}"
        vis[path].set_object(trail_line(points[start : end + 1]))
        keys = {0.0: end == 0, float(frames[end]): True, last: True}
        for f, visible in sorted(keys.items()):
            with anim.at_frame(vis, f) as frame:
                FramePainter(frame).set_visible(path, visible)


def render_html(scene: RunScene, *, fps: float = DEFAULT_FPS, speed: float = 1.0) -> str:
    """The self-contained HTML animation of a run (a string)."""
    if not (np.isfinite(speed) and speed > 0):
        raise ViewerError(f"speed must be a positive number, got {speed!r}")
    fps = _frame_rate(scene, fps)
    recorder = SceneRecorder()
    vis = meshcat.Visualizer(window=recorder)
    drawing = scene.build(vis)
    anim = build_animation(scene, drawing, vis, fps)
    vis.set_animation(anim, play=True, repetitions=1)
    recorder.overlay_html, recorder.overlay_script = _overlay(scene, drawing, speed, fps)
    return vis.static_html()


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path``: a temporary file in the same folder, then os.replace."""
    return atomic.write_text(path, text)


def write_html(
    log,
    path: str | Path,
    *,
    fps: float = DEFAULT_FPS,
    speed: float = 1.0,
    robot=None,
    show_robot: bool = True,
) -> Path:
    """Write the self-contained HTML animation of a log (or of a :class:`RunScene`).

    Args:
        log: a :class:`~holoforce.simulation.log.Log` (its robot and constraints are rebuilt
            from ``log.meta``, see :func:`scene_from_log`), or a ready :class:`RunScene`.
        path: the HTML file (written atomically).
        fps: animation frames per simulated second.
        speed: playback speed (1 = real time).
        robot: the robot of the run, if the log's meta does not name it.
        show_robot: draw the robot (``False`` gives the same scene without it).
    """
    scene = log if isinstance(log, RunScene) else scene_from_log(log, robot, show_robot)
    return write_text_atomic(path, render_html(scene, fps=fps, speed=speed))


# --- the scene of a logged run -----------------------------------------------------------------


def scene_from_log(log, robot=None, show_robot: bool = True) -> RunScene:
    """Rebuild the robot and constraints of a run from its log and make its :class:`RunScene`.

    The run's scenario (``meta["scenario"]`` text, or ``meta["scenario_path"]``) is loaded
    with :func:`holoforce.simulation.scenario.load_scenario` when that exists; else a robot
    spec (``meta["robot"]``) and constraint name (``meta["constraint"]``) are used; else only
    ``robot`` is drawn.

    Raises:
        LogError: the log is not a log, or comes from another robot than the given or
            scenario's one (q width ≠ nq, another robot name).
    """
    for name in ("t", "q", "lam", "lam_d"):
        if getattr(log, name, None) is None:
            raise LogError(f"not a log: it has no array {name!r}")
    run = rebuild_run(log, robot)
    return RunScene(
        robot=run.draw_robot,
        t=log.t,
        q=log.q,
        lam=log.lam,
        lam_d=log.lam_d,
        true_constraint=run.true_constraint,
        nominal_constraint=run.nominal_constraint,
        show_robot=show_robot,
        title=run.title,
    )


@dataclass
class RebuiltRun:
    """The robot and constraints of a logged run, rebuilt from its meta."""

    draw_robot: Robot  #: the plant's robot (the true one if the constraint is uncertain)
    true_constraint: object | None = None
    nominal_constraint: object | None = None
    title: str = ""


def rebuild_run(log, robot: Robot | None = None) -> RebuiltRun:
    """The robot and constraints of a log (see :func:`scene_from_log`).

    Args:
        log: the log.
        robot: the robot of the run, if known; checked against the log's meta.
    """
    meta = log_meta(log)
    title = run_title(meta)
    scenario = _scenario_of(meta)
    if scenario is not None:
        sim = _build_simulation(scenario)
        _check_robot(log, sim.robot, robot, scenario.get("robot.model"))
        uc = sim.constraint
        return RebuiltRun(sim.true_robot, uc.true, uc.nominal, title)
    model, lock, constraint, overrides, perturb = _spec_of(meta)
    if model is None:
        if robot is None:
            raise LogError(
                "the log's meta names no scenario and no robot; pass the robot of the run"
            )
        _check_robot(log, robot, None, None)
        return RebuiltRun(robot, None, None, title)
    nominal_robot = robot if robot is not None else _load_robot(model, lock)
    _check_robot(log, nominal_robot, robot, model)
    if constraint is None:
        return RebuiltRun(nominal_robot, None, None, title)
    from ..constraints.loader import load_constraint

    try:
        true_robot = nominal_robot.perturbed(**perturb) if perturb else None
        uc = load_constraint(constraint, nominal_robot, true_robot, overrides=overrides)
    except HoloforceError as exc:
        raise LogError(f"cannot rebuild the constraint {constraint!r} of the log: {exc}") from exc
    return RebuiltRun(uc.true.robot, uc.true, uc.nominal, title)


def _check_robot(log, run_robot: Robot, given: Robot | None, model: str | None) -> None:
    """The log must come from ``run_robot`` (and a ``given`` robot must be that one)."""
    if given is not None and model is not None and not _same_robot(given, model):
        raise LogError(
            f"the log comes from robot {model!r}, not from the given robot {given.name!r}"
        )
    width = np.shape(log.q)[1] if np.ndim(log.q) == 2 else None
    if width != run_robot.nq:
        raise LogError(
            f"log q has width {width} but robot {run_robot.name!r} has nq = "
            f"{run_robot.nq}: the log comes from another robot"
        )


def _build_simulation(scenario):
    """The run's robot, true robot and constraint, built as the simulator built them."""
    import warnings

    from ..simulation.simulate import build_simulation

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # e.g. the initial-state projection notice
            return build_simulation(scenario)
    except HoloforceError as exc:
        raise LogError(f"cannot rebuild the run of the log from its scenario: {exc}") from exc


def _scenario_of(meta: dict):
    """The run's scenario from its meta (the validated tables, the TOML text or the path)."""
    import tomllib

    from ..exceptions import ScenarioError
    from ..simulation.scenario import load_scenario, scenario_from_dict

    overrides = meta.get("overrides") if isinstance(meta.get("overrides"), dict) else None
    try:
        value = meta.get("scenario")
        if isinstance(value, dict) and "robot" in value:
            return scenario_from_dict(value)
        text = meta.get("scenario_text")
        if isinstance(text, str) and text.strip():
            return scenario_from_dict(tomllib.loads(text), overrides=overrides)
        path = meta.get("scenario_path")
        if isinstance(path, str) and Path(path).is_file():
            return load_scenario(path, overrides=overrides)
    except (ScenarioError, tomllib.TOMLDecodeError) as exc:
        raise LogError(f"the log's scenario cannot be read back: {exc}") from None
    return None


def _spec_of(meta: dict):
    """(robot model, lock, constraint name, constraint overrides, robot perturbations)."""
    robot = meta.get("robot")
    lock = None
    if isinstance(robot, dict):
        lock = robot.get("lock")
        robot = robot.get("model") or robot.get("name")
    constraint = meta.get("constraint")
    overrides: dict = {}
    if isinstance(constraint, dict):
        overrides = _dotted(constraint.get("overrides") or {})
        constraint = constraint.get("name")
    perturb = meta.get("plant_robot") if isinstance(meta.get("plant_robot"), dict) else {}
    return (
        robot if isinstance(robot, str) else None,
        lock,
        constraint if isinstance(constraint, str) else None,
        overrides,
        perturb,
    )


def _dotted(table: dict, prefix: str = "") -> dict:
    """Nested tables as dotted keys; a table with a ``kind`` (a signal) is one value."""
    out = {}
    for key, value in table.items():
        if isinstance(value, dict) and value and "kind" not in value:
            out.update(_dotted(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _same_robot(robot: Robot, model: str) -> bool:
    """Whether ``robot`` is the one a log names (a name, a URDF stem or a URDF path)."""
    names = {robot.name, robot.model.name}
    if robot.urdf_path is not None:
        names |= {robot.urdf_path.stem, str(robot.urdf_path)}
    return model in names or Path(model).stem in names


def _load_robot(model: str, lock) -> Robot:
    from ..exceptions import RobotModelError

    try:
        return Robot.load(model, lock=lock)
    except RobotModelError as exc:
        raise LogError(f"cannot load the log's robot {model!r}: {exc}") from exc


# --- live: a meshcat server on 127.0.0.1 -------------------------------------------------------

#: The server process: meshcat's ZeroMQ–WebSocket bridge, listening on 127.0.0.1 only.
SERVER_SCRIPT = """
import sys
import tornado.web
from meshcat.servers import zmqserver as z

class LoopbackApplication(tornado.web.Application):
    def listen(self, port, address=None, **kwargs):
        return super().listen(port, address="127.0.0.1", **kwargs)

class LoopbackBridge(z.ZMQWebSocketBridge):
    def make_app(self):
        return LoopbackApplication([
            (r"/static/(.*)", z.StaticFileHandlerNoCache,
             {"path": z.VIEWER_ROOT, "default_filename": z.VIEWER_HTML}),
            (r"/", z.WebSocketHandler, {"bridge": self}),
        ])

bridge = LoopbackBridge(host="127.0.0.1")
print("zmq_url=" + bridge.zmq_url, flush=True)
print("web_url=" + bridge.web_url, flush=True)
try:
    bridge.run()
except KeyboardInterrupt:
    pass
"""


def probe_server(zmq_url: str, timeout: float = 5.0) -> str:
    """Ask the meshcat server at ``zmq_url`` for its web URL; fail after ``timeout`` s."""
    ctx = zmq.Context.instance()
    sock = ctx.socket(zmq.REQ)
    sock.setsockopt(zmq.LINGER, 0)
    try:
        sock.connect(zmq_url)
        sock.send(b"url")
        if not sock.poll(int(timeout * 1000)):
            raise ViewerError(
                f"no meshcat server answers at {zmq_url} within {timeout:g} s "
                "(start one, or leave out --zmq-url to start one on 127.0.0.1)"
            )
        return sock.recv().decode("utf-8")
    except zmq.ZMQError as exc:
        raise ViewerError(f"cannot reach a meshcat server at {zmq_url!r}: {exc}") from None
    finally:
        sock.close()


class MeshcatServer:
    """A meshcat server process bound to 127.0.0.1, started and waited for.

    Attributes:
        zmq_url: where the Python side sends commands (``tcp://127.0.0.1:<port>``).
        web_url: the page to open (``http://127.0.0.1:<port>/static/``).
        process: the server process (stopped by :meth:`close`).
        clients: how many browser pages are connected (from the server's own messages).
    """

    def __init__(self, timeout: float = 30.0) -> None:
        self.process = subprocess.Popen(
            [sys.executable, "-u", "-c", SERVER_SCRIPT],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            bufsize=0,  # unbuffered: select() on stdout must see every line
        )
        self.clients = 0
        self._watcher = threading.Thread(target=self._watch_clients, daemon=True)
        self._watcher.start()
        try:
            urls = self._read_urls(timeout)
            self.zmq_url, self.web_url = urls["zmq_url"], urls["web_url"]
            probe_server(self.zmq_url, timeout)  # non-blocking start: wait until it answers
        except BaseException:
            self.close()
            raise

    def _read_urls(self, timeout: float) -> dict[str, str]:
        deadline = time.monotonic() + timeout
        urls: dict[str, str] = {}
        with selectors.DefaultSelector() as sel:
            sel.register(self.process.stdout, selectors.EVENT_READ)
            while len(urls) < 2:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise ViewerError(f"the meshcat server did not start within {timeout:g} s")
                if not sel.select(left):
                    continue
                line = self.process.stdout.readline().decode("utf-8", "replace").strip()
                if not line and self.process.poll() is not None:
                    raise ViewerError(
                        f"the meshcat server exited at start (code {self.process.returncode})"
                    )
                key, _, value = line.partition("=")
                if key in ("zmq_url", "web_url"):
                    urls[key] = value
        return urls

    def _watch_clients(self) -> None:
        """Count the pages connected: the bridge logs "opened:" and "closed:" on stderr."""
        for raw in iter(self.process.stderr.readline, b""):
            line = raw.decode("utf-8", "replace")
            if line.startswith("opened:"):
                self.clients += 1
            elif line.startswith("closed:"):
                self.clients = max(0, self.clients - 1)

    @property
    def running(self) -> bool:
        return self.process.poll() is None

    def close(self) -> None:
        """Stop the server process (this one only)."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        if self.process.stdout is not None:
            self.process.stdout.close()
        self._watcher.join(timeout=5)
        if self.process.stderr is not None:
            self.process.stderr.close()

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class LiveViewer:
    """A meshcat visualizer on a local server: draws a :class:`RunScene` and replays it.

    Args:
        zmq_url: a running server to use; ``None`` starts one on 127.0.0.1 (stopped by
            :meth:`close`).
        timeout: seconds to wait for the server (start and each reply).
    """

    def __init__(self, zmq_url: str | None = None, timeout: float = 30.0) -> None:
        from meshcat.visualizer import ViewerWindow

        self.server = MeshcatServer(timeout) if zmq_url is None else None
        url = self.server.zmq_url if self.server is not None else zmq_url
        try:
            probe_server(url, timeout)
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL
                window = ViewerWindow(zmq_url=url, start_server=False, server_args=[])
            window.zmq_socket.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
            window.zmq_socket.setsockopt(zmq.LINGER, 0)
        except BaseException:
            self.close()
            raise
        self.zmq_url = url
        self.timeout = float(timeout)
        self.web_url = window.web_url
        self.vis = meshcat.Visualizer(window=window)
        self._drawing: SceneDrawing | None = None
        self._scene: RunScene | None = None
        self._text_pose = np.eye(4)

    def wait_for_browser(self, timeout: float | None = None, poll: float = 0.1) -> bool:
        """Block until a browser has the viewer page open; ``False`` after ``timeout`` s.

        With a server of its own the viewer counts the pages the server reports. For a
        server given by URL it uses meshcat's ``wait`` request, which cannot time out (the
        server answers no other request while waiting), so ``timeout`` must be ``None``.
        """
        if self.server is None:
            if timeout is not None:
                raise ViewerError("waiting with a timeout needs a server started here")
            self.vis.window.zmq_socket.setsockopt(zmq.RCVTIMEO, -1)
            try:
                self.vis.wait()
            finally:
                self.vis.window.zmq_socket.setsockopt(zmq.RCVTIMEO, int(self.timeout * 1000))
            return True
        deadline = None if timeout is None else time.monotonic() + timeout
        while self.server.clients == 0:
            if not self.server.running:
                raise ViewerError("the meshcat server stopped")
            if deadline is not None and time.monotonic() > deadline:
                return False
            time.sleep(poll)
        return True

    # --- drawing ----------------------------------------------------------------------------

    def show(self, scene: RunScene) -> SceneDrawing:
        """Clear the scene, draw ``scene`` and pose it at its first time."""
        try:
            self.vis["/meshcat"].delete()
            drawing = scene.build(self.vis)
        except zmq.Again:
            raise self._stopped() from None
        self._scene, self._drawing = scene, drawing
        cam = drawing.camera
        d = -cam.offset / np.linalg.norm(cam.offset)  # viewing direction
        up = np.array([0.0, 0.0, 1.0]) - d[2] * d
        up = up / np.linalg.norm(up) if np.linalg.norm(up) > 1e-6 else np.array([0, 1.0, 0])
        right = np.cross(d, up)
        R = np.column_stack([right, up, -d])  # the text plane faces the camera
        half = float(np.linalg.norm(cam.offset)) * math.tan(math.radians(cam.fov) / 2)
        self._text_size = 0.6 * half  # half the visible height at the target, upper left
        self._text_pose = homogeneous(R, cam.target + 0.8 * half * up - 0.95 * half * right)
        self.pose(scene.t0)
        return drawing

    def pose(self, t: float) -> None:
        """Pose the drawn scene at time t (robot, surfaces, arrows, trail, time text)."""
        if self._scene is None or self._drawing is None:
            raise ViewerError("LiveViewer.pose before show(): nothing is drawn")
        scene = self._scene
        state = scene.state(t)
        try:
            self._drawing.pose(LivePainter(self.vis), state)
            self._show_trail(scene, state.t)
            self.vis[TIME_PATH].set_object(text_object(f"t = {state.t:.2f} s", self._text_size))
            self.vis[TIME_PATH].set_transform(self._text_pose)
        except zmq.Again:
            raise self._stopped() from None

    def _stopped(self) -> ViewerError:
        return ViewerError(f"the meshcat server at {self.zmq_url} stopped answering")

    def _show_trail(self, scene: RunScene, t: float) -> None:
        pts = scene.trail
        if len(pts) < 2:
            return
        k = int(np.searchsorted(scene.trail_times, t, side="right"))
        if k >= 2:
            self.vis[TRAIL_PATH].set_object(trail_line(pts[:k]))

    def replay(
        self,
        scene: RunScene | None = None,
        speed: float = 1.0,
        fps: float = DEFAULT_FPS,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> int:
        """Replay a run at ``speed`` × real time; frames that fall behind are dropped.

        Returns the number of frames shown.
        """
        if not (np.isfinite(speed) and speed > 0):
            raise ViewerError(f"speed must be a positive number, got {speed!r}")
        if scene is not None:
            self.show(scene)
        if self._scene is None:
            raise ViewerError("LiveViewer.replay: no scene to replay")
        scene = self._scene
        times = scene.frame_times(_frame_rate(scene, fps))
        due = (times - scene.t0) / speed  # wall-clock seconds after the start
        start = clock()
        shown = 0
        for k, t in enumerate(times):
            now = clock() - start
            if now < due[k]:
                sleep(due[k] - now)
            elif k + 1 < len(times) and now >= due[k + 1]:
                continue  # behind: the next frame is due already
            self.pose(t)
            shown += 1
        return shown

    def close(self) -> None:
        """Close the connection and stop the server if this viewer started it."""
        vis = getattr(self, "vis", None)
        if vis is not None:
            with contextlib.suppress(Exception):
                vis.window.zmq_socket.close()
        if self.server is not None:
            self.server.close()

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
