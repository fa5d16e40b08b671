"""Bounds over the uncertainty set: each is attained at the point it names, is at least the
sampled maximum, and a widening raises every bound by at least its factor."""

import numpy as np
import pytest

from holoforce.scenario import load_scenario
from holoforce.tuning.bounds import (
    BOUND_NAMES,
    SetBounds,
    bounds_over_set,
    scenario_bounds,
    widen_at,
)
from holoforce.tuning.tune import scenario_gains

SAMPLES = 20


@pytest.fixture(scope="module")
def paper():
    sc = load_scenario("paper_two_link", overrides={"simulation.duration": 2.0})
    return sc, sc.uncertainty_set.resolve(sc), scenario_gains(sc)


@pytest.fixture(scope="module")
def over_set(paper):
    sc, uset, gains = paper
    return bounds_over_set(sc, uset, gains, points=3, samples=SAMPLES, search=4)


def test_each_bound_is_what_the_bounds_are_at_the_point_it_names(paper, over_set):
    sc, _, gains = paper
    for name in BOUND_NAMES:
        b = over_set.bounds[name]
        est, _, _ = scenario_bounds(sc.with_overrides(b.at), gains, samples=SAMPLES)
        assert getattr(est, name) == pytest.approx(b.value, rel=1e-9), name


def test_a_bound_is_at_least_its_sampled_maximum_and_says_how(over_set):
    for name in BOUND_NAMES:
        b = over_set.bounds[name]
        assert b.value >= b.sampled > 0
        assert b.raised_by >= 0
        assert "points of the set" in b.how or "points evaluated" in b.how
    assert over_set.points == 4 and over_set.n1 == 1 and over_set.m == 1
    assert 0 <= over_set.evaluations <= 8  # the search budget: 4 per searched bound


def test_the_set_bound_covers_the_plant_of_the_scenario_itself(paper, over_set):
    sc, uset, gains = paper
    centre = uset.overrides(uset.centre())
    est, _, _ = scenario_bounds(sc.with_overrides(centre), gains, samples=SAMPLES)
    assert over_set["k_bar"] >= est.k_bar and over_set["d3_bar"] >= est.d3_bar


def test_a_set_of_one_plant_gives_that_plants_bounds(paper):
    sc, _, gains = paper
    one = sc.with_overrides({"uncertainty_set.ranges": {"plant.link_lengths.joint2": [0.94, 0.94]}})
    b = bounds_over_set(
        one, one.uncertainty_set.resolve(one), gains, points=2, samples=SAMPLES, search=3
    )
    est, _, _ = scenario_bounds(
        sc.with_overrides({"plant.link_lengths.joint2": 0.94}), gains, samples=SAMPLES
    )
    for name in BOUND_NAMES:
        assert b[name] == pytest.approx(getattr(est, name), rel=1e-12)
        assert b.bounds[name].raised_by == 0.0


def test_widening_raises_every_bound_by_at_least_its_factor(paper, over_set):
    sc, _, gains = paper
    case = over_set.bounds["k_bar"].at
    wide = widen_at(over_set, sc, [case], gains, factor=1.5)
    for name in BOUND_NAMES:
        assert wide[name] >= 1.5 * over_set[name] * (1 - 1e-12)
        assert "widened" in wide.bounds[name].how
    assert "widened at 1 failed case(s)" in wide.notes
    again = SetBounds.from_dict(wide.to_dict())
    assert again.to_dict() == wide.to_dict()
    assert np.isfinite(again["k_bar"])
