"""The build cache of a sweep's worker (holoforce.simulation.build_cache): a piece is reused
exactly when the scenario sections it reads are those of the last build, and a build that
reuses pieces runs as one that makes everything."""

from pathlib import Path

import numpy as np
import pytest

from holoforce.exceptions import ScenarioError
from holoforce.scenario import load_scenario
from holoforce.simulation import build_simulation
from holoforce.simulation.build_cache import BuildCache

PAPER = Path(__file__).resolve().parents[1] / "examples" / "paper_two_link.toml"
SHORT = {"simulation.duration": 0.05, "simulation.transient": 0.0}


def test_a_piece_is_reused_for_an_equal_key_and_made_for_another():
    cache, made = BuildCache(), []

    def make(value):
        return lambda: made.append(value) or value

    assert cache.get("p", (1, "a"), make("first")) == "first"
    assert cache.get("p", (1, "a"), make("again")) == "first"  # equal key: reused
    assert cache.get("p", (2, "a"), make("second")) == "second"  # another key: made
    assert cache.get("p", (1, "a"), make("third")) == "third"  # one slot: the last key only
    assert cache.get("q", (1, "a"), make("other piece")) == "other piece"
    assert made == ["first", "second", "third", "other piece"]
    assert cache.hits == {"p": 1} and cache.misses == {"p": 3, "q": 1}


def test_a_piece_that_fails_to_be_made_is_not_kept_and_an_uncomparable_key_is_a_miss():
    cache = BuildCache()
    cache.get("p", 1, lambda: "kept")

    def fails():
        raise ValueError("no")

    with pytest.raises(ValueError):
        cache.get("p", 2, fails)
    assert cache.get("p", 1, lambda: "made") == "kept"  # the slot as it was
    arrays = (np.zeros(2),)
    cache.get("a", arrays, lambda: 1)
    assert cache.get("a", (np.zeros(2),), lambda: 2) == 2  # == of arrays is no answer: made


def _builds(cache, overrides):
    base = load_scenario(PAPER)
    return [build_simulation(base, overrides={**SHORT, **o}, cache=cache) for o in overrides]


@pytest.mark.parametrize(
    ("varied", "reused", "made"),
    [
        ("plant.link_lengths.joint2", {"robot", "desired_check"}, {"true_robot"}),
        ("controller.gains.K", {"robot", "true_robot", "desired_check"}, set()),
        ("desired.lambda.offset", {"robot", "true_robot"}, {"desired_check"}),
        ("constraint.overrides.uncertainty.motion.amplitude", {"robot", "true_robot"},
         {"desired_check"}),
        ("robot.parameterization.kappa", set(), {"robot", "true_robot", "desired_check"}),
    ],
)  # fmt: skip
def test_a_varied_key_remakes_exactly_the_pieces_that_read_it(varied, reused, made):
    base = load_scenario(PAPER).get(varied)
    values = [base * 0.99, base * 1.01, base * 1.02] if base else [0.01, 0.02, 0.03]
    cache = BuildCache()
    sims = _builds(cache, [{varied: v} for v in values])
    assert set(cache.hits) == reused and all(cache.hits[p] == 2 for p in reused)
    assert {p for p, n in cache.misses.items() if n == 3} == made
    robots = {id(sim.robot) for sim in sims}
    assert len(robots) == (1 if "robot" in reused else 3)


def test_a_build_that_reuses_pieces_runs_as_one_that_makes_everything():
    cases = [{"plant.link_lengths.joint2": v, "controller.gains.K": k}
             for v, k in ((0.95, 20.0), (0.97, 20.0), (0.97, 25.0))]  # fmt: skip
    cache = BuildCache()
    for case, sim in zip(cases, _builds(cache, cases), strict=True):
        reused = sim.run()
        fresh = build_simulation(PAPER, overrides={**SHORT, **case}).run()
        for name in ("q", "dq", "lam", "tau", "theta_hat"):
            np.testing.assert_array_equal(getattr(reused, name), getattr(fresh, name))
        assert reused.meta["true_robot_source"] == fresh.meta["true_robot_source"]
    assert cache.hits["robot"] == 2 and cache.hits["true_robot"] == 1


def test_a_desired_motion_that_leaves_the_region_is_refused_after_one_that_passed():
    # q1d = 1.2 + 0.5 sin t passes π/2 (no q2 on the wall) at 0.84 s: fine for 0.8 s only
    leaves = {"kind": "sinusoid", "offset": 1.2, "amplitude": 0.5, "omega": 1.0}
    base, cache = load_scenario(PAPER), BuildCache()
    build_simulation(base, {"desired.q1": leaves, "simulation.duration": 0.8}, cache=cache)
    with pytest.raises(ScenarioError, match=r"desired.q1.*leaves the feasible region"):
        build_simulation(base, {"desired.q1": leaves, "simulation.duration": 2.0}, cache=cache)
    with pytest.raises(ScenarioError, match=r"leaves the feasible region"):  # not kept
        build_simulation(base, {"desired.q1": leaves, "simulation.duration": 2.0}, cache=cache)
