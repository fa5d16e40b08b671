"""make_controller: kinds by name."""

import math

import pytest
from control_plant import paper_robot, paper_wall

from holoforce.constraints.uncertainty import UncertainConstraint
from holoforce.control import (
    CONTROLLER_KINDS,
    ComputedTorqueController,
    Gains,
    NoAdaptationController,
    NoRobustController,
    RobustAdaptiveController,
    make_controller,
)
from holoforce.exceptions import ControlError, GainError
from holoforce.models.paper_two_link import PaperTwoLinkParameterization
from holoforce.signals import Sinusoid


@pytest.fixture(scope="module")
def args():
    robot = paper_robot()
    wall = paper_wall(robot)
    return {
        "robot": robot,
        "parameterization": PaperTwoLinkParameterization(),
        "constraint": UncertainConstraint.exact(wall),
        "q1d": Sinusoid(math.pi / 4, 0.5, 1.0),
        "lambda_d": {"kind": "sinusoid", "offset": 5.0, "amplitude": 1.0},
        "gains": Gains.paper().to_dict(),
    }


@pytest.mark.parametrize(
    ("kind", "cls"),
    [
        ("paper", RobustAdaptiveController),
        ("no_robust", NoRobustController),
        ("no_adaptation", NoAdaptationController),
        ("computed_torque", ComputedTorqueController),
    ],
)
def test_kinds(args, kind, cls):
    ctl = make_controller(kind, **args)
    assert type(ctl) is cls and ctl.kind == kind
    assert ctl.constraint is args["constraint"].nominal
    x = ctl.initial_state()
    out = ctl.compute(0.0, [0.524, 0.913], [0.0, 0.0], x)
    assert out.tau.shape == (2,)
    assert ctl.derivative(out, [5.0]).shape == x.shape


def test_unknown_kind_lists_the_valid_ones(args):
    with pytest.raises(
        ControlError, match="'computed_torque', 'no_adaptation', 'no_robust', 'paper'"
    ):
        make_controller("pid", **args)
    assert sorted(CONTROLLER_KINDS) == ["computed_torque", "no_adaptation", "no_robust", "paper"]


def test_gains_and_options_as_plain_tables(args):
    ctl = make_controller(
        "paper",
        **{**args, "gains": {"K": 30.0, "M": [5, 2, 2, 4, 1, 1], "theta0": [4, 1, 1, 3, 0, 0]}},
        options={"projection": "simplified", "five_reading": "delta"},
    )
    assert ctl.gains.K[0, 0] == 30.0 and ctl.gains.delta == 5.0
    assert ctl.projection.kind == "simplified"
    with pytest.raises(GainError, match="unknown gain"):
        make_controller("paper", **{**args, "gains": {"Kappa": 1.0}})
