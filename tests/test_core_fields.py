"""The compiled core's field lists against the Python records they are built from.

Each parameter struct of the core lists its fields once (cpp/*.hpp ``Serialize``); the Python
side reads a record's values by field name. Held here: the two sides' field sets are equal and
so are the valid names of each enumerated field (a new option can never run silently as an old
one); a struct is built only from a mapping with every field and no other key; and a record
field or value the core does not know sends ``backend = "auto"`` to Python with its name, while
``backend = "compiled"`` refuses it by name.
"""

from __future__ import annotations

import dataclasses

import pytest

from holoforce.compiled import core_module
from holoforce.constraints.compiled import _KIND_SPECIAL, kind_record
from holoforce.constraints.expression import ExpressionConstraint
from holoforce.constraints.line import LineConstraint
from holoforce.constraints.plane import PlaneConstraint
from holoforce.constraints.point import PointConstraint
from holoforce.constraints.sphere import MIN_DISTANCE, SphereConstraint
from holoforce.control.baselines import CT_MODELS
from holoforce.control.compiled import law_record
from holoforce.control.factory import CONTROLLER_KINDS
from holoforce.control.force_extension import FORCE_EXTENSIONS
from holoforce.control.gains import FIVE_READINGS, Gains
from holoforce.control.options import (
    EVALUATION_POINTS,
    REGRESSOR_FORMS,
    THETA0_CHOICES,
    Y2_NORMS,
    LawOptions,
    _number,
)
from holoforce.control.projection import PROJECTIONS
from holoforce.exceptions import BackendError
from holoforce.robot.parameters import FRICTION_MODELS as REGRESSOR_FRICTION
from holoforce.scenario.plant import FrictionSpec, TangentialFrictionSpec, UnstructuredSpec
from holoforce.scenario.simulation import SimulationSpec
from holoforce.simulation import build_simulation
from holoforce.simulation.closed_loop import SimulationOptions
from holoforce.simulation.compiled import choose_backend, plant_record, unsupported
from holoforce.simulation.friction import FRICTION_MODELS, SURFACE_DIRECTIONS
from holoforce.simulation.integrator import INTEGRATORS
from holoforce.simulation.plant import ONE_STEP, TruePlant
from holoforce.simulation.stiction import RELEASE

core, REASON = core_module()
pytestmark = pytest.mark.skipif(core is None, reason=f"compiled core unavailable: {REASON}")


def names(record) -> list[str]:
    return [f.name for f in dataclasses.fields(record)]


#: (the core's struct, the Python record's field names): equal sets, the same order.
FIELD_SETS = [
    ("LawGains", lambda: Gains.field_names()),
    ("LawOptions", lambda: names(LawOptions)),
    ("RunOptions", lambda: names(SimulationOptions)),
    ("JointFrictionParams", lambda: names(FrictionSpec)),
    ("UnstructuredParams", lambda: names(UnstructuredSpec)),
    # the scenario's table, and the constant normal the Python part resolves from the surface
    ("TangentialFrictionParams", lambda: [*names(TangentialFrictionSpec), "normal"]),
]


@pytest.mark.parametrize(("struct", "python"), FIELD_SETS, ids=[s for s, _ in FIELD_SETS])
def test_the_field_sets_are_equal(struct, python):
    assert sorted(getattr(core, struct).fields()) == sorted(python())


#: (the core's struct, its enumerated field, the Python side's valid values).
CHOICES = [
    ("LawOptions", "five_reading", FIVE_READINGS),
    ("LawOptions", "theta0", THETA0_CHOICES),
    ("LawOptions", "evaluate_at", EVALUATION_POINTS),
    ("LawOptions", "jacobian_at", EVALUATION_POINTS),
    ("LawOptions", "projection", PROJECTIONS),
    ("LawOptions", "y2_norm", Y2_NORMS),
    ("LawOptions", "force_extension", FORCE_EXTENSIONS),
    ("LawOptions", "regressor", REGRESSOR_FORMS),
    ("ControllerParams", "model", CT_MODELS),
    ("RunOptions", "integrator", INTEGRATORS),
    ("JointFrictionParams", "model", FRICTION_MODELS),
    ("TangentialFrictionParams", "direction", SURFACE_DIRECTIONS),
    ("StandardRegressorParams", "friction", REGRESSOR_FRICTION),
]


