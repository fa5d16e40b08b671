"""The 3-D view (outputs.scene, items, recording, live, rebuild) and ``holoforce view``.

Everything here runs without a browser; tests/browser/ opens the pages in Chromium.
"""

from __future__ import annotations

import base64
import json
import math
import os
import re
import socket

import meshcat
import numpy as np
import pytest
import umsgpack
from meshcat.animation import Animation
from processes import gone
from synthetic_log import paper_log

from holoforce.cli import main
from holoforce.constraints.loader import load_constraint
from holoforce.exceptions import HoloforceError, LogError
from holoforce.outputs import live as live_mod
from holoforce.outputs.items import ArrowItem, SurfaceItem, rotation_from_to
from holoforce.outputs.live import LiveViewer, probe_server
from holoforce.outputs.rebuild import scene_from_log
from holoforce.outputs.recording import SceneRecorder, build_animation, render_html, write_html
from holoforce.outputs.scene import CameraView, RunScene
from holoforce.robot import Robot
from holoforce.scenario import load_scenario
from holoforce.simulation import build_simulation

RNG = np.random.default_rng(7)


@pytest.fixture(scope="module")
def paper_robot():
    return Robot.load("paper_two_link")


@pytest.fixture(scope="module")
def paper_constraint():
    """The paper run's constraint pair, as its scenario builds it (true robot: l1 = 0.95)."""
    return build_simulation(load_scenario("paper_two_link")).constraint


@pytest.fixture(scope="module")
def log(paper_constraint):
    return paper_log(paper_constraint)


@pytest.fixture(scope="module")
def scene(log):
    return scene_from_log(log)


# --- geometry of the drawn items ---------------------------------------------------------------


