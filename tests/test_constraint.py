"""The Constraint base class: what a subclass gets from four small methods.

A minimal subclass (a circle in joint space, written with value/jacobian/time_derivative/drift
only) must get the default Ȧ, the partition, ψ, the velocity map and the constrained state;
bad input raises specific exceptions.
"""

import numpy as np
import pytest

from holoforce.constraints import Constraint, CustomConstraint, Partition, PlaneConstraint
from holoforce.exceptions import (
    ConstraintDefinitionError,
    DimensionError,
    NonFiniteError,
    ProjectionError,
    SingularPartitionError,
)


class JointCircle(Constraint):
    """φ = (q0² + q1²)/2 − ρ(t)²/2 with ρ(t) = ρ0 + a sin t, in the first two joints."""

    def __init__(self, robot, rho0=0.8, a=0.1, **kwargs):
        super().__init__(robot, 1, **kwargs)
        self.rho0, self.a = rho0, a

    def _rho(self, t):
        return self.rho0 + self.a * np.sin(t), self.a * np.cos(t), -self.a * np.sin(t)

    def value(self, q, t):
        r, _, _ = self._rho(t)
        return np.array([0.5 * (q[0] ** 2 + q[1] ** 2) - 0.5 * r**2])

    def jacobian(self, q, t):
        A = np.zeros((1, self.n))
        A[0, :2] = q[:2]
        return A

    def time_derivative(self, q, t):
        r, dr, _ = self._rho(t)
        return np.array([-r * dr])

    def drift(self, q, dq, t):
        r, dr, ddr = self._rho(t)
        return np.array([dq[0] ** 2 + dq[1] ** 2 - dr**2 - r * ddr])


@pytest.fixture
def circle(panda):
    q_ref = np.zeros(7)
    q_ref[:2] = [0.6, 0.5]
    return JointCircle(panda, reference_q=q_ref, partition=["panda_joint2"])


def test_default_jacobian_dot_is_the_derivative_of_A_along_the_motion(circle):
    rng = np.random.default_rng(0)
    q, dq = rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7)
    A_dot = circle.jacobian_dot(q, dq, 0.3)
    expected = np.zeros((1, 7))
    expected[0, :2] = dq[:2]  # A = [q0 q1 0 ...] so Ȧ = [q̇0 q̇1 0 ...]
    np.testing.assert_allclose(A_dot, expected, atol=1e-9)


def test_partition_by_name_index_and_automatic(panda, circle):
    assert circle.partition.q2.tolist() == [1]
    by_index = JointCircle(panda, partition=[0], reference_q=circle.reference_q)
    assert by_index.partition.q2.tolist() == [0]
    auto = JointCircle(panda, reference_q=circle.reference_q)
    assert auto.partition.q2.tolist() == [0]  # |q0| = 0.6 > |q1| = 0.5 at the reference
    assert auto.partition.q1.tolist() == [1, 2, 3, 4, 5, 6]


def test_psi_solves_the_constraint_and_matches_the_closed_form(circle):
    q1 = np.array([0.3, 0.1, 0.2, -0.4, 0.5, 0.6])
    t = 0.7
    rho = 0.8 + 0.1 * np.sin(t)
    q2 = circle.psi(q1, t)
    np.testing.assert_allclose(q2, [np.sqrt(rho**2 - 0.3**2)], atol=1e-12)
    q = circle.on_manifold(q1, t)
    assert abs(circle.value(q, t)[0]) <= 1e-12
    J, v = circle.velocity_map(q1, t)
    # ψ = √(ρ² − q0²): ∂ψ/∂q0 = −q0/ψ, ∂ψ/∂t = ρ ρ̇ / ψ
    np.testing.assert_allclose(J[1, 0], -0.3 / q2[0], atol=1e-12)
    np.testing.assert_allclose(J[1, 1:], 0.0, atol=1e-15)
    np.testing.assert_allclose(J[[0, 2, 3, 4, 5, 6]], np.eye(6), atol=0)
    np.testing.assert_allclose(v[1], rho * 0.1 * np.cos(t) / q2[0], atol=1e-12)


def test_warm_start_follows_the_tangent(circle):
    """Along a smooth sequence of calls the tangent predictor leaves ≤ 2 φ evaluations."""
    q1 = np.array([0.3, 0.1, 0.2, -0.4, 0.5, 0.6])
    circle.psi(q1, 0.0)
    counts = []
    for k in range(1, 50):
        q1 = q1 + 1e-3
        circle.psi(q1, k * 1e-3)
        counts.append(circle.last_psi_evaluations)
    assert max(counts) <= 2
    circle.reset_warm_start()
    circle.psi(q1 + 0.2, 0.0)
    assert circle.last_psi_evaluations > 2  # a cold start needs more


def test_certified_newton_step_keeps_the_residual_below_tolerance(panda):
    """A plane's Newton may stop without re-evaluating φ: the result still satisfies φ = 0."""
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    p = panda.frame_position(q0, "panda_hand")
    c = PlaneConstraint(panda, "panda_hand", [0, 0, 1], p[2], reference_q=q0)
    assert c.curvature_bound is not None and c.curvature_bound > 0
    part = c.partition
    q1 = q0[part.q1]
    c.psi(q1, 0.0)
    for _ in range(1, 20):
        q1 = q1 + 2e-4
        q2 = c.psi(q1, 0.0)
        assert abs(c.value(part.join(q1, q2), 0.0)[0]) <= c.newton_tol
        assert c.last_psi_evaluations == 1


