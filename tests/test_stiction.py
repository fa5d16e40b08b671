"""Karnopp stick-slip: a stuck joint holds below break-away, slips above, ∫q̇ = q again."""

import numpy as np
import pytest

from holoforce.simulation.friction import JointFriction
from holoforce.simulation.stiction import _extreme_eigenvalues, solve_sticking

M = np.array([[2.0, 0.3], [0.3, 0.5]])
A = np.array([[1.0, 1.0]])
GAMMA = np.zeros(1)


def test_a_stuck_joint_holds_below_breakaway():
    b = np.array([0.0, 0.2])  # 0.2 N·m on joint 2, break-away 0.5
    ddq, _ = solve_sticking(M, b, np.zeros((0, 2)), np.zeros(0), np.zeros(2), np.array([1]),
                              np.array([0.5, 0.5]), 20.0)  # fmt: skip
    assert ddq[1] == pytest.approx(0.0, abs=1e-12)
    # joint 1 moves as if joint 2 were welded: M11 q̈1 = b1 + coupling through the stiction
    assert ddq[0] == pytest.approx(0.0, abs=1e-12)


def test_a_stuck_joint_slips_above_breakaway_with_the_breakaway_torque():
    b = np.array([0.0, 2.0])
    stuck, level = np.array([1]), np.array([0.5, 0.5])
    ddq, _ = solve_sticking(M, b, np.zeros((0, 2)), np.zeros(0), np.zeros(2), stuck, level, 20.0)
    expected = np.linalg.solve(M, b - np.array([0.0, 0.5]))  # friction at its break-away
    assert np.allclose(ddq, expected, atol=1e-12)


def test_the_constraint_is_kept_and_lambda_solved_with_the_stiction():
    b = np.array([0.1, -0.05])
    dq = np.array([0.0, 0.004])
    ddq, lam = solve_sticking(M, b, A, GAMMA, dq, np.array([1]), np.array([1.0, 1.0]), 20.0)
    assert A @ ddq == pytest.approx(GAMMA, abs=1e-12)
    assert ddq[1] == pytest.approx(-40.0 * dq[1])  # q̈_i = −2α q̇_i
    # Newton's law with the stiction force f on joint 2 closes: M q̈ − b − Aᵀλ = [0, f]
    residual = M @ ddq - b - A.T @ lam
    assert residual[0] == pytest.approx(0.0, abs=1e-12) and abs(residual[1]) <= 1.0


def test_stuck_joints_that_block_the_constraint_release_one():
    ddq, _ = solve_sticking(M, np.array([0.0, 0.0]), np.array([[0.0, 1.0]]), np.array([0.3]),
                            np.zeros(2), np.array([0, 1]), np.array([5.0, 5.0]), 20.0)  # fmt: skip
    assert ddq[1] == pytest.approx(0.3)  # the constraint wins: joint 2 is released
    assert ddq[0] == pytest.approx(0.0, abs=1e-12)


def test_the_band_and_the_sign_law():
    f = JointFriction(2, viscous=0.1, coulomb=0.5, model="stick_slip", stick_velocity=0.01)
    assert f.sticking(np.array([0.005, 0.02])).tolist() == [0]
    assert f.torque(np.array([0.005, 0.02])) == pytest.approx([0.0005, 0.502])
    sign = JointFriction(2, viscous=0.1, coulomb=0.5)
    assert sign.sticking(np.array([0.0, 0.0])).size == 0
    assert sign.torque(np.array([0.005, -0.02])) == pytest.approx([0.5005, -0.502])


# --- the elimination of the stuck joints against the adjoined KKT system -------------------------


def adjoined_kkt(M, b, A, gamma, dq, stuck, breakaway, alpha):
    """The stuck joints' rows adjoined to the full KKT system (the formulation before the
    elimination): [M −Aᵀ −E_sᵀ; A 0 0; E_s 0 0] [q̈; λ; f] = [b + applied; γ; −2α q̇_s], with
    the same slip rule; no release (the cases below leave the constraint joints to move)."""
    n, m = M.shape[0], A.shape[0]
    held, applied = [int(i) for i in stuck], np.zeros(n)
    while True:
        k = len(held)
        E = np.eye(n)[held]
        K = np.zeros((n + m + k, n + m + k))
        K[:n, :n], K[:n, n : n + m], K[:n, n + m :] = M, -A.T, -E.T
        K[n : n + m, :n], K[n + m :, :n] = A, E
        x = np.linalg.solve(K, np.concatenate([b + applied, gamma, -2.0 * alpha * dq[held]]))
        f = x[n + m :]
        over = [j for j, i in enumerate(held) if abs(f[j]) > breakaway[i]]
        if not over:
            return x[:n], x[n : n + m], dict(zip(held, f, strict=True))
        for j in over:
            applied[held[j]] += breakaway[held[j]] * np.sign(f[j])
        held = [i for j, i in enumerate(held) if j not in over]


