"""search_worst: a bounded local search raises a sampled maximum towards the known one."""

import numpy as np
import pytest

from holoforce.exceptions import ControlError
from holoforce.tuning.search import search_worst


def test_the_search_finds_an_interior_maximum_the_sample_missed():
    c = np.array([0.7, 0.3])
    f = lambda u: 1.0 - float(np.sum((np.asarray(u) - c) ** 2))  # noqa: E731
    sample = np.array([[0.0, 0.0], [1.0, 1.0], [0.5, 0.5], [0.0, 1.0]])
    worst = search_worst(f, sample, max_evaluations=200)
    assert worst.sampled == pytest.approx(f([0.5, 0.5]))
    assert worst.value > worst.sampled
    assert worst.value == pytest.approx(1.0, abs=1e-4)
    np.testing.assert_allclose(worst.at, c, atol=1e-2)
    assert worst.raised_by == pytest.approx(1.0 / f([0.5, 0.5]) - 1.0, rel=1e-3)


def test_a_maximum_on_the_boundary_stays_inside_the_box():
    f = lambda u: float(u[0] + 2.0 * u[1])  # noqa: E731  max 3 at the corner (1, 1)
    seen = []

    def g(u):
        seen.append(np.array(u))
        return f(u)

    worst = search_worst(g, np.array([[0.2, 0.2], [0.4, 0.6]]), max_evaluations=100)
    assert worst.value == pytest.approx(3.0, abs=1e-3)
    assert all(np.all(u >= 0) and np.all(u <= 1) for u in seen)


def test_the_budget_of_evaluations_is_kept():
    calls = []
    f = lambda u: calls.append(1) or float(np.sin(7 * u[0]) * np.cos(5 * u[1]))  # noqa: E731
    sample = np.random.default_rng(0).uniform(size=(5, 2))
    values = np.array([f(u) for u in sample])
    calls.clear()
    worst = search_worst(f, sample, values, max_evaluations=12, starts=3)
    assert len(calls) == worst.evaluations <= 12
    assert worst.value >= worst.sampled == pytest.approx(values.max())


def test_the_search_never_lowers_the_sampled_maximum():
    f = lambda u: -float(np.sum(np.asarray(u) ** 2))  # noqa: E731  max 0 at the origin
    worst = search_worst(f, np.array([[0.0, 0.0], [0.5, 0.5]]), max_evaluations=20)
    assert worst.value == 0.0 and worst.raised_by == 0.0


def test_bad_samples_are_refused():
    with pytest.raises(ControlError, match="at least one"):
        search_worst(lambda u: 0.0, np.zeros((0, 2)))
    with pytest.raises(ControlError, match="finite"):
        search_worst(lambda u: np.nan, np.zeros((2, 2)))
