"""The self-contained HTML replay of a run: the meshcat scene recorded in memory.

:func:`write_html` records the scene in memory (a :class:`SceneRecorder` stands in for the
meshcat server), adds a ``meshcat.animation.Animation`` of the run (robot poses, surfaces,
force arrows, trail visibility, at ``fps`` frames per second of simulated time) and writes
``vis.static_html()``: one file with the viewer's JavaScript inlined and every command
embedded, which plays with no network and no server. The commands are packed by msgpack's C
packer (:func:`pack_command`: the bytes meshcat's pure-Python ``umsgpack`` gives, 15× faster).
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

import meshcat
import msgpack
import numpy as np
import umsgpack
from meshcat.animation import Animation
from meshcat.servers.tree import SceneTree, find_node, walk

from .. import atomic
from ..exceptions import ViewerError
from .items import (
    DESIRED_FORCE_COLOR,
    FORCE_COLOR,
    NOMINAL_SURFACE_COLOR,
    TRAIL_COLOR,
    TRAIL_PATH,
    TRUE_SURFACE_COLOR,
    FramePainter,
    KeyframeQuaternions,
    SceneDrawing,
    trail_line,
)
from .rebuild import scene_from_log
from .scene import RunScene, frame_rate
from .settings import DEFAULT_FPS

#: At most this many trail pieces in the HTML animation (each appears when reached).
MAX_TRAIL_CHUNKS = 150

# --- offline: the scene in memory, rendered to one HTML file ----------------------------------


def _viewer_js() -> str:
    from meshcat.servers.zmqserver import VIEWER_ROOT

    return (Path(VIEWER_ROOT) / "main.min.js").read_text(encoding="utf-8")


def _extension(value):
    """meshcat's msgpack extension values (typed arrays, ``umsgpack.Ext``) for msgpack."""
    if isinstance(value, umsgpack.Ext):
        return msgpack.ExtType(value.type, value.data)
    raise ViewerError(f"a meshcat command holds a {type(value).__name__}: msgpack cannot pack it")


def pack_command(data: dict) -> bytes:
    """A meshcat command (``command.lower()``) as msgpack bytes: ``umsgpack.packb(data)``'s
    bytes, from msgpack's C packer (str and bin types kept apart, floats as doubles)."""
    return msgpack.packb(data, use_bin_type=True, default=_extension)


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
        packed = pack_command(data)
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
  #holoforce-controls {{ position: absolute; left: 10px; bottom: 10px; padding: 4px 8px;
    font: 13px sans-serif; color: #fff; background: rgba(0, 0, 0, 0.45); border-radius: 4px; }}
  #holoforce-controls button {{ font: inherit; margin-right: 8px; }}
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
    overlay = '<div id="holoforce-overlay">' + "".join(lines) + "</div>" + _CONTROLS
    info = {"t0": scene.t0, "duration": scene.duration, "fps": fps, "speed": speed}
    script = f"""
window.holoforce = {json.dumps(info)};
window.holoforce.finished = false;
viewer.animator.mixer.timeScale = window.holoforce.speed;
window.holoforce.animationTime = function () {{
  if (window.holoforce.finished && !viewer.animator.playing) return window.holoforce.duration;
  return viewer.animator.actions.reduce(function (a, x) {{ return Math.max(a, x.time); }}, 0);
}};
// meshcat rewinds every action when the last one ends: remember that the end was reached
viewer.animator.mixer.addEventListener("finished", function () {{
  window.holoforce.finished = true;
}});
// a seek (the time slider) shows the time sought, even after the end
var seek = viewer.animator.seek.bind(viewer.animator);
viewer.animator.seek = function (tau) {{
  window.holoforce.finished = false;
  seek(tau);
}};
window.holoforce.setLoop = function (on) {{
  var THREE = MeshCat.THREE;
  viewer.animator.actions.forEach(function (a) {{
    a.setLoop(THREE.LoopRepeat, on ? Infinity : 1);
  }});
  document.getElementById("holoforce-loop").checked = on;
  if (on && !viewer.animator.playing) window.holoforce.replay();  // looping after the end
}};
window.holoforce.replay = function () {{
  window.holoforce.finished = false;
  window.holoforce.startedAt = performance.now();
  viewer.animator.reset();
  viewer.animator.play();
}};
document.getElementById("holoforce-replay").onclick = window.holoforce.replay;
document.getElementById("holoforce-loop").onchange = function (e) {{
  window.holoforce.setLoop(e.target.checked);
}};
(function tick() {{
  var t = window.holoforce.t0 + window.holoforce.animationTime();
  document.getElementById("holoforce-time").textContent = "t = " + t.toFixed(2) + " s";
  requestAnimationFrame(tick);
}})();
// start once the scene has been drawn (two frames), not while a large page is still loading
requestAnimationFrame(function () {{
  requestAnimationFrame(function () {{
    window.holoforce.replay();
    window.holoforce.ready = true;
  }});
}});
"""
    return overlay, script