@pytest.mark.parametrize(("struct", "field", "valid"), CHOICES,
                         ids=[f"{s}.{f}" for s, f, _ in CHOICES])  # fmt: skip
def test_the_enumerated_values_are_equal(struct, field, valid):
    assert getattr(core, struct).choices()[field] == list(valid)


def test_the_compiled_controller_kinds_are_python_ones():
    """The core knows four of the factory's kinds; any other is refused by name (below)."""
    compiled = core.ControllerParams.choices()["kind"]
    assert set(compiled) <= set(CONTROLLER_KINDS)
    assert compiled == ["paper", "no_robust", "no_adaptation", "computed_torque"]


@pytest.fixture(scope="module")
def paper():
    return build_simulation("paper_two_link", overrides={"simulation.duration": 0.01})


def test_a_struct_takes_every_field_and_no_other(paper):
    values = law_record(paper.controller)["options"]
    options = core.LawOptions.from_dict(values)
    assert options.to_dict() == {**values, "y2_bound": None}  # None (NaN in C++) reads back
    missing = {k: v for k, v in values.items() if k != "jacobian_at"}
    with pytest.raises(ValueError, match="LawOptions: no value for the field 'jacobian_at'"):
        core.LawOptions.from_dict(missing)
    with pytest.raises(ValueError, match="LawOptions: the compiled core has no field 'new'"):
        core.LawOptions.from_dict({**values, "new": 1.0})
    with pytest.raises(TypeError, match=r"LawOptions\.bound_scale: cannot convert 'two'"):
        core.LawOptions.from_dict({**values, "bound_scale": "two"})
    plant = plant_record(paper.plant)
    friction = core.JointFrictionParams.from_dict(plant["friction"])
    assert list(friction.to_dict()) == core.JointFrictionParams.fields()
    assert friction.model == paper.plant.friction.model


@dataclasses.dataclass(frozen=True)
class NewOptions(LawOptions):
    """LawOptions with one more option, declared as the record declares its own numbers."""

    sharper_filter: float = _number(1.0, ">= 0")


@pytest.mark.parametrize("requested", ["auto", "compiled"])
def test_a_new_law_option_is_refused_by_name(monkeypatch, requested):
    sim = build_simulation("paper_two_link", overrides={
        "simulation.duration": 0.01, "simulation.backend": requested})  # fmt: skip
    assert unsupported(sim) is None
    options = NewOptions(**dataclasses.asdict(sim.controller.options))
    monkeypatch.setattr(sim.controller, "options", options)
    reason = unsupported(sim)
    assert reason == "controller.options.sharper_filter (the compiled core has no such field)"
    if requested == "auto":  # Python, with the reason
        backend = choose_backend(sim)
        assert (backend.name, backend.reason) == ("python", reason)
    else:
        with pytest.raises(BackendError, match=r"controller\.options\.sharper_filter"):
            choose_backend(sim)


def test_a_new_friction_model_is_refused_by_name(monkeypatch):
    sim = build_simulation("paper_two_link", overrides={"simulation.duration": 0.01})
    monkeypatch.setattr(sim.plant.friction, "model", "lugre")
    reason = unsupported(sim)
    assert reason == "plant.friction.model = 'lugre' (compiled: 'sign', 'stick_slip')"


def test_a_new_controller_kind_is_refused_by_name(monkeypatch):
    sim = build_simulation("paper_two_link", overrides={"simulation.duration": 0.01})
    monkeypatch.setattr(sim.controller, "kind", "faster_paper")
    assert unsupported(sim).startswith("controller.kind = 'faster_paper' (compiled: 'paper'")


