"""The tuning's steps before a sweep: the probes of the set, their horizon, the curve's runs."""

import itertools
import math

import numpy as np
import pytest

from holoforce.scenario import load_scenario, scenario_path
from holoforce.sweep.engines import SerialEngine
from holoforce.tuning.tune import (
    OneRun,
    diverged_early,
    probe_overrides,
    probe_points,
    run_metrics,
    runs_metrics,
)
from holoforce.tuning.verify import EARLY


@pytest.fixture(scope="module")
def paper_set():
    sc = load_scenario("paper_two_link")
    return sc, sc.uncertainty_set.resolve(sc)


def test_the_probes_are_the_centre_and_every_corner_of_the_set(paper_set):
    _, uset = paper_set
    points = probe_points(uset)
    assert len(points) == 1 + 2**uset.dim
    lows, highs = uset.scale(np.zeros((1, uset.dim)))[0], uset.scale(np.ones((1, uset.dim)))[0]
    keys = list(points[0])
    assert [points[0][k] for k in keys] == pytest.approx(list((lows + highs) / 2))
    corners = {tuple(p[k] for k in keys) for p in points[1:]}
    assert corners == set(itertools.product(*zip(lows, highs, strict=True)))


def test_beyond_the_limit_the_probes_are_a_sample_inside_the_set(paper_set):
    _, uset = paper_set
    points = probe_points(uset, limit=8)  # 2^5 corners > 8
    assert len(points) == 1 + 8
    lows, highs = uset.scale(np.zeros((1, uset.dim)))[0], uset.scale(np.ones((1, uset.dim)))[0]
    for p in points:
        values = np.array(list(p.values()))
        assert np.all(values >= lows - 1e-12) and np.all(values <= highs + 1e-12)


def test_the_probe_horizon_is_the_first_early_part_in_whole_steps(paper_set):
    sc, _ = paper_set
    sim = sc.simulation
    over = probe_overrides(sim)
    steps = over["simulation.duration"] / sim.step
    assert steps == pytest.approx(round(steps)) and steps >= 1
    assert over["simulation.duration"] == pytest.approx(EARLY * sim.duration, abs=sim.step)
    assert over["simulation.transient"] == 0.0


def test_an_early_divergence_is_within_the_early_part_only():
    assert diverged_early({"diverged_at": EARLY * 10.0}, 10.0)
    assert not diverged_early({"diverged_at": 2 * EARLY * 10.0}, 10.0)
    assert not diverged_early({"peak_tau": 1.0}, 10.0)


def test_the_runs_come_back_in_the_order_of_their_cases():
    path = scenario_path("paper_two_link")
    short = {"simulation.duration": 0.05}
    cases = [{"controller.gains.K": k} for k in (5.0, 40.0, 20.0)]
    got = runs_metrics(OneRun(path, short), cases, SerialEngine())
    alone = [run_metrics(path, {**short, **c}) for c in cases]
    assert got == alone
    assert all(math.isfinite(r["peak_tau"]) for r in got)
    assert len({r["peak_tau"] for r in got}) == 3  # each case its own gains


def _point(gamma, peak_tau, diverged_at=None):
    from holoforce.tuning.frontier import TradePoint

    run = {"peak_tau": peak_tau, **({"diverged_at": diverged_at} if diverged_at else {})}
    designed = {"K": 10 * gamma, "Pm": 1.0, "Lambda_f": 1.0}
    return TradePoint(gamma, designed, 1.0, 10 * gamma, 12 * gamma, run)


def test_the_pick_leaves_out_the_points_that_do_not_integrate_at_the_step():
    from holoforce.tuning.tune import _pick_integrable

    curve = [_point(0.5, 10.0), _point(1.0, 11.0), _point(2.0, 12.0), _point(4.0, 13.0)]
    probed = []

    def probe(point):  # γ = 4 diverges at a corner of the set
        probed.append(point.gamma)
        return "diverged in 1 of 3 probes" if point.gamma > 2 else None

    chosen, point = _pick_integrable(curve, "torque", 0.25, 20.0, 1.0, 10.0, probe, lambda *a: 0)
    assert point.gamma == 2.0 and chosen.index == 2 and probed == [4.0, 2.0]
    assert "among the points that integrate at the step" in chosen.reason


def test_a_point_whose_own_run_diverged_early_is_not_probed_and_none_left_is_none():
    from holoforce.tuning.tune import _pick_integrable

    curve = [_point(0.5, math.inf, 0.0015), _point(1.0, math.inf, 0.002)]
    probed = []
    found = _pick_integrable(curve, "torque", 0.25, 20.0, 1.0, 10.0, probed.append, lambda *a: 0)
    assert found is None and probed == []


def test_a_pick_that_integrates_keeps_the_rules_reason():
    from holoforce.tuning.tune import _pick_integrable

    curve = [_point(0.5, 10.0), _point(1.0, 30.0)]
    chosen, point = _pick_integrable(curve, "torque", 0.25, 20.0, 1.0, 10.0, lambda p: None, print)
    assert point.gamma == 0.5 and "among" not in chosen.reason
