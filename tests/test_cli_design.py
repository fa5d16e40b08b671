"""``holoforce design``: the LMI from a scenario's [controller.gains], and --write."""

import re
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest

from holoforce.cli import main
from holoforce.cli.design import set_gains
from holoforce.control import design_gains

SCENARIO = """\
# a header comment
[scenario]
name = "t"

[controller]
kind = "paper"

[controller.gains]          # the givens of Lemma 2
Lambda_m = 10.0
gamma = 2.0                 # attenuation 1/γ
rho4 = 5.0
kf = 20.0
K = [[1.0],
     [2.0]]                 # (deliberately odd, replaced whole)
Gamma = 0.5                 # 0.5 I6
k_bar = 15.0
d3_bar = 95.0

[controller.options]
projection = "pomet_praly"
"""


def test_design_prints_the_result_beside_the_given_gains(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.replace("K = [[1.0],\n     [2.0]]", "K = 20.0"))
    assert main(["design", str(path)]) == 0
    out = capsys.readouterr().out
    assert "designed" in out and "scenario" in out
    assert "certified γ = 2.23607" in out
    assert "(14): λmin(K) > k̄: 20 > 15  [ok]" in out
    assert path.read_text() == SCENARIO.replace("K = [[1.0],\n     [2.0]]", "K = 20.0")


def test_write_changes_only_the_designed_keys(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.replace("K = [[1.0],\n     [2.0]]", "K = 20.0"))
    assert main(["design", str(path), "--k-bar", "30", "--write"]) == 0
    new = path.read_text()
    data = tomllib.loads(new)
    gains = data["controller"]["gains"]
    assert gains["K"] == pytest.approx(30 + 4 + 1)
    assert gains["Pm"] == pytest.approx(5.0) and gains["Lambda_f"] == pytest.approx(10.0)
    assert gains["k_bar"] == 30.0 and gains["d3_bar"] == 95.0
    old_lines = SCENARIO.replace("K = [[1.0],\n     [2.0]]", "K = 20.0").splitlines()
    changed = [line for line in new.splitlines() if line not in old_lines]
    assert sorted(c.split("=")[0].strip() for c in changed) == ["K", "Lambda_f", "Pm", "k_bar"]
    assert "# the givens of Lemma 2" in new and "# 0.5 I6" in new
    assert data["controller"]["options"] == {"projection": "pomet_praly"}
    assert not list(tmp_path.glob(".*tmp"))  # the temporary file is gone


def test_set_gains_replaces_a_multiline_value_and_keeps_its_comment():
    res = design_gains(10.0, 2.0, 5.0, 20.0, k_bar=15.0, d3_bar=95.0)
    new = set_gains(SCENARIO, res, 15.0, 95.0)
    # the comment stays where it was (tomlkit keeps its whitespace)
    assert re.search(r"^K = 20\.0 +# \(deliberately odd, replaced whole\)$", new, re.M)
    assert "[2.0]" not in new
    gains = tomllib.loads(new)["controller"]["gains"]
    assert gains["Pm"] == 5.0 and gains["Lambda_f"] == 10.0


