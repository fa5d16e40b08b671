"""Geometric helpers of the ready-made constraints: checked vectors, bases, rotations, skew."""

import numpy as np
import pytest

from holoforce.constraints.geometry import (
    SurfaceGeometry,
    finite_scalar,
    finite_vector,
    orthonormal_complement,
    point_transform,
    rotation_about,
    skew,
    tilt_axis,
    unit_vector,
)
from holoforce.exceptions import ConstraintDefinitionError


def test_unit_vector_normalises_and_refuses_zero():
    np.testing.assert_allclose(unit_vector([0, 3, 4], "normal"), [0, 0.6, 0.8])
    with pytest.raises(ConstraintDefinitionError, match="singular normal"):
        unit_vector([0, 0, 1e-12], "normal")


@pytest.mark.parametrize("bad", [[1, 2], "abc", [1, np.nan, 0], [[1, 2, 3]]])
def test_finite_vector_refuses_bad_input(bad):
    with pytest.raises(ConstraintDefinitionError, match="point"):
        finite_vector(bad, 3, "point")


def test_finite_scalar():
    assert finite_scalar(2, "r") == 2.0
    for bad in (True, "x", np.inf, None):
        with pytest.raises(ConstraintDefinitionError, match="r"):
            finite_scalar(bad, "r")


@pytest.mark.parametrize("u", [[0, 0, 1], [1, 0, 0], [0.3, -0.2, 0.9], [1, 1, 1]])
def test_orthonormal_complement_is_a_right_handed_basis(u):
    u = np.asarray(u, float) / np.linalg.norm(u)
    N = orthonormal_complement(u)
    B = np.column_stack([N, u])
    np.testing.assert_allclose(B.T @ B, np.eye(3), atol=1e-15)
    assert np.linalg.det(B) == pytest.approx(1.0)


def test_rotation_and_skew():
    rng = np.random.default_rng(0)
    r, x = rng.normal(size=3), rng.normal(size=3)
    np.testing.assert_allclose(skew(r) @ x, np.cross(r, x), atol=1e-15)
    axis = np.array([0.0, 1.0, 0.0])
    R = rotation_about(axis, np.pi / 2)
    np.testing.assert_allclose(R @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)


def test_point_transform_maps_a_twist_to_the_point_velocity():
    rng = np.random.default_rng(1)
    r, v, w = rng.normal(size=(3, 3))
    np.testing.assert_allclose(point_transform(r) @ np.hstack([v, w]), v + np.cross(w, r))


def test_tilt_axis():
    n = np.array([0.0, 0.0, 1.0])
    k = tilt_axis(n, None)
    assert abs(k @ n) < 1e-15 and np.linalg.norm(k) == pytest.approx(1.0)
    with pytest.raises(ConstraintDefinitionError, match="parallel"):
        tilt_axis(n, [0, 0, 2])


def test_surface_geometry_is_frozen():
    s = SurfaceGeometry("sphere", np.zeros(3), radius=0.2)
    assert s.normal is None and s.direction is None
    with pytest.raises(AttributeError):
        s.radius = 1.0  # type: ignore[misc]
