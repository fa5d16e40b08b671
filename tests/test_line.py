"""LineConstraint: φ = Nᵀ(p − c − c_m(t)) (m = 2), normals, validation and parameter deltas."""

import numpy as np
import pytest
from poses import PANDA_READY as Q0

from holoforce.constraints import LineConstraint
from holoforce.constraints.geometry import rotation_about
from holoforce.exceptions import ConstraintDefinitionError, UnknownFrameError
from holoforce.robot import Robot
from holoforce.signals import Sinusoid


def test_phi_is_the_distance_to_the_line(panda):
    motion = Sinusoid(0.0, [0.01, 0.02, 0.0], 1.0)
    c = LineConstraint(panda, "panda_hand", [0.3, 0.0, 0.5], [1.0, 1.0, 0.0], motion=motion)
    u = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, t = Q0 + rng.uniform(-0.4, 0.4, 7), float(rng.uniform(0, 4))
        p = panda.frame_position(q, "panda_hand")
        d = p - (np.array([0.3, 0.0, 0.5]) + motion.value(t))
        distance = np.linalg.norm(d - (d @ u) * u)
        phi = c.value(q, t)
        assert phi.shape == (2,)
        assert np.linalg.norm(phi) == pytest.approx(distance, abs=1e-14)
        np.testing.assert_allclose(c.line_point(t), np.array([0.3, 0.0, 0.5]) + motion.value(t))
    N = c.normals
    np.testing.assert_allclose(
        np.column_stack([N, c.direction]).T @ np.column_stack([N, c.direction]),
        np.eye(3),
        atol=1e-15,
    )


def test_given_normals_and_validation(panda):
    N = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    c = LineConstraint(panda, "panda_hand", [0, 0, 0], [0, 0, 1], normals=N)
    np.testing.assert_allclose(c.normals, N)
    with pytest.raises(ConstraintDefinitionError, match="orthonormal"):
        LineConstraint(panda, "panda_hand", [0, 0, 0], [0, 0, 1], normals=[[1, 0], [0, 1], [0, 1]])
    with pytest.raises(ConstraintDefinitionError, match="singular direction"):
        LineConstraint(panda, "panda_hand", [0, 0, 0], [0, 0, 0])
    with pytest.raises(UnknownFrameError):
        LineConstraint(panda, "hand", [0, 0, 0], [0, 0, 1])
    with pytest.raises(ConstraintDefinitionError, match="m must satisfy"):
        LineConstraint(Robot.load("paper_two_link"), "ee", [1, 0, 0], [0, 0, 1])


def test_surface_and_perturbed(panda):
    p = panda.frame_position(Q0, "panda_hand")
    c = LineConstraint(panda, "panda_hand", p, [0, 1, 0], reference_q=Q0)
    s = c.surface(0.0)
    assert s.kind == "line" and s.normal is None
    np.testing.assert_allclose(s.point, p, atol=1e-12)
    np.testing.assert_allclose(s.direction, [0, 1, 0])
    shifted = c.perturbed(offset=[0.0, 0.0, 0.005])
    np.testing.assert_allclose(np.linalg.norm(shifted.value(Q0, 0.0)), 0.005, atol=1e-12)
    tilted = c.perturbed(tilt=np.radians(1.0), axis=[1, 0, 0])
    assert np.degrees(np.arccos(tilted.direction @ c.direction)) == pytest.approx(1.0)
    # the normals turn with the line, so λ keeps its meaning
    R = rotation_about(np.array([1.0, 0.0, 0.0]), np.radians(1.0))
    np.testing.assert_allclose(tilted.normals, R @ c.normals, atol=1e-15)
    assert np.linalg.norm(tilted.value(Q0, 0.0)) < 1e-12  # pivot: the reference contact
    with pytest.raises(ConstraintDefinitionError, match="radius"):
        c.perturbed(radius=0.1)