def test_the_constants_the_core_derives_with_are_python_ones():
    """The one law constant the core's Law derives with (the integral's anti-windup ε / L)."""
    from holoforce.control.force_extension import INTEGRAL_EPSILON

    assert core.INTEGRAL_EPSILON == INTEGRAL_EPSILON


def test_the_plants_fixed_numbers_reach_the_core_from_the_python_record(paper, monkeypatch):
    """PlantParams has no value of its own: the projection's one-step threshold, stiction's
    release threshold and α (the Baumgarte α, or its default when α = 0) are the Python
    plant's, and a changed Python value is the struct's."""
    params = core.PlantParams.from_dict(plant_record(paper.plant)["params"])
    assert (params.projection_one_step, params.stiction_release) == (ONE_STEP, RELEASE)
    assert params.stiction_alpha == paper.plant.stiction_alpha == paper.plant.alpha
    monkeypatch.setattr(TruePlant, "projection_one_step", 3e-9)
    monkeypatch.setattr(TruePlant, "stiction_release", 2e-7)
    monkeypatch.setattr(paper.plant, "alpha", 0.0)
    params = core.PlantParams.from_dict(plant_record(paper.plant)["params"])
    assert (params.projection_one_step, params.stiction_release) == (3e-9, 2e-7)
    assert params.stiction_alpha == SimulationSpec().baumgarte_alpha  # α = 0: the default


#: The Python class of each compiled constraint kind.
KIND_CLASSES = {
    "plane": PlaneConstraint, "line": LineConstraint, "sphere": SphereConstraint,
    "point": PointConstraint, "expression": ExpressionConstraint,
}  # fmt: skip


@pytest.mark.parametrize("kind", sorted(KIND_CLASSES))
def test_each_kinds_record_has_the_fields_of_its_core_struct(kind):
    """RECORD_FIELDS and the special values (the expression kind's generated functions) are
    the core struct's fields, no more, no fewer."""
    python = (*KIND_CLASSES[kind].RECORD_FIELDS, *_KIND_SPECIAL.get(kind, {}))
    assert sorted(core.KINDS[kind].fields()) == sorted(python)
    assert sorted(core.KINDS) == sorted(KIND_CLASSES)


@pytest.fixture(scope="module")
def sphere():
    return build_simulation("ur5_sphere", overrides={"simulation.duration": 0.01})


def test_the_spheres_min_distance_is_the_python_records(sphere, monkeypatch):
    c = sphere.constraint.nominal
    assert core.KINDS["sphere"].from_dict(kind_record(c)).min_distance == MIN_DISTANCE
    monkeypatch.setattr(SphereConstraint, "min_distance", 1e-6)
    assert core.KINDS["sphere"].from_dict(kind_record(c)).min_distance == 1e-6


@pytest.mark.parametrize("requested", ["auto", "compiled"])
def test_a_new_field_of_a_kinds_record_is_refused_by_name(monkeypatch, requested):
    """A field added to a kind's record alone (not to the core's struct) sends the run to
    Python with its name, or is refused by name when the compiled path is asked for."""
    sim = build_simulation("ur5_sphere", overrides={
        "simulation.duration": 0.01, "simulation.backend": requested})  # fmt: skip
    assert unsupported(sim) is None
    fields = (*SphereConstraint.RECORD_FIELDS, "stiffness")
    monkeypatch.setattr(SphereConstraint, "RECORD_FIELDS", fields)
    monkeypatch.setattr(SphereConstraint, "stiffness", 1e4, raising=False)
    reason = unsupported(sim)
    assert reason == "constraint.nominal.sphere.stiffness (the compiled core has no such field)"
    if requested == "auto":  # Python, with the reason
        backend = choose_backend(sim)
        assert (backend.name, backend.reason) == ("python", reason)
    else:
        with pytest.raises(BackendError, match=r"constraint\.nominal\.sphere\.stiffness"):
            choose_backend(sim)
