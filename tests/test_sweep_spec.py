"""Sweep specifications: --vary parsing, grids, random samples, seeds, aliases."""

import math

import numpy as np
import pytest

from holoforce.exceptions import ScenarioError
from holoforce.sweep.spec import (
    Choice,
    Range,
    SweepSpec,
    SweepSpecError,
    case_seed,
    format_value,
    parse_assignment,
    parse_axis,
    parse_value,
    resolve_key,
    split_top_level,
)

# --- parsing ------------------------------------------------------------------------------


def test_a_range_is_an_evenly_spaced_grid():
    axis = parse_axis("plant.l1=0.95:1.05:11")
    assert isinstance(axis, Range)
    assert axis.key == "plant.l1"
    values = axis.grid()
    assert len(values) == 11
    assert values[0] == 0.95 and values[-1] == 1.05
    assert np.allclose(np.diff(values), 0.01, rtol=0, atol=1e-15)
    assert all(type(v) is float for v in values)
    assert axis.numeric


def test_an_integer_range_with_an_integer_step_stays_integer():
    assert parse_axis("simulation.seed=1:5:5").grid() == [1, 2, 3, 4, 5]
    assert parse_axis("k=0:10:3").grid() == [0, 5, 10]
    assert all(type(v) is int for v in parse_axis("k=0:10:3").grid())
    assert parse_axis("k=0:1:3").grid() == [0.0, 0.5, 1.0]


def test_one_point_range():
    assert parse_axis("a=2.5:2.5:1").grid() == [2.5]
    with pytest.raises(SweepSpecError, match="one point"):
        parse_axis("a=1:2:1")


def test_a_list_takes_toml_literals_and_bare_words():
    axis = parse_axis('c.k=0.5, 3,true,rk4,"a,b",[1.0, 2.0]')
    assert isinstance(axis, Choice)
    assert axis.grid() == [0.5, 3, True, "rk4", "a,b", [1.0, 2.0]]
    assert not axis.numeric
    assert parse_axis("c.k=1,2.5").numeric
    assert parse_axis("c.k=7").grid() == [7]  # one value fixes the parameter


def test_split_top_level_respects_brackets_and_quotes():
    assert split_top_level('1,[2,3],"x,y",{a=1,b=2}') == ["1", "[2,3]", '"x,y"', "{a=1,b=2}"]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("plant.l1", "KEY=lo:hi:n"),
        ("=1:2:3", "KEY=lo:hi:n"),
        ("plant.l1=", "KEY=lo:hi:n"),
        ("plant.l1=2:1:3", "hi < lo"),
        ("plant.l1=1:2:0", "≥ 1"),
        ("plant.l1=1:2:2.5", "integer"),
        ("plant.l1=a:2:3", "numbers"),
        ("plant.l1=1:2:3:4", "lo:hi:n"),
        ("plant..l1=1:2:3", "bad parameter key"),
        ("plant.l1=inf:2:3", "finite"),
    ],
)
def test_bad_vary_texts_are_clear_errors(text, message):
    with pytest.raises(SweepSpecError, match=message):
        parse_axis(text)


def test_spec_errors_are_scenario_errors():
    assert issubclass(SweepSpecError, ScenarioError)


def test_a_range_without_a_count_only_works_for_samples():
    axis = parse_axis("plant.l1=0.9:1.1")
    with pytest.raises(SweepSpecError, match="number of points"):
        SweepSpec([axis]).cases()
    cases = SweepSpec([axis], samples=20, seed=3).cases()
    assert all(0.9 <= c.params["plant.l1"] <= 1.1 for c in cases)


def test_parse_assignment():
    assert parse_assignment("simulation.duration=0.5") == ("simulation.duration", 0.5)
    with pytest.raises(SweepSpecError, match="KEY=VALUE"):
        parse_assignment("simulation.duration")


def test_values_round_trip_exactly_through_their_text():
    rng = np.random.default_rng(0)
    values = [*rng.normal(size=50).tolist(), *(10.0 ** rng.uniform(-12, 12, size=50)).tolist()]
    values += [
        0.1 + 0.2,
        -0.0,
        1e-300,
        1e16,
        math.inf,
        3,
        True,
        False,
        "rk4",
        "a b",
        "1.5",
        "true",
        [1.5, 2],
    ]
    for v in values:
        back = parse_value(format_value(v))
        assert back == v and type(back) is type(v), (v, format_value(v), back)
    assert format_value(np.float64(0.1)) == "0.1"
    assert math.copysign(1, parse_value(format_value(-0.0))) == -1


