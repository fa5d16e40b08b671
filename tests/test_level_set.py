"""Points of φ = 0 sampled near a run, for a constraint that describes no surface."""


import numpy as np
import pytest
from ellipse_example import ellipse_table

from holoforce.constraints import CustomConstraint, build_constraint
from holoforce.constraints.level_set import sampled_surface
from holoforce.robot import Robot


@pytest.fixture(scope="module")
def ellipse(paper):
    table = ellipse_table(center=[0.3, 0.2], semi_axes=[1.5, 1.2], reference_q=[0.75, 1.62])
    return build_constraint(table, paper).nominal


def _path(c, q1s):
    return np.array([c.on_manifold([q1], 0.0) for q1 in q1s])


def test_a_planar_arm_gives_an_ordered_curve_on_the_ellipse_beyond_the_path(ellipse):
    path = _path(ellipse, np.linspace(0.5, 1.0, 30))
    saved = ellipse._q2_last.copy()
    surface = sampled_surface(ellipse, path, 0.0, ellipse.contact_point, samples=60)
    np.testing.assert_array_equal(ellipse._q2_last, saved)  # warm start restored
    assert surface.kind == "curve" and len(surface.points) == 60
    x, z = surface.points[:, 0], surface.points[:, 2]
    np.testing.assert_allclose(((x - 0.3) / 1.5) ** 2 + ((z - 0.2) / 1.2) ** 2, 1.0, atol=1e-9)
    tips = np.array([ellipse.contact_point(q) for q in path])
    assert x.min() < tips[:, 0].min() - 0.05 and x.max() > tips[:, 0].max() + 0.05
    steps = np.linalg.norm(np.diff(surface.points, axis=0), axis=1)
    assert steps.max() < 3 * np.median(steps)  # in order along one branch, no jump


def test_out_of_reach_samples_are_left_out(paper):
    # a circle of radius 1.9 about the base: reachable only while 2 cos(q2/2) = 1.9
    c = CustomConstraint(
        paper, 1, lambda q, t: np.array([np.linalg.norm(paper.frame_position(q, "ee")) - 1.9]),
        time_invariant=True, frame="ee", partition=["joint2"], reference_q=[0.5, 0.63],
    )  # fmt: skip
    path = _path(c, np.linspace(0.2, 0.6, 10))
    surface = sampled_surface(c, path, 0.0, c.contact_point, samples=40)
    r = np.linalg.norm(surface.points, axis=1)
    np.testing.assert_allclose(r, 1.9, atol=1e-9)


def test_a_redundant_arm_gives_a_cloud_on_the_surface():
    panda = Robot.load("panda")
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    z0 = panda.frame_position(q0, "panda_hand_tcp")[2]
    c = CustomConstraint(
        panda, 1, lambda q, t: np.array([panda.frame_position(q, "panda_hand_tcp")[2] - z0]),
        time_invariant=True, frame="panda_hand_tcp", partition=["panda_joint4"], reference_q=q0,
    )  # fmt: skip
    part = c.partition
    path = np.array([c.on_manifold(q0[part.q1] + 0.05 * k, 0.0) for k in range(5)])
    surface = sampled_surface(c, path, 0.0, c.contact_point, samples=20)
    assert surface.kind == "cloud" and len(surface.points) >= 10
    np.testing.assert_allclose(surface.points[:, 2], z0, atol=1e-9)


def test_nothing_to_draw_without_a_contact(ellipse):
    path = _path(ellipse, [0.6, 0.7])
    assert sampled_surface(ellipse, path, 0.0, lambda q: None) is None
