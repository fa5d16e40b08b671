"""The registry of constraint kinds: listing, unknown kinds, a kind of one's own from a table."""

from collections.abc import Mapping

import numpy as np
import pytest

from holoforce.constraints import (
    KINDS,
    ConstraintKinds,
    JointLinearConstraint,
    PlaneConstraint,
    available_constraint_kinds,
    build_constraint,
    check_definition,
)
from holoforce.constraints.frame_point import FrameConstraint, motion_argument
from holoforce.constraints.table import TableReader
from holoforce.exceptions import ConstraintDefinitionError


def test_the_built_in_kinds_are_listed():
    assert available_constraint_kinds() == [
        "plane", "line", "sphere", "point", "joint_linear", "python", "expression"
    ]  # fmt: skip
    assert KINDS.get("plane") is PlaneConstraint and "joint_linear" in KINDS


def test_an_unknown_kind_lists_the_valid_ones(paper):
    for call in (
        lambda: check_definition({"kind": "torus"}, source="f.toml"),
        lambda: build_constraint({"kind": "torus"}, paper, source="f.toml"),
    ):
        with pytest.raises(ConstraintDefinitionError) as err:
            call()
        msg = str(err.value)
        assert "f.toml" in msg and "'kind'" in msg and "'torus'" in msg
        assert all(k in msg for k in available_constraint_kinds())
    with pytest.raises(ConstraintDefinitionError, match=r"missing key 'kind'.*plane"):
        check_definition({"frame": "ee"})


class VerticalPlaneX(FrameConstraint):
    """A kind of a test's own: the plane x = c (one key), built from its table."""

    kind = "x_wall"
    NOMINAL_KEYS = {"x": "a number (m)", "motion": "a signal"}  # noqa: RUF012
    UNCERTAINTY_KEYS = {"x": "a number (m)"}  # noqa: RUF012

    def __init__(self, robot, frame, x, *, motion=None, local_point=None, **kwargs):
        super().__init__(robot, frame, 1, local_point=local_point, **kwargs)
        self.x = float(x)

    @classmethod
    def _surface_arguments(cls, reader: TableReader, table: Mapping) -> dict:
        return {"x": reader.number(table, "x", "nominal", required=True),
                **motion_argument(reader, table, 1, "nominal")}  # fmt: skip

    @classmethod
    def delta_arguments(cls, reader, table, nominal) -> dict:
        dx = reader.number(table, "x", "uncertainty")
        return {} if dx is None else {"x": dx}

    def _residual(self, p, t):
        return np.array([p[0] - self.x]), np.array([[1.0, 0.0, 0.0]]), np.zeros(1)

    def perturbed(self, *, robot=None, x=0.0, name=None):
        return VerticalPlaneX(
            self.robot if robot is None else robot, self.frame, self.x + x,
            name=name or f"{self.name} (true)", **self._common_kwargs(),
        )  # fmt: skip


def test_a_kind_registered_in_a_copy_builds_from_a_table(paper):
    kinds = KINDS.copy()
    kinds.register(VerticalPlaneX)
    assert "x_wall" in kinds and "x_wall" not in KINDS  # the default registry is untouched
    table = {
        "kind": "x_wall",
        "frame": "ee",
        "partition": ["joint2"],
        "reference_q": [0.524, 0.913],
        "nominal": {"x": 1.0},
        "uncertainty": {"x": 0.02},
    }
    assert check_definition(table, kinds=kinds) == table
    uc = build_constraint(table, paper, kinds=kinds)
    q = np.array([0.6, 0.7])
    x = np.cos(0.6) + np.cos(1.3)
    assert uc.nominal.value(q, 0.0)[0] == pytest.approx(x - 1.0, abs=1e-12)
    assert uc.delta_phi(q, 0.0)[0] == pytest.approx(-0.02, abs=1e-12)
    assert uc.meta["kind"] == "x_wall"
    # its schema is checked like a built-in's
    with pytest.raises(ConstraintDefinitionError, match=r"unknown key 'nominal.normal'.*x \("):
        build_constraint({**table, "nominal": {"normal": [1, 0, 0]}}, paper, kinds=kinds)
    with pytest.raises(ConstraintDefinitionError, match="valid kinds"):
        build_constraint(table, paper)  # not in the default registry


def test_registering_checks_the_class():
    kinds = ConstraintKinds()
    with pytest.raises(ConstraintDefinitionError, match="needs a name"):
        kinds.register(object)
    with pytest.raises(ConstraintDefinitionError, match="class method"):
        kinds.register(type("Bare", (), {"kind": "bare"}))
    kinds.register(PlaneConstraint)
    with pytest.raises(ConstraintDefinitionError, match="already registered"):
        kinds.register(JointLinearConstraint, name="plane")
    assert kinds.names() == ["plane"]


def test_check_definition_is_robot_free_and_normalises(paper):
    table = {
        "kind": "joint_linear",
        "nominal": {"matrix": [[1.0, -1.0]], "value": [0.2]},
        "uncertainty": {"offset": [0.01]},
    }
    out = check_definition(table)
    assert out == table and out is not table
    with pytest.raises(ConstraintDefinitionError, match=r"'uncertainty.offset'.*1 numbers"):
        check_definition({**table, "uncertainty": {"offset": [0.01, 0.02]}})
    with pytest.raises(ConstraintDefinitionError, match=r"'nominal.matrix'"):
        check_definition({**table, "nominal": {"matrix": [[1.0, -1.0], [1.0]]}})
    # what needs the robot is left to build_constraint
    wide = {**table, "nominal": {"matrix": [[1.0, -1.0, 0.0]]}}
    check_definition(wide)
    with pytest.raises(ConstraintDefinitionError, match=r"'nominal.matrix'.*n = 2"):
        build_constraint(wide, paper)
