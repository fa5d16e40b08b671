"""Scenario files: the schema, defaults, overrides, and errors that name the file and key."""

import tomllib
from pathlib import Path

import pytest

from holoforce.exceptions import ScenarioError
from holoforce.simulation.scenario import (
    DEFAULT_SCENARIO,
    SCHEMA,
    Scenario,
    load_scenario,
    parse_override,
    scenario_from_dict,
)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PAPER = EXAMPLES / "paper_two_link.toml"


def _minimal():
    return {
        "scenario": {"name": "t"},
        "robot": {"model": "paper_two_link"},
        "constraint": {"name": "paper_vertical_line"},
        "plant": {"initial": {"q": [0.5, 0.9]}},
        "desired": {"q1": 0.7, "lambda": 5.0},
        "controller": {"kind": "paper"},
    }


def _write(tmp_path, text):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_the_paper_example_is_section_4():
    s = load_scenario(PAPER)
    assert s.path == PAPER and s.name == "paper_two_link"
    assert s.get("plant.link_lengths") == {"joint2": 0.95}
    assert s.get("plant.friction") == {
        "viscous": 0.2, "coulomb": 0.5, "stribeck_magnitude": 0.1, "stribeck_velocity": 0.1,
    }  # fmt: skip
    assert s.get("plant.tangential_friction.coulomb") == 0.2
    assert s.get("plant.tangential_friction.viscous") == 0.1
    assert s.get("plant.tangential_friction.direction") == "tangent"
    assert s.get("plant.disturbance") == {"kind": "sinusoid", "amplitude": 0.2, "omega": 200.0}
    assert s.get("plant.initial.q") == [0.524, 0.913] and s.get("plant.initial.project")
    assert s.get("robot.parameterization.kappa") == 0.8
    gains = s.get("controller.gains")
    assert (gains["Lambda_m"], gains["Lambda_f"], gains["K"], gains["Pm"]) == (10, 10, 20, 5)
    assert (gains["kf"], gains["k_theta"], gains["km"], gains["gamma"], gains["rho4"]) == (
        20, 5, 5, 2, 5,
    )  # fmt: skip
    assert gains["theta0"] == [4, 1, 1, 3, 0, 0]
    assert gains["M"] == [4.3075, 1.05, 1.05, 3.15, 0.4, 1.0]
    assert s.get("simulation.duration") == 10.0
    assert DEFAULT_SCENARIO == PAPER


def test_every_example_is_valid():
    for path in sorted(EXAMPLES.glob("*.toml")):
        load_scenario(path)


def test_defaults_are_filled_in():
    s = scenario_from_dict(_minimal())
    assert s.get("simulation.step") == 5e-4
    assert s.get("simulation.integrator") == "rk4"
    assert s.get("plant.friction.viscous") == 0.0
    assert s.get("plant.initial.project") is True
    assert s.get("robot.parameterization.kind") == "standard"
    assert s.get("plant.disturbance") is None


def test_overrides(tmp_path):
    s = load_scenario(PAPER, overrides={"plant.friction.viscous": 0.3, "simulation.seed": 4})
    assert s.get("plant.friction.viscous") == 0.3
    assert s.get("simulation.seed") == 4
    assert s.overrides == {"plant.friction.viscous": 0.3, "simulation.seed": 4}
    t = s.with_overrides({"plant.noise.q": 1e-3})
    assert t.get("plant.noise.q") == 1e-3 and t.get("plant.friction.viscous") == 0.3
    assert s.get("plant.noise.q") == 0.0  # s unchanged


def test_to_dict_is_a_valid_scenario_again():
    s = load_scenario(PAPER)
    again = scenario_from_dict(s.to_dict())
    assert again.data == s.data
    d = s.to_dict()
    d["plant"]["friction"]["viscous"] = 9.0
    assert s.get("plant.friction.viscous") == 0.2


