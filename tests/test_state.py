"""ConstrainedState: J, v, J̇, v̇, L, A2⁻¹ for m = 1, 2, 3, and the ill-conditioned partition."""

import numpy as np
import pytest
from poses import PANDA_READY as Q0

from holoforce.constraints import LineConstraint, PlaneConstraint, PointConstraint
from holoforce.exceptions import SingularPartitionError
from holoforce.signals import Sinusoid


def _constraints(panda):
    p = panda.frame_position(Q0, "panda_hand")
    yield PlaneConstraint(
        panda, "panda_hand", [0.2, 0.1, 1.0], point=p, motion=Sinusoid(0, 0.02, 1.0), reference_q=Q0
    )
    yield LineConstraint(
        panda,
        "panda_hand",
        p,
        [0.1, 1.0, 0.3],
        motion=Sinusoid(0, [0.01, 0.0, 0.02], 2.0),
        reference_q=Q0,
    )
    yield PointConstraint(panda, "panda_hand", p, motion=Sinusoid(0, 0.01, 1.5), reference_q=Q0)


@pytest.mark.parametrize("index", [0, 1, 2], ids=["m=1", "m=2", "m=3"])
def test_the_paper_quantities(panda, index):
    c = list(_constraints(panda))[index]
    rng = np.random.default_rng(index)
    q = Q0 + rng.uniform(-0.1, 0.1, 7)
    dq = rng.uniform(-1, 1, 7)
    st = c.state(q, dq, 0.4)
    part = c.partition
    m, n = c.m, 7
    A1, A2 = st.A[:, part.q1], st.A[:, part.q2]
    np.testing.assert_allclose(st.A1, A1)
    np.testing.assert_allclose(st.A2, A2)
    np.testing.assert_allclose(st.A2_inv, np.linalg.inv(A2), rtol=1e-12)
    np.testing.assert_allclose(st.A2_inv_A1, np.linalg.solve(A2, A1), rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(st.J[part.q1], np.eye(n - m))
    np.testing.assert_allclose(st.J[part.q2], -np.linalg.solve(A2, A1), atol=1e-12)
    np.testing.assert_allclose(st.v[part.q1], 0.0)
    np.testing.assert_allclose(st.v[part.q2], -np.linalg.solve(A2, st.phi_t), atol=1e-14)
    np.testing.assert_allclose(st.L, np.hstack([st.J, st.E2]))
    assert np.linalg.matrix_rank(st.L) == n
    np.testing.assert_allclose(st.L @ np.linalg.solve(st.L, np.eye(n)), np.eye(n), atol=1e-10)
    # J̇ and v̇ from d/dt(A J) = 0, d/dt(A v + ∂φ/∂t) = 0 with E1ᵀJ̇ = 0, E1ᵀv̇ = 0
    Ad = st.values.A_dot
    np.testing.assert_allclose(Ad @ st.J + st.A @ st.J_dot, 0.0, atol=1e-12)
    np.testing.assert_allclose(st.J_dot[part.q1], 0.0)
    dphit = st.values.drift - Ad @ dq  # d/dt ∂φ/∂t
    np.testing.assert_allclose(Ad @ st.v + st.A @ st.v_dot + dphit, 0.0, atol=1e-12)
    np.testing.assert_allclose(st.phi_dot(), st.A @ dq + st.phi_t)
    np.testing.assert_allclose(st.q1, q[part.q1])
    np.testing.assert_allclose(st.dq1, dq[part.q1])
    np.testing.assert_allclose(st.q2, q[part.q2])
    assert st.A2_cond >= 1.0
    assert "cond(A2)" in repr(st)


def test_the_state_is_computed_once(panda):
    c = next(_constraints(panda))
    st = c.state(Q0, np.ones(7) * 0.1, 0.0)
    assert st.J_dot is st.J_dot and st.v_dot is st.v_dot and st.L is st.L


def test_ill_conditioned_partition_names_the_condition_and_a_better_choice(panda):
    # A horizontal plane at the ready pose: joint 1 (the vertical axis) cannot move the hand
    # along z, so q2 = joint 1 is singular; the suggestion must be another joint.
    p = panda.frame_position(Q0, "panda_hand")
    c = PlaneConstraint(panda, "panda_hand", [0, 0, 1], p[2], partition=["panda_joint1"])
    with pytest.raises(SingularPartitionError) as err:
        c.state(Q0, None, 0.0)
    msg = str(err.value)
    assert "condition number" in msg and "panda_joint1" in msg
    assert "try partition q2 = ['panda_joint4']" in msg
    # ill-conditioned but not singular (joint 6 moves the hand 0.088 m/rad along z, ‖A‖ ≈
    # 0.57): refused beyond max_condition, with its finite condition number
    c2 = PlaneConstraint(
        panda, "panda_hand", [0, 0, 1], p[2], partition=["panda_joint6"], max_condition=5.0
    )
    with pytest.raises(SingularPartitionError, match=r"condition number 6\.4\d ≥ 5"):
        c2.state(Q0, None, 0.0)
    c3 = PlaneConstraint(panda, "panda_hand", [0, 0, 1], p[2], partition=["panda_joint4"])
    assert c3.state(Q0, None, 0.0).A2_cond < 10


def test_m2_ill_conditioned_partition(panda):
    p = panda.frame_position(Q0, "panda_hand")
    # a vertical line: the normals are horizontal; joints 1 and 7 move the hand about z only
    c = LineConstraint(
        panda,
        "panda_hand",
        p,
        [0, 0, 1],
        partition=["panda_joint5", "panda_joint7"],
        max_condition=1e3,
    )
    with pytest.raises(SingularPartitionError, match="condition number"):
        c.state(Q0, None, 0.0)
