"""The certificate: a JSON round trip, its words, its figures, written atomically."""

import json

import pytest

from holoforce.exceptions import OutputPathError
from holoforce.tuning.bounds import SetBound, SetBounds
from holoforce.tuning.certificate import GUARANTEE, Certificate
from holoforce.tuning.frontier import Pick, TradePoint
from holoforce.tuning.verify import METRICS, Failure, Verification


def _verification(label, k, failures=()):
    worst = {
        name: {"value": 1.0 + k, "case": 0, "command": f"holoforce run s.toml # {name}"}
        for name in METRICS
    }
    return Verification(
        label,
        {"K": k, "Pm": 5.0, "Lambda_f": 10.0, "gamma": 2.0},
        4,
        7,
        "/tmp/x",
        worst,
        list(failures),
        {n: [1.0, 2.0] for n in METRICS},
    )


def _certificate(failures=()):
    b = {
        n: SetBound(n, 2.0, 1.5, {"plant.friction.viscous": 0.3}, "sampled then searched")
        for n in ("k_bar", "d3_bar", "d4_bar", "delta")
    }
    cond = {"name": "(14)", "expression": "λmin(K) > k̄", "lhs": 4.0, "rhs": 2.0, "holds": True}
    return Certificate(
        scenario="/x/s.toml",
        uncertainty_set={
            "ranges": {"plant.friction.viscous": [0.1, 0.3]},
            "keys": ["a"],
            "sampling": "lhs",
            "size": 4,
            "seed": 7,
        },
        bounds=SetBounds(b, 9, 50, 12, 1, 1, ("a note",)),
        givens={"Lambda_m": 10.0, "kf": 20.0, "rho4": 5.0, "margin": 1.0, "Q": None},
        gains={"K": 7.0, "Pm": 5.0, "Lambda_f": 10.0, "gamma": 2.0},
        lmi={
            "min_eig": 1.0,
            "block_min_eigs": [1.0, 1.0, 1.0, 1.0],
            "certified_gamma": 2.2,
            "conditions": [cond],
            "reference_conditions": [dict(cond, holds=False)],
            "conditions_hold": True,
            "also_needed": ["km ≥ sup d4"],
            "reference_run": {"peak_tau": 3.0},
        },
        curve=[
            TradePoint(1.0, dict(K=4.0, Pm=5.0, Lambda_f=7.0), 1.0, 4.0, 16.0, {"peak_tau": 2.0}),
            TradePoint(2.0, dict(K=7.0, Pm=5.2, Lambda_f=10.0), 1.0, 7.0, 22.2, {"peak_tau": 2.5}),
        ],
        pick=Pick(1, "torque", "the largest γ whose run's peak τ ≤ 3"),
        tuned=_verification("tuned", 7.0, failures),
        reference=_verification("scenario", 20.0),
        iterations=[{"iteration": 0, "summary": "iteration 0: 0 of 4 failed"}],
        timings={"bounds": 1.0},
    )


def test_the_json_round_trip_keeps_everything(tmp_path):
    cert = _certificate()
    cert.write(tmp_path, plots=False)
    again = Certificate.load(tmp_path)
    assert again.to_dict() == cert.to_dict()
    data = json.loads((tmp_path / "certificate.json").read_text())
    assert data["passed"] is True and data["guarantee"] == GUARANTEE
    assert data["bounds"]["bounds"]["k_bar"]["raised_by"] == pytest.approx(2.0 / 1.5 - 1)


def test_a_failure_makes_the_certificate_not_pass_and_is_listed(tmp_path):
    f = Failure(3, "diverged", "diverged: DivergenceError (at t = 1.5 s)", {"a": 0.2}, "cmd 3")
    cert = _certificate([f])
    assert not cert.passed
    text = cert.markdown()
    assert "NOT PASSED" in text and "case 3: diverged" in text and "`cmd 3`" in text
    assert Certificate.from_dict(cert.to_dict()).tuned.failures == [f]


def test_the_words_hold_the_bounds_margins_pick_and_rerun_commands():
    text = _certificate().markdown()
    for words in (
        "sampled then searched",
        "33.3 %",
        "certified γ = 2.2",
        "(pick)",
        "rule `torque`",
        "holoforce run s.toml # peak_tau",
        GUARANTEE,
        "VIOLATED",
        "km ≥ sup d4",
        "`plant.friction.viscous` | 0.1 | 0.3",
    ):
        assert words in text, words


def test_the_figures_are_written_and_nothing_is_left_half_written(tmp_path):
    _certificate().write(tmp_path)
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["certificate.json", "certificate.md", "tradeoff.png", "worst_cases.png"]
    assert (tmp_path / "tradeoff.png").read_bytes()[:4] == b"\x89PNG"


def test_a_file_that_is_not_a_certificate_is_refused(tmp_path):
    (tmp_path / "c.json").write_text('{"schema": "other"}')
    with pytest.raises(OutputPathError, match="not a holoforce certificate"):
        Certificate.load(tmp_path / "c.json")
    with pytest.raises(OutputPathError, match="cannot read"):
        Certificate.load(tmp_path / "none.json")