#: The playback controls of the HTML page: replay from the start, and loop.
_CONTROLS = (
    '<div id="holoforce-controls"><button id="holoforce-replay" type="button">replay</button>'
    '<label><input id="holoforce-loop" type="checkbox"> loop</label></div>'
)


def build_animation(scene: RunScene, drawing: SceneDrawing, vis, fps: float) -> Animation:
    """The run as a meshcat animation: keyframes at ``fps`` per simulated second.

    Animation time τ = t − t0 (the first logged time). The trail is split into pieces that
    become visible when the contact point reaches their end.
    """
    anim = Animation(default_framerate=fps)
    times = scene.frame_times(fps)
    frames = (times - scene.t0) * fps
    contacts = []
    quaternions = KeyframeQuaternions()  # every frame's, computed at once after the loop
    for t, f in zip(times, frames, strict=True):
        state = scene.state(t)
        with anim.at_frame(vis, float(f)) as frame:
            drawing.pose(FramePainter(frame, quaternions), state)
        contacts.append(state.contact)
    quaternions.fill()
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
    fps = frame_rate(scene, fps)
    recorder = SceneRecorder()
    vis = meshcat.Visualizer(window=recorder)
    drawing = scene.build(vis)
    anim = build_animation(scene, drawing, vis, fps)
    vis.set_animation(anim, play=False, repetitions=1)  # the page starts it when drawn
    recorder.overlay_html, recorder.overlay_script = _overlay(scene, drawing, speed, fps)
    return vis.static_html()


class NotebookView:
    """The self-contained replay shown inline in a notebook (Jupyter, VS Code, nbviewer).

    Its ``_repr_html_`` is an ``<iframe srcdoc=...>`` holding the page of :func:`render_html`:
    no server, no file and no IPython import are needed. ``page`` is the page itself.
    """

    def __init__(self, page: str, height: int = 480) -> None:
        self.page = page
        self.height = int(height)

    def _repr_html_(self) -> str:
        return (
            f'<iframe srcdoc="{html.escape(self.page, quote=True)}" width="100%" '
            f'height="{self.height}" style="border:0" allowfullscreen></iframe>'
        )


def notebook_view(
    log, *, fps: float = DEFAULT_FPS, speed: float = 1.0, height: int = 480, robot=None
) -> NotebookView:
    """The 3-D replay of a log (or a :class:`RunScene`) for a notebook cell: make it the
    cell's value (or ``IPython.display.display`` it)."""
    scene = log if isinstance(log, RunScene) else scene_from_log(log, robot)
    return NotebookView(render_html(scene, fps=fps, speed=speed), height=height)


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
    constraint=None,
) -> Path:
    """Write the self-contained HTML animation of a log (or of a :class:`RunScene`).

    Args:
        log: a :class:`~holoforce.simulation.log.Log` (its robot and constraints are rebuilt
            from ``log.meta``, see :func:`scene_from_log`), or a ready :class:`RunScene`.
        path: the HTML file (written atomically).
        fps: animation frames per simulated second.
        speed: playback speed (1 = real time).
        robot, constraint: the robot and constraint of a run assembled by hand (its log
            has no scenario; see :func:`holoforce.outputs.rebuild.rebuild_run`).
        show_robot: draw the robot (``False`` gives the same scene without it).
    """
    scene = log if isinstance(log, RunScene) else scene_from_log(log, robot, show_robot, constraint)
    return write_text_atomic(path, render_html(scene, fps=fps, speed=speed))
