"""Expression constraints shared by the expression kind's tests (test_expression.py, Python;
test_kind_expression.py, the compiled core)."""

from __future__ import annotations

from holoforce.constraints.expression import ExpressionConstraint
from holoforce.robot import Robot


def general_expression(robot: Robot, name: str = "general") -> ExpressionConstraint:
    """Two rows on the UR5 using p (an offset contact point), another frame b, q and t: a
    moving, joint-coupled constraint that exercises every term of A, Ȧ and the drift."""
    return ExpressionConstraint(
        robot,
        "tool0",
        [
            "p[2] - h - a*sin(w*t + p[0]) + 0.1*cos(q[5])",
            "(p[0] - b[0])*(1 + 0.1*q[0]*t) + (p[1] - b[1])**2 - d",
        ],
        frames={"b": "wrist_1_link"},
        params={"h": 0.2, "a": 0.02, "w": 3.0, "d": 0.01},
        local_point=[0.0, 0.01, 0.05],
        name=name,
    )
