"""PointConstraint: φ = p − c(t) (m = 3), validation and parameter deltas."""

import numpy as np
import pytest
from poses import PANDA_READY as Q0

from holoforce.constraints import PointConstraint
from holoforce.exceptions import ConstraintDefinitionError
from holoforce.robot import Robot
from holoforce.signals import Sinusoid


def test_value_jacobian_and_psi(panda):
    motion = Sinusoid(0.0, [0.01, 0.02, 0.03], [1.0, 2.0, 3.0])
    p0 = panda.frame_position(Q0, "panda_hand")
    c = PointConstraint(panda, "panda_hand", p0 - motion.value(0.0), motion=motion, reference_q=Q0)
    assert c.m == 3
    q, t = Q0 + 0.1, 0.5
    np.testing.assert_allclose(
        c.value(q, t),
        panda.frame_position(q, "panda_hand") - p0 + motion.value(0) - motion.value(t),
        atol=1e-14,
    )
    np.testing.assert_allclose(c.jacobian(q, t), panda.frame_jacobian(q, "panda_hand")[:3])
    np.testing.assert_allclose(c.target(t), p0 - motion.value(0.0) + motion.value(t))
    part = c.partition
    assert len(part.q2) == 3
    q2 = c.psi(Q0[part.q1] + 0.01, 0.1)
    np.testing.assert_allclose(
        panda.frame_position(part.join(Q0[part.q1] + 0.01, q2), "panda_hand"),
        c.target(0.1),
        atol=1e-12,
    )
    s = c.surface(0.1)
    assert s.kind == "point"
    np.testing.assert_allclose(s.point, c.target(0.1))


def test_validation_and_perturbed(panda):
    with pytest.raises(ConstraintDefinitionError, match="m must satisfy"):
        PointConstraint(Robot.load("paper_two_link"), "ee", [1, 0, 0])
    c = PointConstraint(panda, "panda_hand", [0.3, 0.0, 0.5])
    true = c.perturbed(offset=[0.0, 0.01, 0.0])
    np.testing.assert_allclose(true.value(Q0, 0.0) - c.value(Q0, 0.0), [0, -0.01, 0], atol=1e-15)
    with pytest.raises(ConstraintDefinitionError, match="tilt"):
        c.perturbed(tilt=0.1)
