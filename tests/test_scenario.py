"""Scenarios (holoforce.scenario.scenario): the typed parts, defaults, overrides, the log
round trip, and errors that name the file and key."""

import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pytest

from holoforce.exceptions import LogError, ScenarioError
from holoforce.scenario import (
    SECTIONS,
    PlantSpec,
    Scenario,
    load_scenario,
    parse_override,
    scenario_path,
)
from holoforce.scenario.fields import field_docs
from holoforce.simulation import build_simulation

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
        "model": "sign", "stick_velocity": 0.01,  # the paper's sign() law
    }  # fmt: skip
    assert s.get("plant.engine") == "ideal"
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
    assert scenario_path(None) == PAPER
    assert isinstance(s.plant, PlantSpec) and s.plant.friction.viscous == 0.2


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.stem)
def test_every_example_is_valid_and_round_trips(path):
    s = load_scenario(path)
    again = Scenario.from_table(s.to_table(), source=s.source, base_dir=s.base_dir)
    assert again.to_table() == s.to_table()
    assert {f.name: getattr(again, f.name) for f in dataclasses.fields(again)
            if f.name in ("robot", "plant", "desired", "controller", "simulation")} == {
        f.name: getattr(s, f.name) for f in dataclasses.fields(s)
        if f.name in ("robot", "plant", "desired", "controller", "simulation")
    }  # fmt: skip


def test_defaults_are_filled_in():
    s = Scenario.from_table(_minimal())
    assert s.get("simulation.step") == 5e-4
    assert s.get("simulation.integrator") == "rk4"
    assert s.get("plant.friction.viscous") == 0.0
    assert s.get("plant.initial.project") is True
    assert s.get("robot.parameterization.kind") == "standard"
    assert s.get("robot.parameterization.coulomb_band") == 0.0  # sign(q̇), the paper's
    assert s.get("plant.tangential_friction.coulomb_band") == 0.0  # ϑ3 w/‖w‖, the paper's
    assert s.get("plant.disturbance") is None


def test_overrides(tmp_path):
    s = load_scenario(PAPER, overrides={"plant.friction.viscous": 0.3, "simulation.seed": 4})
    assert s.get("plant.friction.viscous") == 0.3
    assert s.get("simulation.seed") == 4
    assert s.overrides == {"plant.friction.viscous": 0.3, "simulation.seed": 4}
    t = s.with_overrides({"plant.noise.q": 1e-3})
    assert t.get("plant.noise.q") == 1e-3 and t.get("plant.friction.viscous") == 0.3
    assert s.get("plant.noise.q") == 0.0  # s unchanged


@pytest.mark.parametrize(
    "overrides",
    [
        {"plant.link_lengths.joint2": 1.01},
        {"controller.gains.K": 7.0, "desired.lambda.offset": 4.0},
        {"constraint.overrides.uncertainty.motion.amplitude": 0.02, "simulation.seed": 3},
        {"scenario.name": "other", "robot.parameterization.kappa": 0.7},
        {"plant": {"initial": {"q": [0.5, 0.9]}}},
    ],
)
def test_overrides_read_only_the_sections_they_reach_and_give_the_whole_reading(overrides):
    s = load_scenario(PAPER, overrides={"plant.friction.viscous": 0.3})
    t = s.with_overrides(overrides)
    whole = Scenario.from_table(s.to_table(), s.source, s.base_dir, overrides, path=s.path,
                                text=s.text)  # fmt: skip
    assert t.to_table() == whole.to_table()
    assert t.overrides == {"plant.friction.viscous": 0.3, **overrides}
    touched = {key.split(".")[0] for key in overrides}
    for name in SECTIONS:
        field = "info" if name == "scenario" else name
        same = getattr(t, field) is getattr(s, field)
        assert same == (name not in touched), name  # untouched parts are the very same


@pytest.mark.parametrize(
    ("overrides", "says"),
    [
        ({"plant.friction.viscus": 0.3}, "plant.friction.viscus"),
        ({"plant.friction.viscous": "x"}, "plant.friction.viscous"),
        ({"plants.friction": 1}, "plants"),
    ],
)
def test_a_bad_override_is_refused_as_the_whole_reading_refuses_it(overrides, says):
    s = load_scenario(PAPER)
    with pytest.raises(ScenarioError) as part:
        s.with_overrides(overrides)
    with pytest.raises(ScenarioError) as whole:
        Scenario.from_table(s.to_table(), s.source, s.base_dir, overrides)
    assert str(part.value) == str(whole.value) and says in str(part.value)


def test_the_parts_are_frozen_and_tables_are_copies():
    s = load_scenario(PAPER)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.plant.friction.viscous = 9.0  # type: ignore[misc]
    d = s.to_table()
    d["plant"]["friction"]["viscous"] = 9.0
    d["controller"]["gains"]["K"] = 1.0
    assert s.get("plant.friction.viscous") == 0.2 and s.controller.gains.K == 20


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
        (
            {"robot.parameterization.coulomb_band": -1e-3},
            r"key 'robot\.parameterization\.coulomb_band': expected a number >= 0",
        ),
        (
            {"robot.parameterization.coulomb_band": float("nan")},
            r"key 'robot\.parameterization\.coulomb_band': expected a number >= 0",
        ),
        (
            {"plant.tangential_friction.coulomb_band": -1e-3},
            r"key 'plant\.tangential_friction\.coulomb_band': expected a number >= 0",
        ),
        (
            {"plant.tangential_friction.coulomb_band": float("inf")},
            r"key 'plant\.tangential_friction\.coulomb_band': expected a number >= 0",
        ),
        (
            {"plant.tangential_friction.coulomb_band": True},
            r"key 'plant\.tangential_friction\.coulomb_band': expected a number >= 0",
        ),
        (
            {"robot.parameterization.coulomb_band": "1e-3"},
            r"key 'robot\.parameterization\.coulomb_band': expected a number >= 0",
        ),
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
        Scenario.from_table(data)
    data = _minimal()
    del data["plant"]
    with pytest.raises(ScenarioError, match=r"missing required key 'plant\.initial\.q'"):
        Scenario.from_table(data)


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