# --- cases --------------------------------------------------------------------------------


def test_a_grid_is_the_cartesian_product_last_axis_fastest():
    spec = SweepSpec([parse_axis("a=1,2"), parse_axis("b=0:1:3")])
    cases = spec.cases()
    assert len(spec) == len(cases) == 6
    assert [c.index for c in cases] == list(range(6))
    assert [(c.params["a"], c.params["b"]) for c in cases] == [
        (1, 0.0),
        (1, 0.5),
        (1, 1.0),
        (2, 0.0),
        (2, 0.5),
        (2, 1.0),
    ]


def test_every_case_has_its_own_deterministic_seed_in_its_overrides():
    spec = SweepSpec([parse_axis("a=0:1:50")], seed=7)
    cases = spec.cases()
    seeds = [c.seed for c in cases]
    assert len(set(seeds)) == len(seeds)
    assert seeds == [case_seed(7, i) for i in range(50)]
    assert all(c.overrides["simulation.seed"] == c.seed for c in cases)
    assert seeds != [c.seed for c in SweepSpec([parse_axis("a=0:1:50")], seed=8).cases()]
    assert seeds == [c.seed for c in SweepSpec([parse_axis("a=0:1:50")], seed=7).cases()]


def test_common_seed_fixed_seed_and_no_seed_key():
    axis = parse_axis("a=0:1:4")
    assert {c.seed for c in SweepSpec([axis], seed=5, common_seed=True).cases()} == {5}
    fixed = SweepSpec([axis], seed=5, fixed={"simulation.seed": 11}).cases()
    assert {c.overrides["simulation.seed"] for c in fixed} == {11} == {c.seed for c in fixed}
    varied = SweepSpec([parse_axis("simulation.seed=1,2")]).cases()
    assert [c.seed for c in varied] == [1, 2]
    none = SweepSpec([axis], seed_key=None).cases()
    assert all("simulation.seed" not in c.overrides for c in none)


def test_random_samples_are_uniform_reproducible_and_nested():
    axes = [parse_axis("a=-1:3"), parse_axis("b=x,y,z")]
    big = SweepSpec(axes, samples=400, seed=1).cases()
    a = np.array([c.params["a"] for c in big])
    assert a.min() >= -1 and a.max() <= 3
    # Uniform on [-1, 3]: mean 1, variance 16/12; 400 samples: 5-sigma bands.
    assert abs(a.mean() - 1) < 5 * math.sqrt(16 / 12 / 400)
    assert {c.params["b"] for c in big} == {"x", "y", "z"}
    small = SweepSpec(axes, samples=10, seed=1).cases()
    assert [c.params for c in small] == [c.params for c in big[:10]]
    other = SweepSpec(axes, samples=10, seed=2).cases()
    assert [c.params for c in other] != [c.params for c in small]


def test_aliases_map_names_to_scenario_keys():
    aliases = {"plant.l1": "plant.robot.link_lengths.l1", "l1": "plant.l1"}
    spec = SweepSpec(
        [parse_axis("l1=0.9,1.0")], aliases=aliases, fixed={"simulation.duration": 0.5}
    )
    case = spec.cases()[1]
    assert case.params == {"l1": 1.0}
    assert case.overrides["plant.robot.link_lengths.l1"] == 1.0
    assert case.overrides["simulation.duration"] == 0.5
    assert "l1" not in case.overrides and "plant.l1" not in case.overrides
    assert resolve_key("other.key", aliases) == "other.key"


def test_bad_sweeps_are_rejected():
    with pytest.raises(SweepSpecError, match="at least one"):
        SweepSpec([])
    with pytest.raises(SweepSpecError, match="twice"):
        SweepSpec([parse_axis("l1=1,2"), parse_axis("plant.l1=3,4")], aliases={"l1": "plant.l1"})
    with pytest.raises(SweepSpecError, match="both varied and fixed"):
        SweepSpec([parse_axis("a=1,2")], fixed={"a": 3})
    with pytest.raises(SweepSpecError, match="loop"):
        SweepSpec([parse_axis("a=1,2")], aliases={"a": "b", "b": "a"})
    with pytest.raises(SweepSpecError, match="samples"):
        SweepSpec([parse_axis("a=1,2")], samples=0)
    with pytest.raises(SweepSpecError, match="seed"):
        SweepSpec([parse_axis("a=1,2")], seed=-1)
    with pytest.raises(SweepSpecError, match="aliases"):
        SweepSpec([parse_axis("a=1,2")], aliases={"a": 3})