def test_psi_out_of_reach_raises_projection_error(panda, circle):
    q1 = np.array([1.5, 0.0, 0.0, 0.0, 0.0, 0.0])  # q0² > ρ²: no q1 works
    with pytest.raises(ProjectionError, match="within reach"):
        circle.psi(q1, 0.0)
    p = panda.frame_position(np.zeros(7), "panda_hand")
    far = PlaneConstraint(panda, "panda_hand", [0, 0, 1], p[2] + 5.0)
    with pytest.raises(ProjectionError):
        far.psi(np.zeros(6), 0.0)


def test_project_moves_onto_the_constraint(circle):
    q = np.zeros(7)
    q[:2] = [0.5, 0.9]
    p = circle.project(q, 0.0)
    assert abs(circle.value(p, 0.0)[0]) <= 1e-12
    np.testing.assert_allclose(np.delete(p, 1), np.delete(q, 1))
    both = circle.project(q, 0.0, joints=[0, 1])  # least-norm: along the gradient
    assert abs(circle.value(both, 0.0)[0]) <= 1e-12
    np.testing.assert_allclose(both[1] / both[0], 0.9 / 0.5, rtol=1e-6)


def test_singular_partition_is_reported(panda):
    q_ref = np.zeros(7)
    q_ref[:2] = [0.8, 0.0]  # ∂φ/∂q1 = q1 = 0 here
    c = JointCircle(panda, reference_q=q_ref, partition=["panda_joint2"])
    with pytest.raises(SingularPartitionError, match=r"condition number inf.*panda_joint1"):
        c.state(q_ref, None, 0.0)
    with pytest.raises(SingularPartitionError, match="singular"):
        c.psi(np.array([0.5, 0, 0, 0, 0, 0]), 0.0, q2_guess=[0.0])


def test_bad_inputs_raise_specific_errors(panda, circle):
    q = np.full(7, 0.3)
    q_nan = q.copy()
    q_nan[2] = np.nan
    with pytest.raises(NonFiniteError, match="q"):
        circle.state(q_nan, None, 0.0)
    with pytest.raises(NonFiniteError):
        circle.state(q, np.full(7, np.inf), 0.0)
    with pytest.raises(NonFiniteError):
        circle.state(q, None, np.nan)
    with pytest.raises(NonFiniteError):
        circle.psi(np.full(6, np.nan), 0.0)
    with pytest.raises(DimensionError):
        circle.state(np.zeros(6), None, 0.0)
    with pytest.raises(DimensionError):
        circle.psi(np.zeros(7), 0.0)
    with pytest.raises(DimensionError, match="m=1"):
        circle.check_lambda([1.0, 2.0])
    np.testing.assert_array_equal(circle.check_lambda(3.0), [3.0])
    with pytest.raises(NonFiniteError):
        circle.check_lambda([np.nan])


def test_bad_definitions_raise_constraint_definition_error(panda):
    for m in (0, 7):
        with pytest.raises(ConstraintDefinitionError, match="m must satisfy"):
            CustomConstraint(panda, m, lambda q, t, m=m: np.zeros(m))
    with pytest.raises(ConstraintDefinitionError, match="Robot"):
        JointCircle("panda")
    c = JointCircle(panda, partition=["no_such_joint"])
    with pytest.raises(ConstraintDefinitionError, match=r"no_such_joint.*panda_joint1"):
        c.partition  # noqa: B018
    c = JointCircle(panda, partition=[0, 1])
    with pytest.raises(ConstraintDefinitionError, match="m = 1"):
        c.partition  # noqa: B018
    with pytest.raises(ConstraintDefinitionError, match="reference_q"):
        JointCircle(panda, reference_q=np.zeros(3))
    with pytest.raises(ConstraintDefinitionError, match="newton_tol"):
        JointCircle(panda, newton_tol=0.0)
    c = JointCircle(panda, partition=Partition.from_q2([3], 7))
    assert c.partition.q2.tolist() == [3]


def test_state_without_velocity_refuses_rates(circle):
    q = circle.on_manifold(np.array([0.3, 0.1, 0.2, -0.4, 0.5, 0.6]), 0.0)
    st = circle.state(q, None, 0.0)
    assert st.J.shape == (7, 6)
    from holoforce.exceptions import ConstraintError

    with pytest.raises(ConstraintError, match="without q̇"):
        st.J_dot  # noqa: B018


def test_psi_stays_on_its_branch_after_far_jumps():
    """Random far jumps in q1 must not switch ψ to the other elbow (regression)."""
    import holoforce as hf

    arm = hf.Robot.load("paper_two_link")
    wall = hf.load_constraint("paper_vertical_line", arm).nominal
    rng = np.random.default_rng(0)
    for q1 in rng.uniform(0.3, 1.2, size=60):
        exact = np.arccos(1 - np.cos(q1)) - q1  # Ω*(q1), docs/example.md#geometry
        assert wall.psi([q1], 0.0)[0] == pytest.approx(exact, abs=1e-9)
