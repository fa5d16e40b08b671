"""PlaneConstraint: φ = nᵀp − (c + d(t)), geometry, validation and parameter deltas."""

import numpy as np
import pytest
from poses import PANDA_READY as Q0

from holoforce.constraints import PlaneConstraint
from holoforce.exceptions import ConstraintDefinitionError, UnknownFrameError
from holoforce.robot import Configuration, Robot
from holoforce.signals import Sinusoid


def test_value_and_jacobian_in_closed_form(panda):
    n = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])
    motion = Sinusoid(0.0, 0.02, 0.5, 0.1)
    c = PlaneConstraint(panda, "panda_hand", [0.3, -0.2, 1.0], 0.4, motion=motion)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, t = Q0 + rng.uniform(-0.5, 0.5, 7), float(rng.uniform(0, 5))
        p = panda.frame_position(q, "panda_hand")
        J = panda.frame_jacobian(q, "panda_hand")
        np.testing.assert_allclose(c.value(q, t), [n @ p - 0.4 - motion.value(t)[0]], atol=1e-14)
        np.testing.assert_allclose(c.jacobian(q, t), [n @ J[:3]], atol=1e-14)
        np.testing.assert_allclose(c.time_derivative(q, t), -motion.first(t), atol=1e-14)
        assert c.plane_offset(t) == pytest.approx(0.4 + motion.value(t)[0])


def test_a_local_point_equals_the_frame_at_that_point(panda):
    """panda_hand_tcp is panda_hand moved 0.1034 m along its z: both must give the same φ."""
    kw = {"normal": [0.2, 0.1, 1.0], "offset": 0.3, "motion": Sinusoid(0, 0.01, 2.0)}
    tcp = PlaneConstraint(panda, "panda_hand_tcp", **kw)
    hand = PlaneConstraint(panda, "panda_hand", local_point=[0, 0, 0.1034], **kw)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, dq, t = Q0 + rng.uniform(-0.5, 0.5, 7), rng.uniform(-1, 1, 7), 0.3
        a = tcp.evaluate(Configuration(panda, q, dq), t)
        b = hand.evaluate(Configuration(panda, q, dq), t)
        for x, y in zip(
            (a.phi, a.A, a.phi_t, a.A_dot, a.drift),
            (b.phi, b.A, b.phi_t, b.A_dot, b.drift),
            strict=True,
        ):
            np.testing.assert_allclose(x, y, atol=1e-12)
        np.testing.assert_allclose(hand.contact_point(q), panda.frame_position(q, "panda_hand_tcp"))


def test_point_or_offset(panda):
    a = PlaneConstraint(panda, "panda_hand", [0, 0, 2], point=[1.0, 2.0, 0.5])
    assert a.offset == pytest.approx(0.5) and np.allclose(a.normal, [0, 0, 1])
    with pytest.raises(ConstraintDefinitionError, match="not both"):
        PlaneConstraint(panda, "panda_hand", [0, 0, 1], 0.5, point=[0, 0, 0])


def test_validation(panda):
    with pytest.raises(ConstraintDefinitionError, match="singular normal"):
        PlaneConstraint(panda, "panda_hand", [0, 0, 0], 0.5)
    with pytest.raises(ConstraintDefinitionError, match="normal"):
        PlaneConstraint(panda, "panda_hand", [0, 1], 0.5)
    with pytest.raises(UnknownFrameError, match="panda_hand"):
        PlaneConstraint(panda, "no_such_frame", [0, 0, 1], 0.5)
    with pytest.raises(ConstraintDefinitionError, match="motion"):
        PlaneConstraint(panda, "panda_hand", [0, 0, 1], 0.5, motion=Sinusoid(0, [1.0, 2.0], 1.0))
    with pytest.raises(ConstraintDefinitionError, match="offset"):
        PlaneConstraint(panda, "panda_hand", [0, 0, 1], float("nan"))


def test_surface_is_the_plane_at_t_near_the_contact(panda):
    motion = Sinusoid(0.0, 0.05, 1.0)
    c = PlaneConstraint(panda, "panda_hand", [0, 0, 1], 0.5, motion=motion, reference_q=Q0)
    s = c.surface(1.0)
    assert s.kind == "plane" and s.direction is None and s.radius is None
    np.testing.assert_allclose(s.normal, [0, 0, 1])
    assert s.point[2] == pytest.approx(0.5 + 0.05 * np.sin(1.0))
    np.testing.assert_allclose(s.point[:2], panda.frame_position(Q0, "panda_hand")[:2])
    assert c.frame == "panda_hand"


def test_perturbed_offset_tilt_motion_and_robot(panda):
    q_ref = Q0
    p_ref = panda.frame_position(q_ref, "panda_hand")
    c = PlaneConstraint(panda, "panda_hand", [0, 0, 1], point=p_ref, reference_q=q_ref)
    shifted = c.perturbed(offset=0.01)
    rng = np.random.default_rng(2)
    q = Q0 + rng.uniform(-0.3, 0.3, 7)
    assert shifted.value(q, 0.0)[0] == pytest.approx(c.value(q, 0.0)[0] - 0.01, abs=1e-14)
    assert shifted.partition == c.partition and shifted.name.endswith("(true)")
    tilted = c.perturbed(tilt=np.radians(2.0), axis=[0, 1, 0])
    assert np.degrees(np.arccos(tilted.normal @ c.normal)) == pytest.approx(2.0)
    assert abs(tilted.value(q_ref, 0.0)[0]) < 1e-12  # default pivot: the reference contact
    pivoted = c.perturbed(tilt=0.1, axis=[1, 0, 0], pivot=[0.0, 0.0, 0.0])
    assert pivoted.offset == pytest.approx(0.0, abs=1e-15)
    moving = c.perturbed(motion=Sinusoid(0, 0.01, 3.0))
    assert moving.value(q, np.pi / 6)[0] == pytest.approx(c.value(q, 0.0)[0] - 0.01)
    twice = moving.perturbed(motion=Sinusoid(0, 0.01, 3.0))
    assert twice.value(q, np.pi / 6)[0] == pytest.approx(c.value(q, 0.0)[0] - 0.02)
    other = Robot.from_example("panda")
    assert c.perturbed(robot=other).robot is other
    with pytest.raises(ConstraintDefinitionError, match="radius"):
        c.perturbed(radius=0.1)
    with pytest.raises(ConstraintDefinitionError, match="parallel"):
        c.perturbed(tilt=0.1, axis=[0, 0, 1])