def test_the_description_identifies_the_cases():
    one = SweepSpec([parse_axis("a=0:1:3")], seed=2).to_dict()
    assert one == SweepSpec([parse_axis("a=0:1:3")], seed=2).to_dict()
    assert one != SweepSpec([parse_axis("a=0:1:4")], seed=2).to_dict()
    assert one != SweepSpec([parse_axis("a=0:1:3")], seed=3).to_dict()


# --- lazy cases ---------------------------------------------------------------------------


def test_a_range_point_is_numpy_linspace_within_a_few_ulps():
    from holoforce.sweep.spec import DECIMAL_ULPS, linspace_at

    rng = np.random.default_rng(0)
    for n in (2, 3, 7, 11, 1000):
        lo, hi = sorted(rng.normal(size=2) * 10)
        ref = np.linspace(lo, hi, n)
        got = np.array([linspace_at(lo, hi, n, i) for i in range(n)])
        assert np.all(np.abs(got - ref) <= DECIMAL_ULPS * np.spacing(np.abs(ref)))
    grid = Range("a", 0.9, 1.0, 11).grid()
    assert np.all(np.abs(np.array(grid) - np.linspace(0.9, 1.0, 11)) <= 4 * np.spacing(1.0))


def test_a_grid_point_is_the_decimal_the_grid_names_and_prints_short():
    """0.2:0.21:6 has the point 0.204, not 0.20400000000000001 (#28: rerun commands)."""
    from holoforce.sweep.spec import format_value, shortest_decimal

    assert repr(float(np.linspace(0.2, 0.21, 6)[2])) == "0.20400000000000001"  # numpy's rounding
    assert Range("a", 0.2, 0.21, 6).grid()[2] == 0.204
    printed = [format_value(x) for x in Range("b", 0.1, 0.3, 11).grid()]
    assert printed == [f"{0.1 + 0.02 * k:.2f}".rstrip("0") for k in range(11)]
    assert shortest_decimal(0.1 + 0.2) == 0.3  # 1 ulp away: the decimal
    assert shortest_decimal(1 / 3) == 1 / 3  # no short decimal near: unchanged
    assert shortest_decimal(0.0) == 0.0 and math.isnan(shortest_decimal(float("nan")))


def test_a_billion_point_axis_makes_its_cases_without_building_them():
    import time
    import tracemalloc

    tracemalloc.start()
    start = time.perf_counter()
    spec = SweepSpec([parse_axis("plant.l1=0.9:1.0:1000000000"), parse_axis("b=1,2")])
    cases = spec.cases()
    first, last = cases[0], cases[-1]
    some = [case for _, case in zip(range(5), cases, strict=False)]
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert time.perf_counter() - start < 1.0 and peak < 10e6
    assert len(cases) == len(spec) == 2_000_000_000
    assert first.params == {"plant.l1": 0.9, "b": 1} and last.params == {"plant.l1": 1.0, "b": 2}
    assert [c.index for c in some] == [0, 1, 2, 3, 4] and some[1].params["b"] == 2
    assert cases[3].params["plant.l1"] == 1 * ((1.0 - 0.9) / 999_999_999) + 0.9  # linspace's


def test_a_lazy_case_is_the_case_of_the_full_list():
    spec = SweepSpec([parse_axis("a=0:1:4"), parse_axis("b=x,y,z")], seed=2)
    listed = list(spec.cases())
    assert [spec.case(i) for i in range(len(spec))] == listed
    assert listed[5].params == {"a": 1 / 3, "b": "z"}
    random = SweepSpec([parse_axis("a=0:1")], samples=10**12, seed=2)
    assert random.cases()[7] == SweepSpec([parse_axis("a=0:1")], samples=8, seed=2).cases()[7]
    with pytest.raises(IndexError):
        spec.case(len(spec))
