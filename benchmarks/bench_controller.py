"""Benchmark: one step of the paper's law, ``compute`` + ``derivative``, per robot and m.

A step is what a simulator or a real-time loop does per control sample: ``out =
controller.compute(t, q, q̇, x)`` then ``controller.derivative(out, λ)``. The states follow a
smooth motion on the constraint (q1 a slow sinusoid sampled at 1 kHz, cycled), so ψ*'s warm
start behaves as in a control loop.

The floor is the raw Pinocchio work the step makes, measured in the same run (repeats
interleaved) on a separate ``pin.Data``:

* the regressor Y: ``computeJointTorqueRegressor`` twice (the polarised Coriolis term of
  :class:`~holoforce.robot.parameters.StandardParameterization`; the paper's six-parameter Y
  is closed-form, no Pinocchio call);
* the constraint kinematics: ``computeJointJacobiansTimeVariation`` +
  ``updateFramePlacements`` + ``getFrameJacobian`` + ``getFrameJacobianTimeVariation``;
* one ``computeFrameJacobian`` per ``constraint.residual`` call the step makes, counted
  during the run (:func:`residual_calls`): with ``jacobian_at="nominal_manifold"`` (the
  default: the paper's J*(q1) at q2 = ψ*(q1, t)) ψ*'s Newton evaluations, whose first is
  A*(q) at the measured q, plus A*(q_m) when Newton's last step was certified without one.

Rows: ``controller_step/<robot>/m=<m>`` (default options) and
``controller_step_measured/<robot>/m=<m>`` (``jacobian_at="measured"``: J* at the measured q,
no ψ* solve), each with ``median_us``, ``floor_us``, ``ratio``. The target is ≤ 40 µs for
the Panda on a plane (m = 1), i.e. within 3× of its floor (``target_ratio``).

Run ``python benchmarks/bench_controller.py``; :func:`run` returns the rows.
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import cycle as _cycle
from common import (
    format_table,
    make_row,
    measure_pair,
    per_call_us,
    print_breakdown,
    trajectory,
)

from holoforce.constraints import load_constraint
from holoforce.control import Gains, RobustAdaptiveController
from holoforce.models.paper_two_link import PaperTwoLinkParameterization
from holoforce.robot import Robot
from holoforce.robot.parameters import StandardParameterization
from holoforce.signals import Sinusoid

#: Target for one step of the law on the Panda with a plane (µs), and as a multiple of its floor.
PANDA_TARGET_US = 40.0
PANDA_TARGET_RATIO = 3.0

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _cases():
    panda = Robot.from_example("panda")
    paper = Robot.load("paper_two_link")
    std = StandardParameterization(panda)
    yield "panda/m=1", panda, std, load_constraint("panda_tilted_moving_plane", panda).nominal
    yield "panda/m=2", panda, std, load_constraint("panda_line", panda).nominal
    yield (
        "paper_two_link/m=1",
        paper,
        PaperTwoLinkParameterization(),
        load_constraint("paper_vertical_line", paper).nominal,
    )


def make_controller(robot, param, constraint, options):
    part = constraint.partition
    q1_ref = constraint.reference_q[part.q1]
    q1d = Sinusoid(q1_ref, 0.1, 1.0)
    lam_d = Sinusoid(5.0, 1.0, 1.0 + np.arange(constraint.m))
    gains = Gains.paper() if param.size == 6 else Gains(Lambda_m=5.0, K=2.0, Pm=1.0, km=1.0)
    return RobustAdaptiveController(robot, param, constraint, q1d, lam_d, gains, options)


def step_function(ctl, states):
    nxt = _cycle(states)
    x = ctl.initial_state()
    lam = np.full(ctl.m, 5.0)
    compute, derivative = ctl.compute, ctl.derivative

    def step():
        t, q, dq, _ = nxt()
        return derivative(compute(t, q, dq, x), lam)

    return step


def floor_function(robot, param, constraint, states, frame_jacobians: int):
    """The raw Pinocchio calls of one step, on the same states, in a separate data."""
    model = robot.model
    data = model.createData()
    fid = constraint.frame_id
    nxt = _cycle(states)
    cjjtv, ufp = pin.computeJointJacobiansTimeVariation, pin.updateFramePlacements
    gfj, gfjtv = pin.getFrameJacobian, pin.getFrameJacobianTimeVariation
    cfj, reg = pin.computeFrameJacobian, pin.computeJointTorqueRegressor
    pinocchio_regressor = isinstance(param, StandardParameterization)
    extra = range(frame_jacobians)

    def floor():
        _, q, dq, _ = nxt()
        for _ in extra:
            cfj(model, data, q, fid, _LWA)
        cjjtv(model, data, q, dq)
        ufp(model, data)
        gfj(model, data, fid, _LWA)
        gfjtv(model, data, fid, _LWA)
        if pinocchio_regressor:
            reg(model, data, q, dq, dq)
            reg(model, data, q, dq, dq)

    return floor


def residual_calls(ctl, states) -> float:
    """Mean ``constraint.residual`` calls (one ``computeFrameJacobian`` each) per step.

    Counts every φ evaluation the step makes outside the Configuration pass: ψ*'s Newton
    iterations and the law's own A*(q) or A*(q_m).
    """
    c = ctl.constraint
    original = c.residual
    count = [0]

    def counted(q, t):
        count[0] += 1
        return original(q, t)

    c.residual = counted
    try:
        step = step_function(ctl, states)
        for _ in range(len(states)):
            step()
    finally:
        del c.residual
    return count[0] / len(states)


def run(number: int = 1000, repeat: int = 11, quick: bool = False, only=None) -> list[dict]:
    """Rows ``{name, median_us, floor_us, ratio, target_us, met, frame_jacobians}``.

    ``quick``: fewer calls per repeat; ``only(name)`` skips the cases it rejects.
    """
    if quick:
        number, repeat = max(number // 4, 200), 7
    rows = []
    for case, robot, param, constraint in _cases():
        states = None
        for prefix, options in (
            ("controller_step", {}),
            ("controller_step_measured", {"jacobian_at": "measured"}),
        ):
            name = f"{prefix}/{case}"
            if only is not None and not only(name):
                continue
            states = states or trajectory(constraint)
            ctl = make_controller(robot, param, constraint, options)
            extra = round(residual_calls(ctl, states))  # ψ* Newton + A*(q) / A*(q_m)
            fn = step_function(ctl, states)
            floor = floor_function(robot, param, constraint, states, extra)
            median_us, floor_us = measure_pair(fn, floor, number, repeat)
            panda_plane = case == "panda/m=1" and prefix == "controller_step"
            row = make_row(
                name,
                median_us,
                floor_us,
                PANDA_TARGET_US if panda_plane else None,
                frame_jacobians=extra,
            )
            if panda_plane:
                row["target_ratio"] = PANDA_TARGET_RATIO
                row["met"] = bool(row["met"] and row["ratio"] <= PANDA_TARGET_RATIO)
            rows.append(row)
    return rows


def breakdown(number: int = 1000, repeat: int = 7) -> list[tuple[str, float]]:
    """Where the time of the Panda plane step goes (µs, each part timed alone)."""
    from holoforce.robot import Configuration

    _, robot, param, c = next(_cases())
    states = trajectory(c)
    t, q, dq, q1 = states[0]
    ctl = make_controller(robot, param, c, {})
    x = ctl.initial_state()
    out = ctl.compute(t, q, dq, x)
    lam = np.full(ctl.m, 5.0)
    nom = ctl.nominal_terms(q, dq, t)
    u = nom.J @ np.ones(ctl.n1)
    parts = {
        "references q1d(t), λd(t)": lambda: ctl.references(t),
        "ψ*(q1, t) from the measured q2": lambda: c.psi(q1, t, q2_guess=q[c.partition.q2]),
        "constraint.residual (J*(q_m) or A*(q))": lambda: c.residual(q, t),
        "evaluate at (q_m, q̇_m) + J, J̇ (_terms_at)": lambda: ctl._terms_at(q, dq, t, q, dq),
        "  of which Configuration": lambda: Configuration(robot, q, dq, check=False),
        "  of which constraint.evaluate": lambda: c.evaluate(
            Configuration(robot, q, dq, check=False), t
        ),
        "nominal_terms (default options)": lambda: ctl.nominal_terms(q, dq, t),
        "regressor Y": lambda: param.regressor_unchecked(q, dq, u, u),
        "derivative": lambda: ctl.derivative(out, lam),
        "compute (default options)": lambda: ctl.compute(t, q, dq, x),
    }
    result = []
    for label, fn in parts.items():
        fn()
        result.append((label, statistics.median(per_call_us(fn, number) for _ in range(repeat))))
    return result


def main() -> None:
    title = "Panda plane step (default options), by part (µs):"
    print_breakdown(format_table(run()), title, breakdown(), 46)


if __name__ == "__main__":
    main()
