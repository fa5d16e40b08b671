"""SphereConstraint: φ = ‖p − c(t)‖ − r (a signed distance), validation and parameter deltas."""

import numpy as np
import pytest
from poses import PANDA_READY as Q0

from holoforce.constraints import SphereConstraint
from holoforce.exceptions import ConstraintDefinitionError, ConstraintError
from holoforce.signals import Sinusoid


def test_value_is_the_signed_distance_and_A_has_a_unit_gradient(panda):
    motion = Sinusoid(0.0, [0.02, 0.0, 0.01], 2.0)
    c = SphereConstraint(panda, "panda_hand", [0.3, 0.1, 0.2], 0.25, motion=motion)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, t = Q0 + rng.uniform(-0.4, 0.4, 7), float(rng.uniform(0, 4))
        p = panda.frame_position(q, "panda_hand")
        e = p - (np.array([0.3, 0.1, 0.2]) + motion.value(t))
        np.testing.assert_allclose(c.value(q, t), [np.linalg.norm(e) - 0.25], atol=1e-14)
        J = panda.frame_jacobian(q, "panda_hand")[:3]
        np.testing.assert_allclose(c.jacobian(q, t), [e / np.linalg.norm(e) @ J], atol=1e-14)
        np.testing.assert_allclose(
            c.time_derivative(q, t), [-(e / np.linalg.norm(e)) @ motion.first(t)], atol=1e-14
        )


def test_validation(panda):
    for r in (0.0, -0.1):
        with pytest.raises(ConstraintDefinitionError, match="radius"):
            SphereConstraint(panda, "panda_hand", [0, 0, 0], r)
    p = panda.frame_position(Q0, "panda_hand")
    c = SphereConstraint(panda, "panda_hand", p, 0.1)
    with pytest.raises(ConstraintError, match="centre"):
        c.value(Q0, 0.0)


def test_surface_and_perturbed(panda):
    c = SphereConstraint(panda, "panda_hand", [0.3, 0.0, 0.2], 0.25, motion=Sinusoid(0, 0.1, 1.0))
    s = c.surface(np.pi / 2)
    assert s.kind == "sphere" and s.radius == 0.25
    np.testing.assert_allclose(s.point, [0.4, 0.1, 0.3])
    true = c.perturbed(offset=[0.005, 0.0, -0.005], radius=0.005)
    np.testing.assert_allclose(true.center, [0.305, 0.0, 0.195])
    assert true.radius == pytest.approx(0.255)
    np.testing.assert_allclose(true.sphere_center(np.pi / 2), [0.405, 0.1, 0.295])
    with pytest.raises(ConstraintDefinitionError, match="tilt does not apply"):
        c.perturbed(tilt=0.1)
    with pytest.raises(ConstraintDefinitionError, match="radius"):
        c.perturbed(radius=-0.3)