def test_rotation_from_to_maps_a_onto_b_at_random_and_opposite_vectors():
    for _ in range(20):
        a, b = RNG.standard_normal(3), RNG.standard_normal(3)
        R = rotation_from_to(a, b)
        np.testing.assert_allclose(R @ (a / np.linalg.norm(a)), b / np.linalg.norm(b), atol=1e-12)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    R = rotation_from_to([0, 1, 0], [0, -1, 0])
    np.testing.assert_allclose(R @ [0, 1, 0], [0, -1, 0], atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_an_arrow_starts_at_its_origin_and_ends_at_origin_plus_vector():
    arrow = ArrowItem("a", 0xFF0000, radius=0.01, head_length=0.05)
    for length in (0.02, 0.3, 1.7):  # shorter and longer than the head
        origin = RNG.standard_normal(3)
        vector = RNG.standard_normal(3)
        vector *= length / np.linalg.norm(vector)
        nodes = arrow.placement(origin, vector)
        root, _ = nodes["a"]
        np.testing.assert_allclose(root[:3, 3], origin)
        np.testing.assert_allclose(root[:3, 1], vector / length, atol=1e-12)  # y along vector
        _, shaft_scale = nodes["a/shaft"]
        head_T, head_scale = nodes["a/head"]
        tip = head_T[1, 3] + head_scale[1] * arrow.head_length  # along the arrow's y
        assert tip == pytest.approx(length, rel=1e-12)
        assert shaft_scale[1] == pytest.approx(head_T[1, 3], abs=1e-6)  # head on the shaft


def test_surface_patches_lie_on_their_surface(paper_constraint):
    surface = paper_constraint.true.surface(0.4)
    anchor = np.array([1.2, 0.1, 1.3])
    item = SurfaceItem("s", "plane", 0, anchor, half_size=0.5)
    T, scale = item.placement(surface)
    n = surface.normal
    np.testing.assert_allclose(T[:3, 2], n, atol=1e-12)  # the box's thin axis is the normal
    assert n @ T[:3, 3] == pytest.approx(n @ surface.point)  # its centre is on the plane
    np.testing.assert_allclose(np.cross(T[:3, 3] - anchor, n), 0, atol=1e-12)  # nearest anchor
    assert scale is None


def test_camera_framing_sees_every_point_and_a_planar_arm_from_the_side():
    pts = np.column_stack([RNG.uniform(0, 2, 50), np.zeros(50), RNG.uniform(0, 1.5, 50)])
    cam = CameraView.framing(pts)
    axis = -cam.offset / np.linalg.norm(cam.offset)
    eye = cam.target + cam.offset
    for p in pts:
        d = (p - eye) / np.linalg.norm(p - eye)
        assert math.degrees(math.acos(d @ axis)) < cam.fov / 2
    assert cam.offset[1] < 0 and abs(axis[1]) > 0.7  # looks at the x–z plane from −y


# --- the run's scene ---------------------------------------------------------------------------


def test_the_scene_is_rebuilt_from_the_log_meta_with_the_true_robot(scene, paper_constraint):
    assert scene.robot.name == paper_constraint.true.robot.name
    assert scene.true_constraint.name == paper_constraint.true.name
    assert scene.nominal_constraint.name == paper_constraint.nominal.name


def test_states_interpolate_the_log_and_put_the_contact_on_the_true_wall(scene, log):
    k = 17
    state = scene.state(log.t[k])
    np.testing.assert_allclose(state.q, log.q[k])
    mid = scene.state(0.5 * (log.t[k] + log.t[k + 1]))
    np.testing.assert_allclose(mid.q, 0.5 * (log.q[k] + log.q[k + 1]))
    # the drawn robot is the true one: its contact point is on the true (moving) wall
    wall = scene.true_constraint.plane_offset(log.t[k])
    assert state.contact[0] == pytest.approx(wall, abs=1e-9)
    assert state.true_surface.point[0] == pytest.approx(wall)
    assert state.nominal_surface.point[0] == pytest.approx(1.0)


def test_the_force_arrow_is_lambda_along_the_wall_normal(scene, log):
    for k in (0, 30, 60):
        state = scene.state(log.t[k])
        np.testing.assert_allclose(state.force, log.lam[k, 0] * np.array([1.0, 0, 0]), atol=1e-9)
        np.testing.assert_allclose(
            state.desired_force, log.lam_d[k, 0] * np.array([1.0, 0, 0]), atol=1e-9
        )


def test_force_map_reproduces_A_on_a_seven_joint_arm():
    panda = Robot.load("panda")
    uc = load_constraint("panda_tilted_moving_plane", panda)
    q = np.tile(uc.true.reference_q, (3, 1))
    scene = RunScene(
        uc.true.robot, [0.0, 0.5, 1.0], q, np.ones((3, 1)), np.ones((3, 1)), uc.true, uc.nominal
    )
    for t in (0.0, 0.7):
        qk = uc.true.reference_q + 0.05 * RNG.standard_normal(7)
        contact = scene._contact(qk)
        G = scene._force_map(qk, t, contact)
        J = uc.true.robot.frame_jacobian(qk, uc.true.frame)
        r = contact - uc.true.robot.frame_position(qk, uc.true.frame)
        Jp = J[:3] - np.cross(r, J[3:].T).T  # J_v − [r]× J_ω
        np.testing.assert_allclose(G @ Jp, uc.true.jacobian(qk, t), atol=1e-9)
        np.testing.assert_allclose(G[0], uc.true.surface(t).normal, atol=1e-9)


def test_a_log_from_another_robot_is_refused(log, paper_constraint):
    with pytest.raises(LogError, match="another robot"):
        RunScene(Robot.load("panda"), log.t, log.q, log.lam, log.lam_d)
    with pytest.raises(LogError, match="robot 'paper_two_link', not from the given robot 'ur5'"):
        scene_from_log(log, Robot.load("ur5"))
    other = paper_log(paper_constraint, samples=5)
    other.meta["scenario"] = load_scenario("ur5_sphere").to_table()
    with pytest.raises(LogError, match="nq = 6"):
        scene_from_log(other)


def test_a_log_naming_an_unknown_robot_or_constraint_is_refused(paper_constraint):
    with pytest.raises(LogError, match=r"cannot rebuild the run.*robot.model.*'no_such_arm'"):
        scene_from_log(paper_log(paper_constraint, samples=5, meta={"robot": "no_such_arm"}))
    with pytest.raises(LogError, match=r"cannot rebuild the run.*constraint.name.*no_such_wall"):
        scene_from_log(paper_log(paper_constraint, samples=5, meta={"constraint": "no_such_wall"}))


def test_an_empty_log_and_a_non_finite_q_are_refused(paper_constraint):
    robot = paper_constraint.true.robot
    with pytest.raises(LogError, match="empty"):
        RunScene(robot, [], np.zeros((0, 2)), np.zeros((0, 1)), np.zeros((0, 1)))
    q = np.zeros((3, 2))
    q[1, 0] = np.nan
    with pytest.raises(LogError, match="NaN"):
        RunScene(robot, [0, 1, 2], q, np.zeros((3, 1)), np.zeros((3, 1)))


def test_a_diverged_run_ending_on_a_non_finite_force_is_drawn_without_arrow(log, paper_constraint):
    lam = log.lam.copy()
    lam[-1] = np.inf
    scene = RunScene(
        paper_constraint.true.robot,
        log.t,
        log.q,
        lam,
        log.lam_d,
        paper_constraint.true,
        paper_constraint.nominal,
    )
    np.testing.assert_array_equal(scene.state(log.t[-1]).force, 0.0)
    animation = _commands(render_html(scene, fps=5))[-1]["animations"]
    values = [
        v
        for clip in animation
        for track in clip["clip"]["tracks"]
        for key in track["keys"]
        for v in np.atleast_1d(key["value"])
        if not isinstance(v, bool | np.bool_)
    ]
    assert values and np.isfinite(values).all()


def test_a_log_whose_lambda_has_another_width_is_refused(log, paper_constraint):
    with pytest.raises(LogError, match="m = 1"):
        RunScene(
            paper_constraint.true.robot,
            log.t,
            log.q,
            np.zeros((len(log.t), 2)),
            np.zeros((len(log.t), 2)),
            paper_constraint.true,
        )


# --- the offline page ------------------------------------------------------------------------


def _commands(html: str) -> list[dict]:
    payload = re.search(r"var commands = (\[.*?\]);", html, re.S).group(1)
    return [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(payload)]


@pytest.fixture(scope="module")
def html_page(scene):
    return render_html(scene, fps=15)


def test_the_page_is_self_contained(html_page):
    assert "<script src" not in html_page and "<link" not in html_page
    urls = set(re.findall(r"https?://[^\s\"'<>)]+", html_page))
    assert urls <= {"http://www.w3.org/1999/xhtml"}  # an XML namespace, never fetched
    assert "fetch(" not in html_page.split("var viewer =")[1]  # commands are inline


def test_the_page_holds_the_robot_surfaces_arrows_and_one_animation(html_page, scene):
    cmds = _commands(html_page)
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    robot_paths = {f"/meshcat/{p}" for p in scene._robot_item.paths}
    assert robot_paths <= objects and len(robot_paths) == 5
    for path in (
        "surfaces/true",
        "surfaces/nominal",
        "forces/measured/shaft/body",
        "forces/desired/head/body",
    ):
        assert f"/meshcat/{path}" in objects
    assert cmds[-1]["type"] == "set_animation"
    assert [c["type"] for c in cmds].count("set_animation") == 1


def test_the_animation_poses_the_robot_as_forward_kinematics(scene, log):
    fps = 10.0
    vis = meshcat.Visualizer(window=SceneRecorder())
    drawing = scene.build(vis)
    anim = build_animation(scene, drawing, vis, fps)
    assert isinstance(anim, Animation)
    times = scene.frame_times(fps)
    item = scene._robot_item
    for k in (0, 7, len(times) - 1):
        expected = {path: T for path, T, _ in item.placements(scene.state(times[k]).q)}
        for path, T in expected.items():
            clip = anim.clips[vis[path].path]
            track = clip.tracks["position"]
            i = track.frames.index(pytest.approx((times[k] - scene.t0) * fps))
            np.testing.assert_allclose(track.values[i], T[:3, 3], atol=1e-12)


def test_the_trail_appears_piece_by_piece(scene):
    fps = 10.0
    vis = meshcat.Visualizer(window=SceneRecorder())
    anim = build_animation(scene, scene.build(vis), vis, fps)
    pieces = sorted(
        ((p.lower(), c) for p, c in anim.clips.items() if "/trail/" in p.lower()),
        key=lambda pc: pc[0],
    )
    assert len(pieces) >= 2
    shown_at = []
    for _, clip in pieces:
        track = clip.tracks["visible"]
        assert track.values[0] is False and track.values[-1] is True
        shown_at.append(track.frames[track.values.index(True)])
    assert shown_at == sorted(shown_at) and shown_at[0] > 0


def test_write_html_writes_atomically_and_can_leave_the_robot_out(log, tmp_path):
    path = write_html(log, tmp_path / "view.html", fps=10)
    bare = write_html(log, tmp_path / "bare.html", fps=10, show_robot=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bare.html", "view.html"]
    with_robot = {c["path"] for c in _commands(path.read_text()) if c["type"] == "set_object"}
    without = {c["path"] for c in _commands(bare.read_text()) if c["type"] == "set_object"}
    assert any("/robot/" in p for p in with_robot) and not any("/robot/" in p for p in without)
    assert with_robot - without == {p for p in with_robot if "/robot/" in p}


def test_the_panda_page_carries_its_meshes(tmp_path):
    panda = Robot.load("panda")
    uc = load_constraint("panda_tilted_moving_plane", panda)
    q = np.tile(uc.true.reference_q, (2, 1))
    scene = RunScene(
        uc.true.robot, [0.0, 0.1], q, np.ones((2, 1)), np.ones((2, 1)), uc.true, uc.nominal
    )
    cmds = _commands(render_html(scene, fps=10))
    meshes = [c for c in cmds if c["type"] == "set_object" and "/robot/visuals/" in c["path"]]
    assert len(meshes) == len(panda.visual_model.geometryObjects) == 11
    assert all(c["object"]["object"]["type"] == "_meshfile_object" for c in meshes)


def test_commands_are_packed_as_meshcat_packs_them(html_page, scene):
    """#27: the view's commands are packed by msgpack's C packer; the bytes are umsgpack's
    (meshcat's packer), typed arrays (extension values) and meshes included."""
    from holoforce.outputs.recording import pack_command

    panda = Robot.load("panda")
    uc = load_constraint("panda_tilted_moving_plane", panda)
    recorder = SceneRecorder()
    vis = meshcat.Visualizer(window=recorder)
    sent = []
    recorder.send = lambda command: sent.append(command.lower())
    RunScene(uc.true.robot, [0.0, 0.1], np.tile(uc.true.reference_q, (2, 1)), np.ones((2, 1)),
             np.ones((2, 1)), uc.true, uc.nominal).build(vis)  # fmt: skip
    scene.build(vis)
    assert any(isinstance(v, umsgpack.Ext) for c in sent for v in _leaves(c))  # typed arrays
    assert [pack_command(c) for c in sent] == [umsgpack.packb(c) for c in sent]
    assert len(sent) > 20


def _leaves(value):
    if isinstance(value, dict):
        for v in value.values():
            yield from _leaves(v)
    elif isinstance(value, list | tuple):
        for v in value:
            yield from _leaves(v)
    else:
        yield value


def test_bad_playback_settings_are_refused(scene):
    with pytest.raises(HoloforceError, match="speed"):
        render_html(scene, speed=0)
    with pytest.raises(HoloforceError, match="fps"):
        render_html(scene, fps=-1)


# --- the live viewer --------------------------------------------------------------------------


def _listening(port: int) -> set[str]:
    """Local addresses listening on a TCP port (from /proc/net/tcp and tcp6)."""
    found = set()
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            with open(name) as fh:
                lines = fh.read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.split(":")
            if int(p, 16) == port and state == "0A":
                found.add(addr)
    return found


@pytest.fixture(scope="module")
def live():
    with LiveViewer() as viewer:
        yield viewer


def test_the_live_server_listens_on_loopback_only(live):
    if not os.path.exists("/proc/net/tcp"):
        pytest.skip("no /proc/net/tcp on this system")
    web_port = int(re.search(r":(\d+)/", live.web_url).group(1))
    zmq_port = int(live.zmq_url.rsplit(":", 1)[1])
    assert live.web_url.startswith("http://127.0.0.1:")
    for port in (web_port, zmq_port):
        assert _listening(port) == {"0100007F"}  # 127.0.0.1, nothing on 0.0.0.0 or ::


def test_the_live_viewer_draws_and_poses_the_run(live, scene, log):
    live.show(scene)
    live.pose(log.t[40])
    page = live.vis.static_html()  # the server's own record of the scene
    cmds = re.findall(r'base64,([A-Za-z0-9+/=]+)"', page)
    decoded = [umsgpack.unpackb(base64.b64decode(c)) for c in cmds]
    transforms = {c["path"]: c["matrix"] for c in decoded if c["type"] == "set_transform"}
    link = "/meshcat/" + scene._robot_item.paths[-1]
    (_, T, _) = scene._robot_item.placements(log.q[40])[-1]
    np.testing.assert_allclose(np.reshape(transforms[link], (4, 4)).T, T, atol=1e-6)
    objects = {c["path"]: c for c in decoded if c["type"] == "set_object"}
    assert "/meshcat/time" in objects
    trail = objects["/meshcat/trail"]["object"]["geometries"][0]["data"]["attributes"]
    drawn = len(trail["position"]["array"].data) // 12  # float32 x, y, z per point
    assert drawn == np.searchsorted(scene.trail_times, log.t[40], side="right")


def test_replay_keeps_to_the_clock_at_the_given_speed(live, scene):
    now = [0.0]
    slept = []

    def sleep(dt):
        slept.append(dt)
        now[0] += dt

    shown = live.replay(scene, speed=4.0, fps=10, clock=lambda: now[0], sleep=sleep)
    assert shown == len(scene.frame_times(10))
    assert now[0] == pytest.approx(scene.duration / 4.0)


def test_replay_drops_frames_when_it_falls_behind(live, scene, monkeypatch):
    now = [0.0]
    pose = live.pose

    def slow_pose(t, **kwargs):  # a display that needs 0.25 s per frame
        pose(t, **kwargs)
        now[0] += 0.25

    def sleep(dt):
        now[0] += dt

    monkeypatch.setattr(live, "pose", slow_pose)
    frames = len(scene.frame_times(10))
    shown = live.replay(scene, speed=1.0, fps=10, clock=lambda: now[0], sleep=sleep)
    assert scene.duration / 0.25 - 1 <= shown <= scene.duration / 0.25 + 1 < frames
    assert now[0] == pytest.approx(scene.duration + 0.25, abs=0.26)  # kept to real time


def test_a_silent_server_address_fails_fast():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(HoloforceError, match="no meshcat server answers"):
        probe_server(f"tcp://127.0.0.1:{port}", timeout=0.3)
    with pytest.raises(HoloforceError, match="no meshcat server answers"):
        LiveViewer(zmq_url=f"tcp://127.0.0.1:{port}", timeout=0.3, start_timeout=0.3)


def test_a_second_viewer_connects_to_the_running_server_and_leaves_it_up(live, scene):
    with LiveViewer(zmq_url=live.zmq_url, timeout=5.0) as other:
        assert other.server is None and other.web_url == live.web_url
        other.show(scene)
        other.pose(1.0)
    assert live.server.running
    assert probe_server(live.zmq_url, timeout=2.0) == live.web_url


def test_a_server_that_stops_answering_is_an_error(scene):
    viewer = LiveViewer(timeout=1.0)
    try:
        viewer.show(scene)
        viewer.server.close()
        with pytest.raises(HoloforceError, match="stopped answering"):
            viewer.pose(0.5)
    finally:
        viewer.close()


def test_the_server_script_binds_loopback():
    assert 'address="127.0.0.1"' in live_mod.SERVER_SCRIPT
    assert 'host="127.0.0.1"' in live_mod.SERVER_SCRIPT


# --- a real run -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def real_log():
    import warnings

    from holoforce.simulation.simulate import simulate

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the initial-state projection notice
        return simulate("paper_two_link", overrides={"simulation.duration": 0.2})


def test_a_simulated_run_is_rebuilt_from_its_scenario(real_log):
    scene = scene_from_log(real_log)
    assert scene.title == "paper_two_link"
    assert scene.robot.name == real_log.meta["robot"]["true_name"]
    for k in (0, len(real_log.t) // 2, len(real_log.t) - 1):
        t = real_log.t[k]
        state = scene.state(t)
        # the drawn (true) robot's contact point is on the drawn true wall
        assert state.contact[0] == pytest.approx(state.true_surface.point[0], abs=1e-7)
        np.testing.assert_allclose(state.force, [real_log.lam[k, 0], 0, 0], atol=1e-9)


def test_the_run_hook_writes_plots_paper_figures_and_view_html(real_log, tmp_path):
    from holoforce.outputs.hooks import write_run_outputs
    from holoforce.outputs.plots import PAPER_FIGURES, RUN_PLOTS

    written = write_run_outputs(real_log, tmp_path)
    names = {p.name for p in written}
    assert names == {f"{n}.png" for n in (*RUN_PLOTS, *PAPER_FIGURES)} | {"view.html"}
    html = (tmp_path / "view.html").read_text()
    paths = {c["path"] for c in _commands(html) if c["type"] == "set_object"}
    assert any(p.startswith("/meshcat/robot/visuals/") for p in paths)


def test_run_view_replays_live_after_the_run(real_log, tmp_path, capsys):
    import argparse

    from holoforce.cli.view import add_view_arguments, handle_view_arguments

    parser = argparse.ArgumentParser()
    add_view_arguments(parser)
    args = parser.parse_args(
        ["--view", "--no-wait", "--no-hold", "--speed", "50", "--html", str(tmp_path / "a.html")]
    )
    assert handle_view_arguments(real_log, args) == [tmp_path / "a.html"]
    out = capsys.readouterr().out
    assert "meshcat viewer: http://127.0.0.1:" in out and "replayed 0.2 s" in out


# --- the CLI ---------------------------------------------------------------------------------


def test_view_cli_writes_the_html(log, tmp_path, capsys):
    path = log.save(tmp_path / "log.npz")
    out = tmp_path / "out" / "paper.html"
    assert main(["view", str(path), "--html", str(out), "--fps", "10"]) == 0
    assert out.is_file() and "window.holoforce" in out.read_text()
    assert str(out) in capsys.readouterr().out


def test_view_cli_reports_missing_and_truncated_logs(log, tmp_path, capsys):
    assert main(["view", str(tmp_path / "none.npz"), "--html", str(tmp_path / "x.html")]) == 2
    assert "log file not found" in capsys.readouterr().err
    path = log.save(tmp_path / "log.npz")
    path.write_bytes(path.read_bytes()[:-200])
    assert main(["view", str(path), "--html", str(tmp_path / "x.html")]) == 2
    assert "truncated" in capsys.readouterr().err
    assert not (tmp_path / "x.html").exists()


def test_view_cli_refuses_a_log_of_another_robot(log, tmp_path, capsys):
    path = log.save(tmp_path / "log.npz")
    code = main(["view", str(path), "--robot", "ur5", "--html", str(tmp_path / "x.html")])
    assert code == 2
    assert "not from the given robot 'ur5'" in capsys.readouterr().err


def test_view_cli_rejects_a_non_positive_speed(log, tmp_path, capsys):
    path = log.save(tmp_path / "log.npz")
    with pytest.raises(SystemExit):
        main(["view", str(path), "--speed", "0"])
    assert "expected a number > 0" in capsys.readouterr().err


_VIEW_PARENT = """
import time
from holoforce.outputs.live import MeshcatServer
server = MeshcatServer()
port = int(server.zmq_url.rsplit(":", 1)[1])
print(server.process.pid, port, flush=True)
time.sleep(600)
"""


@pytest.mark.skipif(not os.path.exists("/proc/net/tcp"), reason="reads /proc")
@pytest.mark.parametrize("sig", ["SIGTERM", "SIGHUP", "SIGKILL"])
def test_the_server_ends_with_its_parent_whatever_signal_ends_it(sig):
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    parent = subprocess.Popen([sys.executable, "-c", _VIEW_PARENT], stdout=subprocess.PIPE,
                              env=env, text=True)
    try:
        pid, port = (int(x) for x in parent.stdout.readline().split())
        assert _listening(port)
        parent.send_signal(getattr(signal, sig))
        parent.wait(timeout=10)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and (_listening(port) or not gone(pid)):
            time.sleep(0.1)
        assert not _listening(port) and gone(pid)
    finally:
        parent.kill()
        parent.wait()

