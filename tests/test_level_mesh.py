"""The view's mesh of an expression surface: marching cubes of h = 0 near the path."""

import numpy as np
import pytest

from holoforce.constraints import build_constraint
from holoforce.constraints.level_mesh import level_set_mesh
from holoforce.outputs.items import SurfaceItem
from holoforce.outputs.scene import RunScene
from holoforce.robot import Robot

ELLIPSE = {
    "kind": "expression",
    "frame": "ee",
    "partition": ["joint2"],
    "reference_q": [0.75, 1.62],
    "phi": ["sqrt(a*b) * (sqrt((p[0] - cx)**2/a**2 + (p[2] - cz)**2/b**2) - 1)"],
    "nominal": {"cx": 0.3, "cz": 0.2, "a": 1.5, "b": 1.2},
    "true": {"cx": 0.33, "cz": 0.18, "a": 1.53, "b": 1.17},
}


def test_the_mesh_lies_on_the_level_set_and_covers_the_path():
    c, r = np.array([0.1, -0.2, 0.3]), 0.4
    angles = np.linspace(0.0, 1.0, 20)
    path = c + r * np.column_stack([np.cos(angles), np.sin(angles), np.zeros(20)])
    mesh = level_set_mesh(lambda P: np.linalg.norm(P - c, axis=1) - r, path, resolution=30)
    assert mesh.kind == "mesh" and mesh.faces.shape[1] == 3
    assert mesh.faces.min() >= 0 and mesh.faces.max() < len(mesh.points)
    spacing = (np.ptp(path, axis=0).max() + 2 * 0.1) / 29  # the grid step (pad = 0.1 here)
    dist = np.abs(np.linalg.norm(mesh.points - c, axis=1) - r)
    assert dist.max() < 0.1 * spacing  # linear interpolation on a smooth sphere
    nearest = np.min(np.linalg.norm(path[:, None] - mesh.points[None], axis=2), axis=1)
    assert nearest.max() < spacing  # every path point is at the mesh


def test_one_signed_h_gives_no_mesh():
    assert level_set_mesh(lambda P: np.ones(len(P)), np.zeros((2, 3))) is None


def test_a_run_of_an_expression_constraint_draws_meshes_in_the_legend_colours():
    robot = Robot.load("paper_two_link")
    uc = build_constraint(ELLIPSE, robot)
    t = np.linspace(0.0, 2.0, 41)
    q = np.array([uc.true.on_manifold([0.75 + 0.3 * np.sin(tk)], tk) for tk in t])
    scene = RunScene(robot, t, q, 5.0 + np.sin(t), 5.5 + np.sin(t), uc.true, uc.nominal)
    state = scene.state(0.5)
    for surface, (cx, cz, a, b) in (
        (state.true_surface, (0.33, 0.18, 1.53, 1.17)),
        (state.nominal_surface, (0.3, 0.2, 1.5, 1.2)),
    ):
        assert surface.kind == "mesh"
        v = surface.points
        rho = np.sqrt(((v[:, 0] - cx) / a) ** 2 + ((v[:, 2] - cz) / b) ** 2)
        assert np.abs(rho - 1.0).max() < 1e-3
    item = SurfaceItem("s", "mesh", 0xFF0000, np.zeros(3), 1.0, 0.4, v, surface.faces)
    np.testing.assert_array_equal(item.extent(surface), v)


def test_a_mesh_item_needs_triangles():
    from holoforce.exceptions import LogError

    with pytest.raises(LogError, match="at least one triangle"):
        SurfaceItem("s", "mesh", 0, np.zeros(3), 1.0, points=np.zeros((3, 3)))
