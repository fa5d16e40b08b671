"""CustomConstraint: user callables, finite differences flagged, outputs checked."""

import numpy as np
import pytest

from holoforce.constraints import CustomConstraint
from holoforce.exceptions import ConstraintDefinitionError, DimensionError, NonFiniteError


def _phi(q, t):
    return np.array([np.cos(q[0]) + np.cos(q[0] + q[1]) - 1 - 0.01 * np.sin(3 * t)])


def test_finite_differences_reproduce_the_paper_constraint(paper):
    c = CustomConstraint(paper, 1, _phi, partition=["joint2"], reference_q=[0.524, 0.913])
    assert c.uses_finite_differences
    q, dq, t = np.array([0.6, 0.8]), np.array([0.3, -0.7]), 0.4
    s1, s12 = np.sin(q[0]), np.sin(q[0] + q[1])
    np.testing.assert_allclose(c.jacobian(q, t), [[-s1 - s12, -s12]], atol=1e-9)
    np.testing.assert_allclose(c.time_derivative(q, t), [-0.03 * np.cos(3 * t)], atol=1e-9)
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    w = dq[0] + dq[1]
    drift = -c1 * dq[0] ** 2 - c12 * w**2 + 0.09 * np.sin(3 * t)
    np.testing.assert_allclose(c.drift(q, dq, t), [drift], atol=1e-6)
    a = 1 + 0.01 * np.sin(3 * t) - np.cos(0.6)
    np.testing.assert_allclose(c.psi([0.6], t), [np.arccos(a) - 0.6], atol=1e-12)


def test_exact_callables_and_time_invariance(paper):
    c = CustomConstraint(
        paper,
        1,
        lambda q, t: np.array([q[0] + 2 * q[1] - 1.0]),
        jacobian=lambda q, t: np.array([[1.0, 2.0]]),
        drift=lambda q, dq, t: np.zeros(1),
        jacobian_dot=lambda q, dq, t: np.zeros((1, 2)),
        time_invariant=True,
    )
    assert not c.uses_finite_differences
    np.testing.assert_array_equal(c.time_derivative(np.zeros(2), 3.0), [0.0])


def test_bad_callables(paper):
    with pytest.raises(ConstraintDefinitionError, match="callable"):
        CustomConstraint(paper, 1, "phi")
    with pytest.raises(DimensionError, match="phi"):
        CustomConstraint(paper, 1, lambda q, t: np.zeros(2))
    c = CustomConstraint(paper, 1, _phi, jacobian=lambda q, t: np.zeros((2, 2)))
    with pytest.raises(DimensionError, match="jacobian"):
        c.jacobian(np.zeros(2), 0.0)
    c = CustomConstraint(paper, 1, lambda q, t: np.array([np.nan if t > 1 else 0.0]))
    with pytest.raises(NonFiniteError):
        c.value(np.zeros(2), 2.0)
    with pytest.raises(ConstraintDefinitionError, match="AdditiveUncertainty"):
        c.perturbed(offset=0.1)


def _phi_forgets_return_late(q, t):
    if t < 0.5:
        return _phi(q, t)
    np.cos(q[0])  # no return: None


def test_a_callable_returning_none_is_named_not_reported_as_nan(paper):
    c = CustomConstraint(
        paper, 1, _phi_forgets_return_late, partition=["joint2"], reference_q=[0.524, 0.913]
    )
    q = np.array([0.6, 0.8])
    where = r"_phi_forgets_return_late\(\) at .*test_custom\.py:\d+"
    with pytest.raises(DimensionError, match=rf"phi.*{where} returned None") as info:
        c.value(q, 1.0)
    assert "NaN" not in str(info.value)
    with pytest.raises(DimensionError, match=rf"{where} returned None"):
        c.jacobian(q, 1.0)  # by finite differences of φ
    none = lambda q, t: None  # noqa: E731
    with pytest.raises(DimensionError, match=r"jacobian.*<lambda>\(\) at .*returned None"):
        CustomConstraint(paper, 1, _phi, jacobian=none).jacobian(q, 0.0)
