"""``holoforce tune``: its refusals (exit 2), and a whole tiny tuning written into a copy."""

import json
import shutil
import tomllib
from pathlib import Path

import pytest

from holoforce.cli import main

PAPER = Path(__file__).resolve().parents[1] / "examples" / "paper_two_link.toml"


def test_write_refuses_an_installed_example(capsys):
    assert main(["tune", "paper_two_link", "--write"]) == 2
    assert "copy it" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("gammas", "words"), [("1,x", "numbers separated by commas"), ("1,-2", "must be > 0")]
)
def test_bad_gammas_are_refused(gammas, words, tmp_path, capsys):
    assert main(["tune", "paper_two_link", "--gammas", gammas, "--out", str(tmp_path)]) == 2
    assert words in capsys.readouterr().err


def test_a_scenario_without_a_set_is_refused_with_how_to_add_one(tmp_path, capsys):
    args = ["tune", "paper_two_link", "--set", "uncertainty_set.ranges={}", "--out", str(tmp_path)]
    assert main(args) == 2
    assert "no uncertainty set" in capsys.readouterr().err


def test_a_tiny_tuning_writes_its_certificate_and_the_gains(tmp_path, capsys):
    path = tmp_path / "paper.toml"
    shutil.copy(PAPER, path)
    out = tmp_path / "cert"
    args = ["tune", str(path), "--out", str(out), "--samples", "2", "--bound-points", "2"]
    args += ["--bound-samples", "10", "--search", "2", "--gammas", "0.5,1", "--engine", "serial"]
    args += ["--set", "simulation.duration=0.3", "--no-plots", "--write"]
    code = main(args)
    printed = capsys.readouterr().out
    cert = json.loads((out / "certificate.json").read_text())
    assert code == (0 if cert["passed"] else 1)
    assert "not guaranteed" in printed and "wrote K, Pm, Lambda_f, gamma" in printed
    gains = tomllib.loads(path.read_text())["controller"]["gains"]
    for k in ("K", "Pm", "Lambda_f", "gamma"):
        assert gains[k] == pytest.approx(cert["gains"][k]), k
    assert gains["k_bar"] == pytest.approx(cert["bounds"]["bounds"]["k_bar"]["value"])
    assert cert["lmi"]["conditions_hold"] and cert["lmi"]["min_eig"] >= 1.0 - 1e-9
    assert cert["lmi"]["reference_conditions"][0]["holds"] is False  # the paper's K = 20 < k̄
    assert cert["tuned"]["cases"] == cert["reference"]["cases"] == 2
    assert (out / "certificate.md").read_text().startswith("# Gain certificate")