def test_every_key_is_documented_in_the_example():
    text = PAPER.read_text()
    header = "\n".join(line for line in text.splitlines() if line.startswith("#"))
    for section, part in SECTIONS.items():
        assert f"[{section}]" in header, section
        if section == "constraint":
            continue  # a named definition or an inline one (the constraint kinds' keys)
        for dotted in field_docs(part):
            assert dotted.split(".")[-1] in header, f"{section}.{dotted}"
    tomllib.loads(text)


def test_unknown_top_level_and_missing_tables():
    data = _minimal()
    del data["desired"]
    with pytest.raises(ScenarioError, match=r"missing required key 'desired\.q1'"):
        Scenario.from_table(data)
    with pytest.raises(ScenarioError, match="a scenario must be a table"):
        Scenario.from_table([1, 2])  # type: ignore[arg-type]


def test_gains_and_options_are_checked_when_loaded():
    with pytest.raises(ScenarioError, match=r"unknown key 'controller\.gains\.Kx'.*'Kd'"):
        load_scenario(PAPER, overrides={"controller.gains.Kx": 1.0})
    with pytest.raises(ScenarioError, match=r"key 'controller\.gains\.K':.*positive definite"):
        load_scenario(PAPER, overrides={"controller.gains.K": -1.0})
    with pytest.raises(ScenarioError, match=r"key 'controller\.gains\.kf':.*> 0"):
        load_scenario(PAPER, overrides={"controller.gains.kf": 0.0})
    with pytest.raises(ScenarioError, match=r"key 'controller\.options\.bound_floor':"):
        load_scenario(PAPER, overrides={"controller.options.bound_floor": 0.0})
    with pytest.raises(ScenarioError, match=r"controller\.options.*projection"):
        load_scenario(PAPER, overrides={"controller.options.projection": "clip"})
    with pytest.raises(ScenarioError, match=r"controller\.kind.*one of.*'paper'"):
        load_scenario(PAPER, overrides={"controller.kind": "pid"})


def test_a_task_space_path_is_checked_when_loaded():
    with pytest.raises(ScenarioError, match=r"desired\.q1.*radius"):
        load_scenario(
            EXAMPLES / "panda_wipe_plane.toml", overrides={"desired.q1.radius": -0.1}
        )


def test_payload_is_checked_when_loaded():
    with pytest.raises(ScenarioError, match=r"plant\.payload.*\[link, mass"):
        load_scenario(PAPER, overrides={"plant.payload": ["link2", "heavy", [0, 0, 0]]})
    s = load_scenario(PAPER, overrides={"plant.payload": ["link2", 0.5, [0, 0, 0.1]]})
    assert s.plant.robot_errors()["payload"] == [("link2", 0.5, (0.0, 0.0, 0.1))]


def test_a_named_constraint_path_is_relative_to_the_scenario(tmp_path):
    folder = tmp_path / "project"
    folder.mkdir()
    wall = EXAMPLES.parent / "constraints" / "paper_vertical_line.toml"
    (folder / "wall.toml").write_text(wall.read_text())
    text = PAPER.read_text().replace('name = "paper_vertical_line"', 'name = "wall.toml"')
    assert 'name = "wall.toml"' in text
    path = folder / "s.toml"
    path.write_text(text)
    s = load_scenario(path)
    assert s.constraint.name == str((folder / "wall.toml").resolve())
    sim = build_simulation(s, overrides={"simulation.duration": 0.01})
    assert sim.constraint.nominal.m == 1


def test_from_log_rebuilds_the_same_scenario():
    s = load_scenario(PAPER, overrides={"simulation.duration": 0.02, "plant.noise.q": 1e-4})
    log = build_simulation(s).run()
    again = Scenario.from_log(log)
    assert again.to_table() == s.to_table()
    assert log.meta["scenario"] == s.to_table()  # stored unchanged
    rerun = build_simulation(again).run()
    for name in log.names:
        np.testing.assert_array_equal(rerun[name], log[name])


def test_from_log_without_a_scenario():
    class Bare:
        def __init__(self):
            self.meta = {}

    with pytest.raises(LogError, match="no scenario"):
        Scenario.from_log(Bare())


def test_force_extension_is_a_controller_key():
    scn = load_scenario(PAPER, overrides={"controller.force_extension": "integral"})
    assert scn.controller.force_extension == "integral"
    paper_options = load_scenario(PAPER).controller.law_options()
    assert paper_options.force_extension == "none"  # the paper's law exactly
    assert scn.controller.law_options() == paper_options.replace(force_extension="integral")
    assert "force_extension" not in scn.to_table()["controller"]["options"]  # one key for it
    with pytest.raises(ScenarioError, match=r"controller\.force_extension.*'composite'"):
        load_scenario(PAPER, overrides={"controller.force_extension": "pid"})
    with pytest.raises(ScenarioError, match=r"controller\.options\.force_extension"):
        load_scenario(PAPER, overrides={"controller.options.force_extension": "integral"})
