"""The LMI (22) trade-off: the closed-form min-trace design along γ, its margins, and the pick
rules."""

import numpy as np
import pytest

from holoforce.control import Gains, check_conditions
from holoforce.control.design import DESIGNED
from holoforce.exceptions import ControlError
from holoforce.tuning.frontier import RULES, TradePoint, default_gammas, pick, trade_off

PAPER = Gains(Lambda_m=10.0, K=20.0, Pm=5.0, Lambda_f=10.0, kf=20.0, rho4=5.0, gamma=2.0)
K_BAR, D3_BAR, MU = 15.0, 95.0, 1.0


def _curve(run=None):
    return trade_off(PAPER, K_BAR, D3_BAR, [1.0, 2.0, 4.0, 8.0], n1=1, m=1, margin=MU, run=run)


def test_the_min_trace_design_is_the_closed_form_at_every_gamma():
    for p in _curve():
        g2 = p.gamma**2
        assert set(p.designed) == set(DESIGNED)
        assert pytest.approx(K_BAR + g2 + MU, rel=1e-6) == p.designed["K"]
        assert p.designed["Pm"] == pytest.approx((D3_BAR + g2 + MU) / (2 * 10.0), rel=1e-6)
        assert p.designed["Lambda_f"] == pytest.approx(max(20.0 / 4, 5.0) + g2 + MU, rel=1e-6)


def test_every_point_satisfies_14_to_16_with_the_margin():
    for p in _curve():
        assert p.min_eig >= MU * (1 - 1e-6)
        g = PAPER.replace(**p.designed, gamma=p.gamma)
        for c in check_conditions(g, K_BAR, D3_BAR, 1, 1):  # Q = I: each block is γ² + μ
            assert c.lhs - c.rhs == pytest.approx(p.gamma**2 + MU, rel=1e-6)


def test_a_larger_gamma_costs_larger_gains():
    sizes = [p.size for p in _curve()]
    assert sizes == sorted(sizes) and sizes[-1] > sizes[0]


def test_the_knee_rule_takes_the_largest_gamma_within_its_cost():
    curve = _curve()
    chosen = pick(curve, "knee", cost=0.25)
    base = curve[0].size
    assert curve[chosen.index].size <= 1.25 * base
    later = [p for p in curve if p.gamma > curve[chosen.index].gamma]
    assert all(p.size > 1.25 * base for p in later)


def test_the_torque_rule_keeps_the_peak_torque_at_most_the_limit():
    curve = _curve(run=lambda res: {"peak_tau": float(res.K[0, 0])})  # peak τ grows with K
    chosen = pick(curve, "torque", peak_tau_limit=30.0)
    assert curve[chosen.index].run["peak_tau"] <= 30.0
    assert curve[chosen.index + 1].run["peak_tau"] > 30.0
    none = pick(curve, "torque", peak_tau_limit=1.0)  # forbidden: the least peak τ
    assert none.index == 0 and "forbid" in none.reason


def test_the_gamma_rule_and_bad_rules():
    curve = _curve()
    assert curve[pick(curve, "gamma", gamma=2.2).index].gamma == 2.0
    with pytest.raises(ControlError, match="knee"):
        pick(curve, "best")
    with pytest.raises(ControlError, match="peak_tau"):
        pick(curve, "torque", peak_tau_limit=10.0)
    assert set(RULES) == {"knee", "torque", "gamma"}


def test_points_round_trip_and_the_default_grid():
    p = _curve()[1]
    assert p.gains() == {**p.designed, "gamma": p.gamma}
    assert list(p.gains()) == [*DESIGNED, "gamma"]
    assert TradePoint.from_dict(p.to_dict()) == TradePoint.from_dict(p.to_dict())
    assert pytest.approx(p.designed["K"]) == TradePoint.from_dict(p.to_dict()).designed["K"]
    grid = default_gammas(2.0)
    assert grid[0] == pytest.approx(0.5) and grid[-1] == pytest.approx(8.0)
    assert pytest.approx(grid[len(grid) // 2]) == 2.0
    assert np.all(np.diff(grid) > 0)
