"""LMI (22), the conditions (14)–(16) and the certified γ."""

import math

import numpy as np
import pytest

from holoforce.control import (
    Gains,
    certified_gamma,
    certify,
    check_conditions,
    design_gains,
    lmi_matrix,
)
from holoforce.control.design import BLOCK_NAMES
from holoforce.exceptions import ControlError, InfeasibleDesignError, NumericalDesignError


def lmin(A):
    return float(np.linalg.eigvalsh(0.5 * (A + A.T))[0])


def test_paper_inputs_give_gains_that_satisfy_22():
    """Λm = 10, γ = 2, ρ4 = 5, kf = 20, Q = I4 (§4), with the bounds k̄ = 15, d̄3 = 95 under
    which the paper's (K, Pm, Λf) = (20, 5, 10) have a unit margin (docs/example.md#lmi)."""
    res = design_gains(10.0, 2.0, 5.0, 20.0, np.eye(4), k_bar=15.0, d3_bar=95.0)
    P = lmi_matrix(res.gains(), 15.0, 95.0)
    assert lmin(P - 4.0 * np.eye(4)) >= 1.0 - 1e-6
    assert all(c.holds for c in check_conditions(res.gains(), 15.0, 95.0))
    # the 1-D closed form of docs/example.md#lmi with margin μ = 1: K = k̄+γ²+μ, 2ΛmPm = d̄3+γ²+μ,
    # Λf = 9+μ
    assert res.K[0, 0] == pytest.approx(20.0, abs=1e-5)
    assert res.Pm[0, 0] == pytest.approx(5.0, abs=1e-6)
    assert res.Lambda_f[0, 0] == pytest.approx(10.0, abs=1e-5)
    table = res.table(Gains.paper(), "paper")
    assert "paper" in table and "K" in table and "certified" in table


def test_closed_form_of_the_scalar_lmi():
    rng = np.random.default_rng(0)
    for _ in range(5):
        Lm, gamma, rho4, kf = (
            rng.uniform(1, 20),
            rng.uniform(0.5, 4),
            rng.uniform(0.5, 10),
            rng.uniform(1, 40),
        )
        k_bar, d3, mu = rng.uniform(0, 50), rng.uniform(0, 200), rng.uniform(0, 2)
        res = design_gains(Lm, gamma, rho4, kf, None, k_bar=k_bar, d3_bar=d3, margin=mu)
        g2 = gamma**2
        assert res.K[0, 0] == pytest.approx(k_bar + g2 + mu, abs=1e-5 * (1 + k_bar))
        assert 2 * Lm * res.Pm[0, 0] == pytest.approx(d3 + g2 + mu, abs=1e-5 * (1 + d3))
        assert res.Lambda_f[0, 0] == pytest.approx(max(kf / 4, rho4) + g2 + mu, abs=1e-5 * kf)
        assert res.min_eig >= mu - 1e-6 * (1 + d3) and res.min_eig > 0