@pytest.mark.parametrize(
    "overrides, match",
    [
        ({"plant.friction.viscos": 0.3}, r"unknown key 'plant\.friction\.viscos'.*'viscous'"),
        ({"simulation.no_such_key": 1}, r"unknown key 'simulation\.no_such_key'"),
        ({"extra": {"a": 1}}, r"unknown key 'extra'"),
        ({"simulation.step": "fast"}, r"key 'simulation\.step': expected a number > 0"),
        ({"simulation.step": -1e-3}, r"key 'simulation\.step': expected a number > 0"),
        ({"simulation.seed": 1.5}, r"key 'simulation\.seed': expected an integer"),
        ({"simulation.integrator": "euler"}, r"simulation\.integrator.*one of"),
        ({"plant.initial.project": "yes"}, r"plant\.initial\.project.*true or false"),
        ({"plant.friction.coulomb": [0.1, -0.2]}, r"plant\.friction\.coulomb.*non-negative"),
        ({"desired.q1": {"kind": "wave"}}, r"key 'desired\.q1': expected a signal"),
        ({"plant.tangential_friction.direction": "x"}, r"direction.*'tangent', 'normal'"),
        ({"plant.link_lengths": 0.95}, r"plant\.link_lengths.*joint = length"),
        ({"plant.friction": 0.2}, r"key 'plant\.friction': expected a table"),
    ],
)
def test_bad_values_name_the_file_and_the_key(overrides, match):
    with pytest.raises(ScenarioError, match=match) as info:
        load_scenario(PAPER, overrides=overrides)
    assert str(PAPER) in str(info.value)


def test_missing_required_keys(tmp_path):
    data = _minimal()
    del data["controller"]["kind"]
    with pytest.raises(ScenarioError, match=r"missing required key 'controller\.kind'"):
        scenario_from_dict(data)
    data = _minimal()
    del data["plant"]
    with pytest.raises(ScenarioError, match=r"missing required key 'plant\.initial\.q'"):
        scenario_from_dict(data)


def test_malformed_toml_names_the_file(tmp_path):
    path = _write(tmp_path, "[scenario\nname = 'x'\n")
    with pytest.raises(ScenarioError, match=rf"{path}: not valid TOML"):
        load_scenario(path)


def test_unknown_file():
    with pytest.raises(ScenarioError, match=r"scenario file not found.*examples"):
        load_scenario("no_such_scenario")


def test_a_name_in_examples_is_found():
    assert load_scenario("paper_two_link").path == PAPER


def test_bad_override_keys():
    with pytest.raises(ScenarioError, match="dotted key"):
        load_scenario(PAPER, overrides={"plant..viscous": 1.0})
    with pytest.raises(ScenarioError, match=r"'scenario\.name' is not a table"):
        load_scenario(PAPER, overrides={"scenario.name.first": "x"})


def test_parse_override():
    assert parse_override("simulation.duration=2") == ("simulation.duration", 2)
    assert parse_override("a.b = 0.5") == ("a.b", 0.5)
    assert parse_override("x=[1, 2]") == ("x", [1, 2])
    assert parse_override("controller.kind=paper") == ("controller.kind", "paper")
    assert parse_override("x=true") == ("x", True)
    with pytest.raises(ScenarioError, match="KEY=VALUE"):
        parse_override("simulation.duration")


def test_the_schema_is_documented_in_the_example():
    text = PAPER.read_text()
    header = "\n".join(line for line in text.splitlines() if line.startswith("#"))
    for section, keys in SCHEMA.items():
        assert f"[{section}]" in header, section
        if isinstance(keys, dict):
            for key in keys:
                assert key in header, f"{section}.{key}"
    tomllib.loads(text)


def test_scenario_get_and_section():
    s = Scenario({"a": {"b": {"c": 1}}})
    assert s.get("a.b.c") == 1 and s.get("a.x", 5) == 5
    assert s.section("a.b") == {"c": 1} and s.section("a.b.c") == {}