def random_case(rng, n, m, k):
    """A random SPD M (condition ≲ 1e3), A (m×n), γ, q̇ and k stuck joints of n."""
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    M = Q @ np.diag(10.0 ** rng.uniform(-1.5, 1.5, n)) @ Q.T
    M = 0.5 * (M + M.T)
    A = rng.standard_normal((m, n))
    stuck = np.sort(rng.choice(n, size=k, replace=False))
    dq = 0.01 * rng.standard_normal(n)
    return M, rng.standard_normal(n), A, rng.standard_normal(m), dq, stuck


def test_the_elimination_agrees_with_the_adjoined_system_at_random_states():
    rng = np.random.default_rng(3)
    checked = slipped = 0
    for _ in range(400):
        n = int(rng.integers(2, 8))
        m = int(rng.integers(0, min(3, n - 1) + 1))
        k = int(rng.integers(0, n - m + 1))  # at least m joints free: S_r has full rank
        M, b, A, gamma, dq, stuck = random_case(rng, n, m, k)
        breakaway = rng.uniform(0.0, 2.0, n)
        ddq, lam = solve_sticking(M, b, A, gamma, dq, stuck, breakaway, 20.0)
        ref_ddq, ref_lam, ref_f = adjoined_kkt(M, b, A, gamma, dq, stuck, breakaway, 20.0)
        rows = np.vstack([A, np.eye(n)[list(ref_f)]])
        if rows.size and np.linalg.cond(rows) > 1e4:
            continue  # the comparison's own round-off (cond(K) ε) would exceed the figure
        assert lam.shape == (m,)
        assert np.allclose(ddq, ref_ddq, rtol=1e-10, atol=1e-10 * np.max(np.abs(ref_ddq)))
        lam_size = max(1.0, np.max(np.abs(ref_lam), initial=0.0))
        assert np.allclose(lam, ref_lam, rtol=1e-10, atol=1e-10 * lam_size)
        checked += 1
        slipped += len(ref_f) < k
    assert checked > 300 and slipped > 50  # both branches, most cases


def test_the_stiction_torques_close_the_equation_of_motion():
    """M q̈ − b − Aᵀλ is zero on the free joints and the adjoined system's multiplier f_i
    (|f_i| ≤ F_c + F_s) on the held ones, whose acceleration is −2α q̇_i; A q̈ = γ."""
    rng = np.random.default_rng(4)
    for _ in range(50):
        n = int(rng.integers(3, 8))
        m = int(rng.integers(1, 3))
        M, b, A, gamma, dq, stuck = random_case(rng, n, m, int(rng.integers(1, n - m + 1)))
        breakaway = np.full(n, 1e12)  # none slips
        ddq, lam = solve_sticking(M, b, A, gamma, dq, stuck, breakaway, 20.0)
        _, _, ref_f = adjoined_kkt(M, b, A, gamma, dq, stuck, breakaway, 20.0)
        residual = M @ ddq - b - A.T @ lam
        free = np.setdiff1d(np.arange(n), stuck)
        scale = np.max(np.abs(M)) * np.max(np.abs(ddq)) + np.max(np.abs(b))
        assert np.max(np.abs(residual[free]), initial=0.0) <= 1e-12 * scale
        ref = [ref_f[i] for i in stuck]
        assert np.allclose(residual[stuck], ref, rtol=1e-9, atol=1e-12 * scale)
        assert np.all(np.abs(residual[stuck]) <= breakaway[stuck])
        assert np.allclose(ddq[stuck], -40.0 * dq[stuck], rtol=0, atol=0)  # given, exactly
        assert np.allclose(A @ ddq, gamma, atol=1e-12 * scale)


def test_a_stuck_set_that_leaves_the_constraint_no_joint_is_released():
    """A_f = 0 (joints 2 and 3 stuck, the constraint moves only them): joint 3 (the largest
    column of A) is released and moves with the constraint; joint 2 stays held."""
    M3 = np.array([[2.0, 0.3, 0.1], [0.3, 1.5, 0.2], [0.1, 0.2, 0.8]])
    A3 = np.array([[0.0, 0.5, 1.0]])
    dq = np.array([0.0, 0.004, -0.002])
    ddq, lam = solve_sticking(M3, np.zeros(3), A3, np.array([0.3]), dq, np.array([1, 2]),
                              np.full(3, 50.0), 20.0)  # fmt: skip
    assert ddq[1] == -40.0 * dq[1]  # held
    assert A3 @ ddq == pytest.approx([0.3], abs=1e-14)  # the constraint wins
    residual = M3 @ ddq - A3.T @ lam
    assert residual[[0, 2]] == pytest.approx([0.0, 0.0], abs=1e-14)  # 1 free, 3 released
    assert abs(residual[1]) > 1e-3  # the stiction torque that holds joint 2


