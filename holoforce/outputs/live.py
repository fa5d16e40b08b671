"""The live 3-D view: a meshcat server on 127.0.0.1 and a real-time replay of a run.

:class:`LiveViewer` starts a meshcat server bound to 127.0.0.1 (or connects to one) and
:meth:`LiveViewer.replay` poses the scene in real time or ``speed`` times faster.

meshcat 0.3.2's own server listens for web clients on all interfaces
(``tornado.web.Application.listen(port)``); :data:`SERVER_SCRIPT` runs the same bridge with
``listen(port, address="127.0.0.1")`` and a ZeroMQ socket on 127.0.0.1, and its start is
waited for (it prints its URLs, then must answer a ZeroMQ request) before anything is sent.
The server runs in a session of its own (a Ctrl-C in the terminal reaches only the viewer,
which stops it) and ends with its parent however the parent ends
(:func:`holoforce.lifetime.die_with_parent`, whose source the script starts with).
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import selectors
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import meshcat
import numpy as np
import zmq

from .. import lifetime
from ..exceptions import ViewerError
from .items import (
    TIME_PATH,
    TRAIL_PATH,
    LivePainter,
    SceneDrawing,
    homogeneous,
    text_object,
    trail_line,
)
from .scene import RunScene, frame_rate
from .settings import DEFAULT_FPS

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

die_with_parent(int(sys.argv[1]))  # no server left behind, whatever ends its parent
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
        script = Path(lifetime.__file__).read_text(encoding="utf-8") + SERVER_SCRIPT
        self.process = subprocess.Popen(
            [sys.executable, "-u", "-c", script, str(os.getpid())],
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
        timeout: seconds to wait for each reply of the server.
        start_timeout: seconds to wait for a server started here, or for a given one, to
            answer first (a loaded machine starts a process slowly; default: 30 s, or
            ``timeout`` when that is longer).
    """

    def __init__(
        self, zmq_url: str | None = None, timeout: float = 30.0, start_timeout: float | None = None
    ) -> None:
        from meshcat.visualizer import ViewerWindow

        start = max(30.0, timeout) if start_timeout is None else start_timeout
        self.server = MeshcatServer(start) if zmq_url is None else None
        url = self.server.zmq_url if self.server is not None else zmq_url
        try:
            probe_server(url, start)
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
        times = scene.frame_times(frame_rate(scene, fps))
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
