"""The scene of a run on a constraint of one's own: path, forces and the sampled surface."""


import meshcat
import numpy as np
import pytest
from ellipse_example import ellipse_table

from holoforce.constraints import build_constraint
from holoforce.exceptions import LogError
from holoforce.outputs.items import NOMINAL_SURFACE_PATH, TRUE_SURFACE_PATH, SurfaceItem
from holoforce.outputs.recording import SceneRecorder
from holoforce.outputs.scene import RunScene
from holoforce.robot import Robot


@pytest.fixture(scope="module")
def scene():
    robot = Robot.load("paper_two_link")
    uc = build_constraint(ellipse_table(), robot)
    t = np.linspace(0.0, 2.0, 81)
    q = np.array([uc.true.on_manifold([0.75 + 0.3 * np.sin(tk)], tk) for tk in t])
    lam = 5.0 + np.sin(t)
    return RunScene(robot, t, q, lam, lam + 0.5, uc.true, uc.nominal)


def test_a_custom_constraint_shows_its_path_forces_and_a_sampled_surface(scene):
    state = scene.state(0.7)
    np.testing.assert_allclose(state.contact, scene.robot.frame_position(state.q, "ee"))
    assert len(scene.trail) == len(scene.t)
    # the force is Gᵀλ with G = ∂φ/∂p = s W u / ρ at the tip (ρ = 1 on the true ellipse)
    u = state.contact - np.array([0.33, 0.0, 0.18])
    G = np.sqrt(1.53 * 1.17) * np.array([u[0] / 1.53**2, 0.0, u[2] / 1.17**2])
    lam = np.interp(0.7, scene.t, scene.lam[:, 0])
    np.testing.assert_allclose(state.force, lam * G, rtol=1e-6, atol=1e-9)
    for surface, (cx, cz, a, b) in (
        (state.true_surface, (0.33, 0.18, 1.53, 1.17)),
        (state.nominal_surface, (0.3, 0.2, 1.5, 1.2)),
    ):
        assert surface.kind == "curve"
        x, z = surface.points[:, 0], surface.points[:, 2]
        np.testing.assert_allclose(((x - cx) / a) ** 2 + ((z - cz) / b) ** 2, 1.0, atol=1e-9)
    assert scene.state(1.9).true_surface is state.true_surface  # sampled once, drawn still


def test_the_sampled_surfaces_are_drawn_as_lines_at_rest(scene):
    vis = meshcat.Visualizer(window=SceneRecorder())
    drawing = scene.build(vis)
    for item, path in ((drawing.true_surface, TRUE_SURFACE_PATH),
                       (drawing.nominal_surface, NOMINAL_SURFACE_PATH)):  # fmt: skip
        assert item is not None and item.kind == "curve" and item.path == path
        T, scale = item.placement(scene.state(1.0).true_surface)
        np.testing.assert_array_equal(T, np.eye(4))
        assert scale is None
    assert drawing.force is not None and drawing.desired_force is not None


def test_a_sampled_kind_needs_points():
    with pytest.raises(LogError, match="at least 2 points"):
        SurfaceItem("s", "curve", 0, np.zeros(3), 0.5)


@pytest.mark.parametrize("name", ["paper_two_link", "panda_wipe_plane"])
def test_the_floor_is_under_everything_and_the_camera_frames_the_drawn_surface(name):
    from holoforce.outputs.items import FLOOR_PATH, floor_grid
    from holoforce.outputs.rebuild import scene_from_log
    from holoforce.scenario import load_scenario
    from holoforce.simulation import build_simulation
    from holoforce.simulation.log import Log

    sim = build_simulation(load_scenario(name))
    q = np.vstack([sim.q0, sim.q0])
    z, k = np.zeros((2, 1)), len(sim.q0) - 1
    log = Log(t=[0.0, 1.0], q=q, dq=np.zeros_like(q), lam=z + 5, lam_d=z + 5, q1d=q[:, :k],
              dq1d=q[:, :k], tau=np.zeros_like(q), theta_hat=np.zeros((2, 0)), e_m=q[:, :k],
              s=q[:, :k], e_f=z, phi=z, meta=sim.meta)  # fmt: skip
    run = scene_from_log(log)
    recorder = SceneRecorder()
    drawing = run.build(meshcat.Visualizer(window=recorder))
    assert recorder.tree["meshcat"][FLOOR_PATH].object is not None
    assert recorder.tree["Grid"].properties  # meshcat's own grid hidden
    points = run.scene_points()
    floor = floor_grid(points, [0, 0, 1], 1.0)
    assert np.allclose(floor.geometry.position[2], points[:, 2].min(), atol=1e-6)  # lowest z
    # every corner of the drawn true surface is inside the camera's cone
    extent = drawing.true_surface.extent(run.state(run.t0).true_surface)
    cam = drawing.camera
    eye = cam.target + cam.offset
    axis = -cam.offset / np.linalg.norm(cam.offset)
    for p in extent:
        d = (p - eye) / np.linalg.norm(p - eye)
        assert np.degrees(np.arccos(d @ axis)) < cam.fov / 2


