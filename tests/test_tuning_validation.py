"""Validation: a certificate's claims checked on a held-out sample of the set (another seed).

On the paper example: tune over a small sample of its [uncertainty_set], then, at points the
tuning never saw, (a) the bounds estimated there are within the certified k̄, d̄3 (the tuned
gains satisfy (14)–(16) there with margin), (b) the tuned gains run without divergence and with
the L2 criterion (6)/(24) holding along every run; (c) the paper's own gains violate (14) and
(15) on the certified bounds. About a minute on one quiet core.
"""

import pytest

from holoforce.control import check_conditions
from holoforce.scenario import load_scenario
from holoforce.sweep.engines import SerialEngine
from holoforce.tuning import tune, verify
from holoforce.tuning.bounds import scenario_bounds
from holoforce.tuning.tune import scenario_gains

pytestmark = pytest.mark.validation

HELD_OUT_SEED = 101


@pytest.fixture(scope="module")
def certified(tmp_path_factory):
    out = tmp_path_factory.mktemp("cert")
    cert = tune(
        "paper_two_link",
        out,
        size=12,
        seed=0,
        bound_points=6,
        bound_samples=50,
        search=8,
        gammas=[0.5, 1.0, 2.0],
        engine=SerialEngine(),
        plots=False,
        log=None,
    )
    return cert, out


def test_the_tuned_gains_satisfy_the_conditions_with_margin_and_the_papers_do_not(certified):
    cert, _ = certified
    assert cert.lmi["conditions_hold"] and cert.lmi["min_eig"] >= 1.0 - 1e-9
    assert all(c["lhs"] - c["rhs"] >= 1.0 - 1e-9 for c in cert.lmi["conditions"])
    paper = {c["name"]: c["holds"] for c in cert.lmi["reference_conditions"]}
    assert paper == {"(14)": False, "(15)": False, "(16)": True}


def test_the_bounds_at_held_out_points_are_within_the_certified_ones(certified):
    cert, _ = certified
    sc = load_scenario("paper_two_link")
    uset = sc.uncertainty_set.resolve(sc)
    gains = scenario_gains(sc)
    tuned = gains.replace(**{k: cert.gains[k] for k in ("K", "Pm", "Lambda_f")})
    for point in uset.points(6, HELD_OUT_SEED):
        est, n1, m = scenario_bounds(sc.with_overrides(uset.overrides(point)), gains, samples=50)
        assert est.k_bar <= cert.bounds["k_bar"] and est.d3_bar <= cert.bounds["d3_bar"]
        assert all(c.holds for c in check_conditions(tuned, est.k_bar, est.d3_bar, n1, m))


def test_the_tuned_gains_run_and_keep_the_criterion_on_held_out_cases(certified, tmp_path):
    cert, _ = certified
    held = verify(
        "paper_two_link",
        cert.gains,
        tmp_path / "held",
        label="held-out",
        size=12,
        seed=HELD_OUT_SEED,
        engine=SerialEngine(),
    )
    assert held.cases == 12
    assert held.passed, [f.reason for f in held.failures]
    assert min(held.values["l2_margin"]) >= 0
