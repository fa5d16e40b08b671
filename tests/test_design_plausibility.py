"""gain_warnings: a designed gain more than two decades above the scenario's is named."""

import numpy as np

from holoforce.control import Gains
from holoforce.control.design.plausibility import gain_warnings

GIVEN = Gains(Lambda_m=10.0, K=20.0, Pm=5.0, Lambda_f=10.0)


def test_a_gain_three_orders_above_is_named_with_its_orders():
    out = gain_warnings(GIVEN.replace(K=2.0e4), GIVEN)
    assert len(out) == 1 and out[0].startswith("designed K") and "3.0 orders" in out[0]


def test_gains_within_two_orders_are_not_a_warning():
    assert gain_warnings(GIVEN.replace(K=1999.0, Pm=400.0), GIVEN) == []


def test_matrices_are_compared_by_their_norm():
    designed = GIVEN.replace(Pm=np.diag([1.0, 1e4]))
    out = gain_warnings(designed, GIVEN.replace(Pm=np.diag([5.0, 5.0])))
    assert [w.split()[1] for w in out] == ["Pm"]


def test_the_threshold_is_a_parameter():
    assert gain_warnings(GIVEN.replace(K=300.0), GIVEN, orders=1.0)
    assert not gain_warnings(GIVEN.replace(K=300.0), GIVEN)
