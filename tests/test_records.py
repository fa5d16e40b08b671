"""The resolved records are the one contract between the scenario, the Python path and the
compiled core (holoforce.control.record, holoforce.simulation.records;
rfc/0017-resolved-records.md).

Python half: every field of a record is a scenario key and reaches the built objects, so a new
option or friction model added to its record alone runs on the Python path (these tests iterate
the records' fields: a new field is covered without editing them). Compiled half: the core's
struct of each record lists the same fields and the same enumerated values, and a field or
value it does not know is refused by its scenario key (skipped while the core does not expose
its field lists).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from holoforce.compiled import core_module
from holoforce.control.baselines import ComputedTorqueController
from holoforce.control.gains import Gains
from holoforce.control.options import LawOptions
from holoforce.control.record import LawRecord, record_fields
from holoforce.exceptions import ControlError, LogError, ScenarioError
from holoforce.scenario import Scenario, load_scenario
from holoforce.scenario.plant import FrictionModel, FrictionSpec, UnstructuredSpec
from holoforce.scenario.simulation import SimulationSpec
from holoforce.simulation import build_simulation
from holoforce.simulation.closed_loop import RUN_KEYS, SimulationOptions
from holoforce.simulation.records import RECORDS_FORMAT, RunRecords

PAPER = Path(__file__).resolve().parents[1] / "examples" / "paper_two_link.toml"
SHORT = {"simulation.duration": 0.01, "simulation.backend": "python"}


def _choices(record_cls) -> dict[str, tuple[str, ...]]:
    """The enumerated fields of a record and their values (SimulationOptions: those of the
    ``[simulation]`` keys it is made of)."""
    if record_cls is SimulationOptions:
        return {k: v for k, v in _choices(SimulationSpec).items() if k in RUN_KEYS}
    out = {}
    for f in dataclasses.fields(record_cls):
        enum = f.metadata.get("choices") or getattr(f.metadata.get("check"), "convert", None)
        if enum is not None:
            out[f.name] = tuple(str(v) for v in enum)
    return out


def _option_overrides(name: str, value: str) -> dict:
    """The scenario overrides that set LawOptions.<name> = value (with what it needs)."""
    if name == "force_extension":  # the [controller] key of that option
        return {"controller.force_extension": value}
    extra = {"controller.options.y2_bound": 1.0} if (name, value) == ("y2_norm", "bound") else {}
    return {f"controller.options.{name}": value, **extra}


# --- Python: every record field is a scenario key and reaches the run ------------------------


def test_the_scenario_reads_the_records_fields_and_nothing_else():
    scn = load_scenario(PAPER)
    assert isinstance(scn.controller.gains, Gains)
    assert isinstance(scn.controller.options, LawOptions)
    assert set(scn.to_table()["controller"]["gains"]) <= set(record_fields(Gains))
    assert set(scn.to_table()["plant"]["friction"]) == set(record_fields(FrictionSpec))
    with pytest.raises(ScenarioError, match=r"unknown key 'controller\.options\.new_option'"):
        load_scenario(PAPER, overrides={"controller.options.new_option": 1.0})


@pytest.mark.parametrize(
    "name, value",
    [(n, v) for n, values in _choices(LawOptions).items() for v in values],
)
def test_every_option_value_reaches_the_law_options(name, value):
    scn = load_scenario(PAPER, overrides=_option_overrides(name, value))
    assert getattr(scn.controller.law_options(), name) == value


@pytest.mark.parametrize(
    "name", [f.name for f in dataclasses.fields(LawOptions) if "choices" not in f.metadata]
)
def test_every_number_option_reaches_the_law_options(name):
    value = 2.0 * (getattr(LawOptions(), name) or 1.0) + 0.25
    scn = load_scenario(PAPER, overrides={f"controller.options.{name}": value})
    assert getattr(scn.controller.law_options(), name) == value


def test_the_built_law_runs_with_the_scenarios_record():
    overrides = {**SHORT, **_option_overrides("projection", "simplified"),
                 "controller.gains.kc": 2.5, "controller.gains.K": 12.0}  # fmt: skip
    sim = build_simulation(PAPER, overrides=overrides)
    record = sim.controller.record
    assert isinstance(record, LawRecord) and record.kind == "paper"
    assert record.options == sim.scenario.controller.law_options()
    assert record.options.projection == sim.controller.projection.kind == "simplified"
    np.testing.assert_array_equal(record.gains.K, [[12.0]])
    assert record.gains is sim.controller.gains  # the law's gains are the record's
    assert record.gains.kc == 2.5 and record.gains.ki_f == record.gains.kf  # ki_f: kf unset
    assert not record.gains.K.flags.writeable  # a record's arrays are values


@pytest.mark.parametrize("model", list(FrictionModel))
def test_every_friction_model_reaches_the_plant(model):
    sim = build_simulation(PAPER, overrides={**SHORT, "plant.friction.model": str(model)})
    assert sim.plant.friction.model == model
    assert sim.plant.friction.record.model == model
    resolved = sim.plant.friction.record
    assert np.shape(resolved.viscous) == (sim.plant.n,)  # one value per joint


def test_a_default_is_the_records_on_every_route():
    from holoforce.scenario.plant import NoiseSpec
    from holoforce.simulation.friction import JointFriction
    from holoforce.simulation.noise import MeasurementNoise
    from holoforce.simulation.plant import TruePlant

    assert JointFriction(2).stick_velocity == FrictionSpec().stick_velocity
    assert JointFriction(2).model == FrictionSpec().model
    assert SimulationOptions().step == SimulationSpec().step
    assert SimulationOptions().integrator == SimulationSpec().integrator
    defaults = TruePlant.__init__.__kwdefaults__
    spec = SimulationSpec()
    assert (defaults["baumgarte_alpha"], defaults["baumgarte_beta"]) == (
        spec.baumgarte_alpha, spec.baumgarte_beta,
    )  # fmt: skip
    noise = MeasurementNoise.__init__.__defaults__  # (q, dq, lam, seed, rng)
    assert noise[:4] == (NoiseSpec().q, NoiseSpec().dq, NoiseSpec().lam, spec.seed)


def test_the_law_record_round_trips_through_its_table_and_builds_the_same_law():
    sim = build_simulation(PAPER, overrides=SHORT)
    record = sim.controller.record
    again = LawRecord.from_table(record.to_table())
    assert again == record
    ctrl = sim.controller
    twin = type(ctrl).from_record(
        again, ctrl.robot, ctrl.parameterization, ctrl.constraint, ctrl.q1d, ctrl.lambda_d
    )
    assert twin.record == record
    q, dq, x = sim.q0, sim.dq0, ctrl.initial_state()
    np.testing.assert_array_equal(twin.compute(0.1, q, dq, x).tau, ctrl.compute(0.1, q, dq, x).tau)
    with pytest.raises(ControlError, match="'paper' law record cannot build"):
        ComputedTorqueController.from_record(
            record, ctrl.robot, ctrl.parameterization, ctrl.constraint, ctrl.q1d, ctrl.lambda_d
        )
    with pytest.raises(ControlError, match="not a law record"):
        LawRecord.from_table({"kind": "paper"})


def test_the_run_records_round_trip_and_another_format_is_refused():
    sim = build_simulation(PAPER, overrides=SHORT)
    log = sim.run()
    records = log.records
    assert records.law == sim.controller.record  # the law the run ran with
    again = Scenario.from_log(log)  # the scenario table still rebuilds the run
    assert again.controller == sim.scenario.controller
    assert records.name == "paper_two_link" and records.law == log.records.law
    np.testing.assert_array_equal(records.theta_bounds, [4.3075, 1.05, 1.05, 3.15, 0.4, 1.0])
    assert records.max_residual == 0.1 and len(records.parameter_names) == 6
    assert RunRecords.from_meta({"records": records.to_table()}) == records
    assert RunRecords.from_meta({}) == RunRecords()  # an earlier log: no records, readable
    with pytest.raises(LogError, match=rf"format 99.*reads format {RECORDS_FORMAT}"):
        RunRecords.from_meta({"records": {**records.to_table(), "format": 99}})



def test_the_claims_read_the_projection_from_the_typed_records():
    """M, ε and the projection of the report's claim are the run's law record's (the log's
    meta no longer repeats M)."""
    from holoforce.outputs.claims import paper_claims

    overrides = {**SHORT, "controller.gains.epsilon": 0.25,
                 "controller.options.projection": "simplified"}  # fmt: skip
    log = build_simulation(PAPER, overrides=overrides).run()
    assert "theta_bounds" not in log.meta
    claim = paper_claims(log, transient=0.0)["projection"]
    law = log.records.law
    assert claim["M"] == law.gains.M.tolist() == [4.3075, 1.05, 1.05, 3.15, 0.4, 1.0]
    assert (claim["epsilon"], claim["kind"]) == (0.25, "simplified")
    without = {**log.meta, "records": None}  # a log without records: no projection claim
    log.meta = without
    assert paper_claims(log, transient=0.0)["projection"] is None

# --- compiled: the core's structs list the records' fields -------------------------------------

#: Each record and the core's struct built from it (cpp/*.hpp, their Serialize lists).
CORE_STRUCTS = [
    (Gains, "LawGains", "controller.gains"),
    (LawOptions, "LawOptions", "controller.options"),
    (FrictionSpec, "JointFrictionParams", "plant.friction"),
    (UnstructuredSpec, "UnstructuredParams", "plant.unstructured"),
    (SimulationOptions, "RunOptions", "simulation"),
]


def _core_struct(name: str):
    core, reason = core_module()
    if core is None:
        pytest.skip(f"the compiled core is not available: {reason}")
    struct = getattr(core, name, None)
    if struct is None or not hasattr(struct, "fields"):
        pytest.skip(f"the compiled core does not expose the field list of {name} yet")
    return core, struct


@pytest.mark.parametrize("record, struct, key", CORE_STRUCTS, ids=[s for _, s, _ in CORE_STRUCTS])
def test_the_core_struct_lists_the_records_fields_and_values(record, struct, key):
    _, cls = _core_struct(struct)
    assert set(cls.fields()) == set(record_fields(record)), key
    core_choices = {k: tuple(v) for k, v in cls.choices().items()}
    assert core_choices == _choices(record), key


@pytest.mark.parametrize(
    "record, struct, key", CORE_STRUCTS[:3], ids=[s for _, s, _ in CORE_STRUCTS[:3]]
)
def test_a_field_or_value_the_core_does_not_know_is_refused_by_its_key(record, struct, key):
    _, cls = _core_struct(struct)
    from holoforce import compiled

    refuse = getattr(compiled, "unknown_to_core", None)
    if refuse is None:
        pytest.skip("the core's refusal (holoforce.compiled.unknown_to_core) is not there yet")
    choices = _choices(record)
    values = {name: choices[name][0] if name in choices else None
              for name in record_fields(record)}  # fmt: skip
    assert refuse(cls, values, key) is None
    assert refuse(cls, {**values, "new_field": 1.0}, key).startswith(f"{key}.new_field")
    for name in choices:
        reason = refuse(cls, {**values, name: "a_new_value"}, key)
        assert reason is not None and reason.startswith(f"{key}.{name} = 'a_new_value'")
