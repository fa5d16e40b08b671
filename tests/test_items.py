"""The view's items and painters (holoforce.outputs.items): batched quaternions, cached frames."""

import subprocess
import sys

import meshcat
import numpy as np
import pinocchio as pin
import pytest
from meshcat.animation import Animation, js_quaternion

from holoforce.constraints.geometry import SurfaceGeometry
from holoforce.outputs.items import (
    FramePainter,
    KeyframeQuaternions,
    SurfaceItem,
    frame_for_normal,
    homogeneous,
    rotation_quaternions,
)
from holoforce.outputs.recording import SceneRecorder


def _rotations(rng, count: int) -> np.ndarray:
    """Random rotations, with the identity, half-turns about each axis and near-half-turns
    (where w is about 0 and its sign is decided)."""
    turns = [pin.exp3(np.pi * axis) for axis in np.eye(3)]
    near = [pin.exp3((np.pi - 1e-9) * v / np.linalg.norm(v)) for v in rng.normal(size=(5, 3))]
    rand = [pin.exp3(v) for v in rng.uniform(-np.pi, np.pi, size=(count, 3))]
    return np.array([np.eye(3), *turns, *near, *rand])


def test_the_batched_quaternions_are_meshcats_to_the_last_bit():
    rotations = _rotations(np.random.default_rng(3), 300)
    batched = rotation_quaternions(rotations)
    one_by_one = np.array([js_quaternion(homogeneous(R)) for R in rotations])
    np.testing.assert_array_equal(batched, one_by_one)  # exact: the same K and LAPACK call
    assert (batched[:, 3] >= 0).all()
    np.testing.assert_allclose(np.linalg.norm(batched, axis=1), 1.0, atol=1e-15)


def _animation(rng, quaternions: KeyframeQuaternions | None) -> dict:
    """An animation of random poses (some with a scale) of three nodes over five frames."""
    vis = meshcat.Visualizer(window=SceneRecorder())
    anim = Animation(default_framerate=10)
    for frame in range(5):
        with anim.at_frame(vis, frame) as keys:
            painter = FramePainter(keys, quaternions)
            for k, path in enumerate(("a", "b/c", "d")):
                R = pin.exp3(rng.uniform(-3, 3, size=3))
                scale = rng.uniform(0.5, 2.0, size=3) if k == 1 else None
                painter.set_pose(path, homogeneous(R, rng.normal(size=3)), scale)
            painter.set_visible("d", frame % 2 == 0)
    if quaternions is not None:
        quaternions.fill()
    return anim.lower()


def test_deferred_quaternions_give_the_animation_of_meshcats_set_transform():
    deferred = _animation(np.random.default_rng(7), KeyframeQuaternions())
    direct = _animation(np.random.default_rng(7), None)
    assert deferred == direct  # tracks, their order, keys and values
    tracks = {t["name"] for clip in deferred for t in clip["clip"]["tracks"]}
    assert tracks == {".position", ".quaternion", ".scale", ".visible"}


def test_a_plane_keeps_its_frame_only_while_its_normal_stays():
    item = SurfaceItem("s", "plane", 0xFFFFFF, anchor=np.zeros(3), half_size=0.2)
    first, second = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.6, 0.8])
    for normal in (first, first, second, first):
        T, _ = item.placement(SurfaceGeometry(kind="plane", point=np.zeros(3), normal=normal))
        np.testing.assert_array_equal(T[:3, :3], frame_for_normal(normal))


def test_the_robot_viewer_imports_without_trimesh_and_leaves_it_importable():
    pytest.importorskip("trimesh")
    code = (
        "import sys\n"
        "from holoforce.outputs.items import meshcat_visualizer\n"
        "cls = meshcat_visualizer()\n"
        "assert cls.__name__ == 'MeshcatVisualizer', cls\n"
        "assert 'trimesh' not in sys.modules, 'trimesh imported'\n"
        "import trimesh\n"
        "assert trimesh.__name__ == 'trimesh'\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
