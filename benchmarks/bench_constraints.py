"""Benchmark: one control step of a constraint: φ, A, warm ψ, J, J̇, v together.

A step is what a controller and a plant need at each sample (docs/theory.md#constrained-dynamics):
``st = constraint.state(q, q̇, t)`` (φ, A, ∂φ/∂t, Ȧ, drift, J, v), ``st.J_dot`` and
``constraint.psi(q1, t)`` warm-started from the previous step. The states follow a smooth
motion on the constraint sampled at 1 kHz (q1 a slow sinusoid, the surface moving as its
definition says), cycled so that ψ's warm start is what it is in a control loop.

The floor is the Pinocchio work that the step cannot avoid, measured in the same run on the
same states (repeats interleaved): ``computeJointJacobiansTimeVariation`` +
``updateFramePlacements`` + ``getFrameJacobian`` + ``getFrameJacobianTimeVariation`` for the
state, and ``computeFrameJacobian`` once per φ evaluation of ψ's Newton iteration (the count
is measured during the run: one to check the predicted warm start, one per Newton step).

Rows (``median_us`` per step, ``floor_us``, ``ratio``):

* ``constraint_step/panda/m=1``: ``constraints/panda_tilted_moving_plane.toml`` (nominal:
  a tilted plane moving along its normal, contact point offset from ``panda_hand``);
* ``constraint_step/panda/m=2``: ``constraints/panda_line.toml`` (nominal);
* ``constraint_step/paper_two_link/m=1``: ``constraints/paper_vertical_line.toml`` (true:
  the moving wall on the arm with l1 = 0.95).

Run ``python benchmarks/bench_constraints.py``; :func:`run` returns the rows.
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import cycle as _cycle
from common import format_table as _format_rows
from common import make_row, measure_pair, per_call_us, print_breakdown, trajectory

from holoforce.constraints import load_constraint
from holoforce.robot import Configuration, Robot

#: Target time of one step for the Panda on a plane (µs).
PANDA_TARGET_US = 20.0

#: Control period (s) and number of steps of the cycled motion.

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def step_function(constraint, states):
    """One control step: state (φ, A, J, v), J̇ and warm ψ."""
    next_state = _cycle(states)
    state, psi = constraint.state, constraint.psi

    def step():
        t, q, dq, q1 = next_state()
        st = state(q, dq, t)
        st.J_dot  # noqa: B018 (computed on access)
        return psi(q1, t)

    return step


def floor_function(constraint, states, psi_evaluations: int):
    """The Pinocchio calls a step needs, on the same states, in a separate data."""
    robot = constraint.robot
    model, data = robot.model, robot.model.createData()
    fid = constraint.frame_id
    next_state = _cycle(states)
    cjjtv, ufp = pin.computeJointJacobiansTimeVariation, pin.updateFramePlacements
    gfj, gfjtv = pin.getFrameJacobian, pin.getFrameJacobianTimeVariation
    cfj = pin.computeFrameJacobian
    evals = range(psi_evaluations)

    def floor():
        _, q, dq, _ = next_state()
        cjjtv(model, data, q, dq)
        ufp(model, data)
        gfj(model, data, fid, _LWA)
        gfjtv(model, data, fid, _LWA)
        for _ in evals:
            cfj(model, data, q, fid, _LWA)

    return floor


def psi_evaluations(constraint, states) -> float:
    """Mean number of φ evaluations per warm ψ call along the cycled motion."""
    step = step_function(constraint, states)
    counts = []
    for _ in range(len(states)):
        step()
        counts.append(constraint.last_psi_evaluations)
    return float(np.mean(counts))


def _cases():
    panda = Robot.from_example("panda")
    paper = Robot.load("paper_two_link")
    yield "constraint_step/panda/m=1", load_constraint("panda_tilted_moving_plane", panda).nominal
    yield "constraint_step/panda/m=2", load_constraint("panda_line", panda).nominal
    yield "constraint_step/paper_two_link/m=1", load_constraint("paper_vertical_line", paper).true


def run(number: int = 2000, repeat: int = 15, quick: bool = False, only=None) -> list[dict]:
    """Rows ``{name, median_us, floor_us, ratio, target_us, met, psi_evaluations}``.

    ``quick``: fewer calls per repeat; ``only(name)`` skips the cases it rejects.
    """
    if quick:
        number, repeat = max(number // 4, 200), 7
    rows = []
    for name, constraint in _cases():
        if only is not None and not only(name):
            continue
        states = trajectory(constraint)
        evaluations = psi_evaluations(constraint, states)
        fn = step_function(constraint, states)
        floor = floor_function(constraint, states, round(evaluations))
        median_us, floor_us = measure_pair(fn, floor, number, repeat)
        target = PANDA_TARGET_US if name.endswith("panda/m=1") else None
        rows.append(make_row(name, median_us, floor_us, target, psi_evaluations=evaluations))
    return rows


def breakdown(number: int = 2000, repeat: int = 9) -> list[tuple[str, float]]:
    """Where the time of the Panda plane step goes: its parts on the same cycled states (µs)."""
    panda = Robot.from_example("panda")
    c = load_constraint("panda_tilted_moving_plane", panda).nominal
    states = trajectory(c)
    model, data = panda.model, panda.model.createData()

    def cycled(body):
        next_state = _cycle(states)
        return lambda: body(*next_state())

    fid = c.frame_id
    parts = {
        "input checks": cycled(lambda t, q, dq, q1: c._check_state(q, dq, t)),
        "Configuration (Pinocchio kinematics)": cycled(
            lambda t, q, dq, q1: Configuration(panda, q, dq, check=False)
        ),
        "evaluate (φ, A, ∂φ/∂t, Ȧ, drift)": cycled(
            lambda t, q, dq, q1: c.evaluate(Configuration(panda, q, dq, check=False), t)
        ),
        "state (+ J, v)": cycled(lambda t, q, dq, q1: c.state(q, dq, t)),
        "state + J_dot": cycled(lambda t, q, dq, q1: c.state(q, dq, t).J_dot),
        "psi (warm)": cycled(lambda t, q, dq, q1: c.psi(q1, t)),
        "one residual (Newton evaluation)": cycled(lambda t, q, dq, q1: c.residual(q, t)),
        "computeFrameJacobian alone": cycled(
            lambda t, q, dq, q1: pin.computeFrameJacobian(model, data, q, fid, _LWA)
        ),
        "full step": step_function(c, states),
    }
    out = []
    for label, fn in parts.items():
        c.reset_warm_start()
        fn()
        out.append((label, statistics.median(per_call_us(fn, number) for _ in range(repeat))))
    return out


def format_table(rows: list[dict]) -> str:
    """A plain-text table of :func:`run`'s rows (with the ψ evaluations per step)."""
    if rows and "psi_evaluations" not in rows[0]:
        return _format_rows(rows)
    lines = [
        f"{'name':38s} {'median µs':>10s} {'floor µs':>10s} {'ratio':>6s} {'ψ evals':>8s}  target"
    ]
    for r in rows:
        target = "" if r["target_us"] is None else f"≤ {r['target_us']:g} µs: "
        verdict = "" if r["met"] is None else ("met" if r["met"] else "NOT met")
        lines.append(
            f"{r['name']:38s} {r['median_us']:10.2f} {r['floor_us']:10.2f} "
            f"{r['ratio']:6.2f} {r['psi_evaluations']:8.2f}  {target}{verdict}"
        )
    return "\n".join(lines)


def main() -> None:
    print_breakdown(format_table(run()), "Panda plane step, by part (µs):", breakdown(), 40)


if __name__ == "__main__":
    main()