# --- a unilateral contact: the measured force arrow goes away during a lift-off ----------------


@pytest.fixture(scope="module")
def lift_off_scene(scene):
    """The run above with a lift-off over 0.6 ≤ t < 1.2 s (λ = 0 there, as MuJoCo logs it)."""
    contact = ((scene.t < 0.6) | (scene.t >= 1.2)).astype(float)
    lam = scene.lam[:, 0] * contact
    return RunScene(scene.robot, scene.t, scene.q, lam, scene.lam_d, scene.true_constraint,
                    scene.nominal_constraint, contact=contact)  # fmt: skip


class _Visibility:
    """A painter that keeps the last visibility set per path (poses are dropped)."""

    def __init__(self) -> None:
        self.visible: dict[str, bool] = {}

    def set_pose(self, path, matrix, scale=None) -> None:
        return None

    def set_visible(self, path: str, visible: bool) -> None:
        self.visible[path] = visible


def test_a_lift_off_has_no_measured_force_and_the_desired_one_stays(lift_off_scene):
    on, off = lift_off_scene.state(0.3), lift_off_scene.state(0.9)
    assert on.touching is True and off.touching is False
    assert np.linalg.norm(on.force) > 1.0
    np.testing.assert_array_equal(off.force, np.zeros(3))
    assert np.linalg.norm(off.desired_force) > 1.0
    # between the last contact sample (0.575) and the first without (0.6), nearer the latter:
    # no force blended from the contact sample
    edge = lift_off_scene.state(0.595)
    assert edge.touching is False
    np.testing.assert_array_equal(edge.force, np.zeros(3))
    assert lift_off_scene.state(1.5).touching is True


def test_the_measured_arrow_is_hidden_during_a_lift_off_only(lift_off_scene, scene):
    from holoforce.outputs.items import DESIRED_FORCE_PATH, FORCE_PATH

    drawing = lift_off_scene.build(meshcat.Visualizer(window=SceneRecorder()))
    seen = []
    for t in (0.3, 0.9, 1.5):
        painter = _Visibility()
        drawing.pose(painter, lift_off_scene.state(t))
        seen.append(painter.visible.get(FORCE_PATH))
        assert DESIRED_FORCE_PATH not in painter.visible  # λd is always drawn
    assert seen == [True, False, True]
    # a bilateral constraint (no contact state) never touches the arrow's visibility
    painter = _Visibility()
    scene.build(meshcat.Visualizer(window=SceneRecorder())).pose(painter, scene.state(0.9))
    assert painter.visible == {}


def test_the_animation_keys_the_arrow_visibility(lift_off_scene):
    from holoforce.outputs.items import FORCE_PATH
    from holoforce.outputs.recording import build_animation

    vis = meshcat.Visualizer(window=SceneRecorder())
    drawing = lift_off_scene.build(vis)
    anim = build_animation(lift_off_scene, drawing, vis, fps=10)
    clip = next(c for p, c in anim.clips.items() if p.lower().endswith(FORCE_PATH))
    track = clip.tracks["visible"]
    times = np.asarray(track.frames) / 10.0
    expected = (times < 0.6 - 1e-9) | (times >= 1.2 - 1e-9)
    assert list(track.values) == list(expected) and not all(expected)


def test_a_contact_state_of_the_wrong_length_is_refused(scene):
    with pytest.raises(LogError, match="log contact has shape"):
        RunScene(scene.robot, scene.t, scene.q, scene.lam, scene.lam_d, scene.true_constraint,
                 contact=np.ones(len(scene.t) - 1))  # fmt: skip
