"""JointLinearConstraint: C q = d₀ + d(t), exact one-step ψ, validation and deltas."""

import numpy as np
import pytest

from holoforce.constraints import JointLinearConstraint
from holoforce.exceptions import ConstraintDefinitionError
from holoforce.signals import Sinusoid


def test_coupled_joints_and_a_moving_joint(panda):
    C = np.zeros((2, 7))
    C[0, 1], C[0, 3] = 1.0, -1.0  # q1 − q3 = 0.2
    C[1, 5] = 1.0  # q5 = 1.5 + 0.1 sin 2t
    c = JointLinearConstraint(
        panda, C, [0.2, 1.5], motion=Sinusoid(0.0, [0.0, 0.1], 2.0), partition=[3, 5]
    )
    q1 = np.array([0.1, -0.5, 0.3, 0.0, 0.2])
    q2 = c.psi(q1, 0.4)
    np.testing.assert_allclose(q2, [-0.5 - 0.2, 1.5 + 0.1 * np.sin(0.8)], atol=1e-15)
    assert c.last_psi_evaluations == 1  # linear: one Newton step is exact
    q = c.partition.join(q1, q2)
    np.testing.assert_allclose(c.value(q, 0.4), 0.0, atol=1e-15)
    np.testing.assert_allclose(c.time_derivative(q, 0.4), [0.0, -0.2 * np.cos(0.8)])
    np.testing.assert_allclose(c.drift(q, np.ones(7), 0.4), [0.0, 0.4 * np.sin(0.8)])
    np.testing.assert_allclose(c.jacobian_dot(q, np.ones(7), 0.4), 0.0)
    J, v = c.velocity_map(q1, 0.4)
    np.testing.assert_allclose(J[3], [0, 1, 0, 0, 0])  # q3 = q1 − 0.2
    np.testing.assert_allclose(v[5], 0.2 * np.cos(0.8))
    assert c.surface(0.0) is None and c.frame is None
    true = c.perturbed(offset=[0.01, 0.0])
    np.testing.assert_allclose(true.value(q, 0.4), [-0.01, 0.0], atol=1e-15)


def test_validation(panda):
    with pytest.raises(ConstraintDefinitionError, match="full row rank"):
        JointLinearConstraint(panda, np.ones((2, 7)))
    with pytest.raises(ConstraintDefinitionError, match="n = 7"):
        JointLinearConstraint(panda, np.ones((1, 6)))
    with pytest.raises(ConstraintDefinitionError, match="value"):
        JointLinearConstraint(panda, np.ones(7), [1.0, 2.0])
    c = JointLinearConstraint(panda, np.ones(7))
    assert c.m == 1
    with pytest.raises(ValueError):
        c.matrix[0, 0] = 3.0  # shared with every ConstraintValues: read-only
