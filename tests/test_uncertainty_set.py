"""The [uncertainty_set] part: its checks, its three sampling rules, its resolution on a
scenario, and the sweep cases it makes (``--set-from uncertainty_set``)."""

import numpy as np
import pytest

from holoforce.exceptions import ScenarioError
from holoforce.scenario import load_scenario
from holoforce.scenario.uncertainty_set import UncertaintySetSpec
from holoforce.sweep.spec import PointSpec, SweepSpecError
from holoforce.sweep.sweep import spec_from_set

RANGES = {"plant.friction.viscous": [0.1, 0.3], "plant.friction.coulomb": [0.3, 0.7]}


def _set(sampling="lhs", size=16, seed=0, ranges=RANGES):
    spec = UncertaintySetSpec.from_table(
        {"ranges": ranges, "sampling": sampling, "size": size, "seed": seed},
        source="t.toml",
        prefix="uncertainty_set.",
    )
    return spec.resolve(load_scenario("paper_two_link"))


def test_lhs_has_one_point_per_stratum_in_each_range():
    u = _set("lhs", size=20)
    pts = u.points()
    assert pts.shape == (20, 2)
    for j in range(2):
        strata = np.floor((pts[:, j] - u.low[j]) / (u.high[j] - u.low[j]) * 20).astype(int)
        assert sorted(strata) == list(range(20))


def test_lhs_and_random_depend_on_the_seed_and_only_on_it():
    for rule in ("lhs", "random"):
        a, b, c = (
            _set(rule, seed=1).points(),
            _set(rule, seed=1).points(),
            _set(rule, seed=2).points(),
        )
        np.testing.assert_array_equal(a, b)
        assert not np.allclose(a, c)
        assert np.all(a >= [0.1, 0.3]) and np.all(a <= [0.3, 0.7])


def test_grid_is_the_product_of_evenly_spaced_points_with_both_ends():
    u = _set("grid", size=9)
    pts = u.points()
    assert pts.shape == (9, 2)
    np.testing.assert_allclose(sorted(set(pts[:, 0])), [0.1, 0.2, 0.3])
    np.testing.assert_allclose(pts[1], [0.1, 0.5])  # the last range varies fastest
    assert _set("grid", size=10).points().shape == (16, 2)  # ⌈10^(1/2)⌉ = 4 per range


def test_overrides_name_the_resolved_keys():
    u = _set()
    over = u.overrides(u.points()[0])
    assert set(over) == set(RANGES)


def test_an_alias_of_sweep_aliases_is_resolved():
    u = _set(ranges={"plant.l1": [0.93, 0.97]})
    assert u.keys == ("plant.link_lengths.joint2",) and u.names == ("plant.l1",)


@pytest.mark.parametrize(
    ("ranges", "words"),
    [
        ({"plant.friction.viscous": [0.3, 0.1]}, "lo ≤ hi"),
        ({"plant.friction.viscous": [0.1]}, "[lo, hi]"),
        ({"plant.friction.viscous": ["a", 1]}, "[lo, hi]"),
        ({"sweep.max_cases": [1, 2]}, "cannot be varied"),
        ({"plant..viscous": [0, 1]}, "dotted scenario key"),
    ],
)
def test_a_bad_range_is_refused_where_it_is_read(ranges, words):
    with pytest.raises(ScenarioError, match=r"uncertainty_set\.ranges") as info:
        UncertaintySetSpec.from_table({"ranges": ranges}, "t.toml", "uncertainty_set.")
    assert words in str(info.value)


def test_an_unknown_rule_lists_the_valid_ones():
    with pytest.raises(ScenarioError, match="lhs"):
        UncertaintySetSpec.from_table({"sampling": "sobol"}, "t.toml", "uncertainty_set.")


def test_an_unknown_key_names_it_and_the_valid_keys():
    with pytest.raises(ScenarioError) as info:
        _set(ranges={"plant.frictoin.viscous": [0.1, 0.3]})
    text = str(info.value)
    assert "plant.frictoin" in text and "friction" in text and "valid keys" in text


def test_a_key_that_holds_no_number_is_refused():
    with pytest.raises(ScenarioError, match="not a number"):
        _set(ranges={"plant.friction.model": [0, 1]})


def test_a_scenario_without_a_set_says_how_to_add_one():
    sc = load_scenario("paper_two_link", overrides={"uncertainty_set.ranges": {}})
    with pytest.raises(ScenarioError, match=r"no uncertainty set"):
        sc.uncertainty_set.resolve(sc)


def test_the_set_survives_to_table_and_overrides():
    sc = load_scenario("paper_two_link")
    again = sc.with_overrides({"plant.friction.viscous": 0.25})
    assert again.uncertainty_set == sc.uncertainty_set
    assert again.to_table()["uncertainty_set"]["size"] == sc.uncertainty_set.size


def test_spec_from_set_makes_the_sets_points_as_cases():
    spec = spec_from_set("paper_two_link", size=5, seed=3)
    sc = load_scenario("paper_two_link")
    pts = sc.uncertainty_set.resolve(sc).points(5, 3)
    assert isinstance(spec, PointSpec) and len(spec) == 5
    for i, case in enumerate(spec.cases()):
        assert [case.overrides[k] for k in spec.keys] == pytest.approx(list(pts[i]))
        assert "simulation.seed" in case.overrides
    assert spec.to_dict()["points"]["seed"] == 3


def test_point_spec_checks_its_table():
    with pytest.raises(SweepSpecError, match="2 columns"):
        PointSpec(["a.b", "c.d"], np.zeros((3, 3)))


def test_spec_from_set_refuses_an_unknown_table():
    with pytest.raises(ScenarioError, match="uncertainty_set"):
        spec_from_set("paper_two_link", "ranges")