def _coupled(seed: int, n1: int, m: int):
    """A random Λm ≻ 0 (n1×n1) and a random coupled Q ⪰ 0 of (22)'s size (2 n1 + 2 m)."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n1, n1))
    B = rng.normal(size=(2 * n1 + 2 * m, 2 * n1 + 2 * m))
    return A @ A.T + np.eye(n1), B @ B.T / 10


def test_matrix_design_with_a_coupled_Q_satisfies_22_and_14_to_16():
    n1, m = 3, 2
    Lm, Q = _coupled(1, n1, m)
    res = design_gains(Lm, 1.5, 4.0, 12.0, Q, k_bar=3.0, d3_bar=7.0, margin=0.5)
    g = res.gains()
    P = lmi_matrix(g, 3.0, 7.0, n1, m)
    assert P.shape == (10, 10)
    assert lmin(P - 1.5**2 * Q) >= 0.5 - 1e-6
    for M in (res.K, res.Pm, res.Lambda_f):
        np.testing.assert_allclose(M, M.T, atol=1e-12)
        assert lmin(M) > 0
    conds = check_conditions(g, 3.0, 7.0, n1, m)
    assert [c.name for c in conds] == ["(14)", "(15)", "(16)"]
    assert all(c.holds for c in conds)
    # minimal: shrinking the gains by 2 % breaks (22) with the margin
    small = g.replace(K=0.98 * res.K, Pm=0.98 * res.Pm, Lambda_f=0.98 * res.Lambda_f)
    assert lmin(lmi_matrix(small, 3.0, 7.0, n1, m) - 1.5**2 * Q) < 0.5


def test_infeasible_design_names_the_failing_block():
    """γ = 5 with Λf ≤ 10 (the reading rejected in docs/example.md#gains): blocks 3 and 4 need
    Λf ≥ max(kf/4, ρ4) + γ² + μ = 31, 21 more than the cap."""
    with pytest.raises(InfeasibleDesignError) as info:
        design_gains(10.0, 5.0, 5.0, 20.0, None, k_bar=15.0, d3_bar=95.0, Lambda_f_max=10.0)
    msg = str(info.value)
    assert f"block 3 ({BLOCK_NAMES[2]}) short by 21" in msg
    assert "block 1" not in msg and "block 2" not in msg
    with pytest.raises(InfeasibleDesignError, match=r"block 1 \(K − k̄ I\) short by 4"):
        design_gains(10.0, 2.0, 5.0, 20.0, None, k_bar=15.0, d3_bar=95.0, K_max=16.0)


def test_max_margin_objective_and_input_errors():
    res = design_gains(
        10.0,
        2.0,
        5.0,
        20.0,
        None,
        k_bar=15.0,
        d3_bar=95.0,
        objective="max_margin",
        K_max=30.0,
        Pm_max=10.0,
        Lambda_f_max=12.0,
    )
    # block 3/4: Λf = 12 gives 12 − 5 − 4 = 3, the binding margin
    assert res.min_eig == pytest.approx(3.0, abs=1e-5)
    with pytest.raises(ControlError, match="needs K_max"):
        design_gains(10.0, 2.0, 5.0, 20.0, None, k_bar=1.0, d3_bar=1.0, objective="max_margin")
    with pytest.raises(ControlError, match="k_bar"):
        design_gains(10.0, 2.0, 5.0, 20.0)
    with pytest.raises(ControlError, match="objective"):
        design_gains(10.0, 2.0, 5.0, 20.0, k_bar=1.0, d3_bar=1.0, objective="fastest")


def test_certified_gamma_of_the_paper_gains():
    g = Gains.paper()
    assert certified_gamma(g) == pytest.approx(math.sqrt(5.0), rel=1e-12)
    assert certified_gamma(g, 15.0, 95.0) == pytest.approx(math.sqrt(5.0), rel=1e-12)
    assert certified_gamma(g, 16.0, 95.0) == pytest.approx(2.0, rel=1e-12)  # block 1 binds
    assert certify(g, 16.0, 0.0).binding_block == BLOCK_NAMES[0]
    assert certified_gamma(g, 21.0, 0.0) == 0.0  # P not PSD: nothing certified


def test_certified_gamma_is_the_boundary_of_22():
    rng = np.random.default_rng(3)
    n1, m = 2, 2
    for _ in range(5):
        A = rng.normal(size=(n1, n1))
        K = A @ A.T + 10 * np.eye(n1)
        g = Gains(
            Lambda_m=np.diag([5.0, 8.0]),
            K=K,
            Pm=np.diag([2.0, 3.0]),
            Lambda_f=np.diag([12.0, 15.0]),
            kf=20.0,
            rho4=5.0,
        )
        Q8 = rng.normal(size=(8, 8))
        Q8 = Q8 @ Q8.T
        gam = certified_gamma(g, 1.0, 2.0, Q8, n1, m)
        P = lmi_matrix(g, 1.0, 2.0, n1, m)
        assert lmin(P - gam**2 * Q8) == pytest.approx(0.0, abs=1e-9 * np.abs(P).max())
        assert lmin(P - (1.001 * gam) ** 2 * Q8) < 0


@pytest.mark.parametrize("bound", [1e3, 1e8, 1e12])
def test_huge_bounds_give_the_same_design_above_them(bound):
    """k̄ and d̄3 only shift blocks 1 and 2 of P: the design is (k̄ + γ² + μ, (d̄3 + γ² + μ)/2Λm,
    max(kf/4, ρ4) + γ² + μ) at any size of the bounds (scalar closed form)."""
    res = design_gains(10.0, 2.0, 5.0, 20.0, None, k_bar=bound, d3_bar=bound)
    assert res.K[0, 0] - bound == pytest.approx(5.0, abs=1e-5)
    assert 20.0 * res.Pm[0, 0] - bound == pytest.approx(5.0, abs=1e-4)
    assert res.Lambda_f[0, 0] == pytest.approx(10.0, abs=1e-5)
    assert res.min_eig >= 1.0 - 1e-6


def test_huge_bounds_with_a_coupled_q_satisfy_22():
    n1, m = 2, 1
    Lm, Q = _coupled(2, n1, m)
    small = design_gains(Lm, 1.5, 4.0, 12.0, Q, k_bar=3.0, d3_bar=7.0)
    huge = design_gains(Lm, 1.5, 4.0, 12.0, Q, k_bar=3e12, d3_bar=7e12)
    # (22) in the shifted variables K − k̄ I: the same problem, so the same Λf and K − k̄ I
    np.testing.assert_allclose(huge.Lambda_f, small.Lambda_f, rtol=1e-4)
    np.testing.assert_allclose(huge.K - 3e12 * np.eye(n1), small.K - 3.0 * np.eye(n1), atol=1e-3)
    # (22) holds to the precision of the stored gains: a few ulps of the bounds (64 ε d̄3)
    assert huge.min_eig >= 1.0 - 64 * np.finfo(float).eps * 7e12
    assert all(c.holds for c in huge.conditions)


@pytest.mark.parametrize(
    ("status", "caps", "match"),
    [
        ("infeasible_inaccurate", {}, r"numerical.*'infeasible_inaccurate'"),
        ("infeasible", {}, r"no caps.*always has a solution.*numerical"),
        ("unbounded_inaccurate", {"K_max": 50.0}, r"numerical.*'unbounded_inaccurate'"),
    ],
)
def test_a_numerical_failure_of_the_solver_is_reported_as_numerical(
    monkeypatch, status, caps, match
):
    import cvxpy as cp

    def fails(self, *args, **kwargs):
        self._status = status

    monkeypatch.setattr(cp.Problem, "solve", fails)
    with pytest.raises(NumericalDesignError, match=match) as info:
        design_gains(10.0, 2.0, 5.0, 20.0, None, k_bar=15.0, d3_bar=95.0, **caps)
    assert not isinstance(info.value, InfeasibleDesignError)
    assert "check the caps" not in str(info.value)