def test_bad_files(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text("[controller]\nkind = 'paper'\n")
    assert main(["design", str(path)]) == 2
    assert "controller.gains" in capsys.readouterr().err
    path.write_text("[controller.gains]\nK = -1.0\nk_bar = 1\nd3_bar = 1\n")
    assert main(["design", str(path)]) == 2
    assert "K must be positive definite" in capsys.readouterr().err
    assert main(["design", str(tmp_path / "missing.toml")]) == 2


@pytest.mark.validation
def test_design_estimates_the_bounds_from_the_paper_scenario(tmp_path, capsys):
    src = Path(__file__).resolve().parents[1] / "examples" / "paper_two_link.toml"
    path = tmp_path / "paper.toml"
    shutil.copy(src, path)
    assert main(["design", str(path), "--samples", "60", "--write"]) == 0
    out = capsys.readouterr().out
    assert "estimating them" in out and "k̄ =" in out
    gains = tomllib.loads(path.read_text())["controller"]["gains"]
    assert gains["k_bar"] > 0 and gains["K"] > gains["k_bar"]
    assert np.isclose(gains["Lambda_f"], 10.0)


def test_zero_samples_for_the_bounds_are_refused_not_replaced(capsys):
    paper = str(Path(__file__).resolve().parents[1] / "examples" / "paper_two_link.toml")
    assert main(["design", paper, "--samples", "0"]) == 2  # it estimates k_bar, d3_bar
    assert "samples must be an integer ≥ 1, got 0" in capsys.readouterr().err


def test_design_takes_a_scenario_name_and_set(capsys):
    args = ["design", "paper_two_link", "--k-bar", "15", "--d3-bar", "95"]
    assert main([*args, "--set", "controller.gains.gamma=0.2"]) == 0
    assert "γ = 0.2," in capsys.readouterr().out
    assert main([*args, "--write"]) == 2
    assert "copy it and give the copy's path" in capsys.readouterr().err
    assert main([*args, "--set", "plant.friction.viscous=0.3"]) == 2
    assert "only changes the plant that k_bar and d3_bar are sampled from" in (
        capsys.readouterr().err
    )


def test_huge_bounds_are_designed_not_called_infeasible(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.replace("K = [[1.0],\n     [2.0]]", "K = 20.0"))
    assert main(["design", str(path), "--k-bar", "1e12", "--d3-bar", "1e12", "--write"]) == 0
    out = capsys.readouterr().out
    assert "infeasible" not in out and "λmin(P − γ²Q) = 1 (margin 1)" in out
    gains = tomllib.loads(path.read_text())["controller"]["gains"]
    assert gains["K"] - 1e12 == pytest.approx(5.0, abs=1e-3)  # k̄ + γ² + μ
    assert gains["Lambda_f"] == 10.0


@pytest.mark.parametrize("bounds", [["--k-bar", "15", "--d3-bar", "95"], []])
@pytest.mark.parametrize("value", ["[[10.0, 0.0], [0.0, 10.0]]", "[10.0, 10.0]"])
def test_a_wrongly_sized_lambda_m_is_refused_with_the_scenarios_sizes(capsys, bounds, value):
    args = ["design", "paper_two_link", *bounds, "--set", f"controller.gains.Lambda_m={value}"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "controller.gains" in err and "Lambda_m" in err and "1×1" in err
    assert "n − m = 1" in err and "paper_two_link" in err


@pytest.mark.parametrize("name", ["K", "Lambda_f", "Kd"])
def test_every_matrix_gain_is_checked_by_the_size_role_gains_declare(capsys, name):
    """The sizes are Gains' own roles (n − m for K and the baseline's Kd, m for Λf)."""
    args = ["design", "paper_two_link", "--k-bar", "15", "--d3-bar", "95",
            "--set", f"controller.gains.{name}=[10.0, 10.0]"]  # fmt: skip
    assert main(args) == 2
    err = capsys.readouterr().err
    assert f"key 'controller.gains.{name}'" in err and "1×1" in err and "got size 2" in err


def test_gains_orders_above_the_scenarios_are_a_warning(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.replace("K = [[1.0],\n     [2.0]]", "K = 20.0"))
    assert main(["design", str(path), "--k-bar", "1e5", "--d3-bar", "95"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"warning: designed K .* is 3\.7 orders above the scenario's \(20\)", out)
    assert "Pm" not in out.split("warning:")[1]  # Pm is designed as the scenario's order
    assert "not guaranteed" in out  # the one line on what a certified gain does not promise


def test_plausible_gains_give_no_warning(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.replace("K = [[1.0],\n     [2.0]]", "K = 20.0"))
    assert main(["design", str(path)]) == 0
    assert "warning:" not in capsys.readouterr().out


def test_design_over_the_uncertainty_set(capsys):
    args = ["design", "paper_two_link", "--over-set", "--samples", "10"]
    args += ["--set", "uncertainty_set.ranges={'plant.link_lengths.joint2' = [0.94, 0.96]}"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "k_bar = " in out and "over the set" in out and "Powell search" in out
    assert "(14): λmin(K) > k̄" in out