def test_the_release_test_is_scale_free_and_releases_below_its_threshold():
    """Scaling A (its units) changes λ by the inverse factor and nothing else; a free joint that
    moves the contact by ≲ √RELEASE of the others' leaves λ_min(S_r) below the threshold."""
    rng = np.random.default_rng(5)
    M, b, A, gamma, dq, stuck = random_case(rng, 5, 2, 3)
    breakaway = np.full(5, 1e3)
    ddq, lam = solve_sticking(M, b, A, gamma, dq, stuck, breakaway, 20.0)
    for c in (1e-6, 1e6):
        ddq_c, lam_c = solve_sticking(M, b, c * A, c * gamma, dq, stuck, breakaway, 20.0)
        assert np.allclose(ddq_c, ddq, rtol=1e-12, atol=1e-12) and np.allclose(c * lam_c, lam)
    # m = 1, joints 2..4 stuck: joint 1 alone free; its column of A sets S_r = a_1² / M_11
    M4 = np.diag([1.0, 2.0, 3.0, 4.0])
    for a1, released in ((1e-4, False), (1e-6, True)):
        A4 = np.array([[a1, 1.0, 1.0, 1.0]])  # S_r / (A M⁻¹ Aᵀ) = a1² / (a1² + 13/12)
        ddq, _ = solve_sticking(M4, np.zeros(4), A4, np.array([1.0]), np.zeros(4),
                                np.array([1, 2, 3]), np.full(4, 1e9), 20.0)  # fmt: skip
        assert A4 @ ddq == pytest.approx([1.0])
        assert bool(ddq[1] != 0.0) == released  # joint 2 (the first of the largest columns)
        assert np.all(ddq[2:] == 0.0)


@pytest.mark.parametrize("m", [2, 3])
def test_a_rank_deficient_reduced_system_releases_until_it_has_full_rank(m):
    """m normals, one free joint: S_r has rank 1 < m, so joints are released until m are
    free; the constraint then holds."""
    rng = np.random.default_rng(6 + m)
    M, b, A, gamma, dq, _ = random_case(rng, 5, m, 0)
    stuck = np.array([1, 2, 3, 4])
    ddq, _ = solve_sticking(M, b, A, gamma, dq, stuck, np.full(5, 1e6), 20.0)
    assert np.allclose(A @ ddq, gamma, atol=1e-12)
    held = np.flatnonzero(ddq == -40.0 * dq)
    assert held.size == 5 - m  # exactly m − 1 released
    order = np.argsort(-np.linalg.norm(A[:, 1:], axis=0)) + 1
    assert set(held) == set(order[m - 1 :])  # the largest columns of A went first


def test_no_stuck_joint_is_the_plain_kkt_and_all_stuck_without_a_constraint_is_given():
    rng = np.random.default_rng(7)
    M, b, A, gamma, dq, _ = random_case(rng, 4, 2, 0)
    ddq, lam = solve_sticking(M, b, A, gamma, dq, np.zeros(0, dtype=int), np.ones(4), 20.0)
    K = np.block([[M, -A.T], [A, np.zeros((2, 2))]])
    x = np.linalg.solve(K, np.concatenate([b, gamma]))
    assert np.allclose(ddq, x[:4], rtol=1e-12) and np.allclose(lam, x[4:], rtol=1e-12)
    ddq, lam = solve_sticking(M, b, np.zeros((0, 4)), np.zeros(0), dq, np.arange(4),
                              np.full(4, 1e6), 20.0)  # fmt: skip
    assert lam.shape == (0,) and np.array_equal(ddq, -40.0 * dq)


def test_the_extreme_eigenvalues_of_the_reduced_system():
    rng = np.random.default_rng(8)
    for m in (1, 2, 3, 4):
        for _ in range(20):
            G = rng.standard_normal((m, m))
            S = G @ G.T
            lo, hi = _extreme_eigenvalues(S)
            w = np.linalg.eigvalsh(S)
            assert lo == pytest.approx(w[0], rel=1e-10, abs=1e-14 * w[-1])
            assert hi == pytest.approx(w[-1], rel=1e-14)
    # m = 2 nearly singular: λ_min = det / λ_max keeps its relative accuracy
    u = np.array([1.0, 2.0]) / np.sqrt(5.0)
    S = 3.0 * np.outer(u, u) + 1e-9 * np.eye(2)
    assert _extreme_eigenvalues(S)[0] == pytest.approx(1e-9, rel=1e-6)
