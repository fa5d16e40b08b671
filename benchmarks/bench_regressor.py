"""Benchmark: time per call of the Slotine–Li regressor Y(q, q̇, u, u̇).

Each row is measured beside its floor, the raw Pinocchio calls it makes on the same robot in
the same run (repeats interleaved, so load on the machine hits both alike): the standard
regressor makes two ``pin.computeJointTorqueRegressor`` calls (the polarised Coriolis term of
:class:`holoforce.robot.parameters.StandardParameterization`), so its floor is those two
calls and ``one_call_us`` is one of them alone (issue #2 prints it beside the regressor).
The paper's six-parameter regressor is closed-form: it makes no Pinocchio call (no floor).

Rows: ``regressor/<robot>`` (checked, the public call), ``regressor_unchecked/panda`` and
``paper_regressor/paper_two_link``. Target: ``regressor/panda`` ≤ 15 µs.

Run ``python benchmarks/bench_regressor.py``; :func:`run` returns the rows for
``holoforce bench``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import format_table, make_row, measure

from holoforce.models import PaperTwoLinkParameterization
from holoforce.robot import Robot

#: Target time of one checked ``regressor`` call for the 7-DOF Panda (µs).
PANDA_TARGET_US = 15.0


def _cases(seed: int = 0):
    """(name, function, floor (or None), one-call function, target) per timed function."""
    rng = np.random.default_rng(seed)
    for robot_name in ("panda", "paper_two_link"):
        robot = Robot.load(robot_name)
        q = robot.random_configuration(rng)
        dq, u, du = rng.normal(size=(3, robot.nv))
        model, data = robot.model, robot.model.createData()

        def one(m=model, d=data, q=q, v=dq, a=du, reg=pin.computeJointTorqueRegressor):
            return reg(m, d, q, v, a)

        def two(m=model, d=data, q=q, v=dq, a=du, reg=pin.computeJointTorqueRegressor):
            reg(m, d, q, v, a)
            return reg(m, d, q, v, a)

        p = robot.parameterization
        target = PANDA_TARGET_US if robot_name == "panda" else None
        checked = lambda p=p, s=(q, dq, u, du): p.regressor(*s)  # noqa: E731
        yield f"regressor/{robot_name}", checked, two, one, target
        if robot_name == "panda":
            yield (
                f"regressor_unchecked/{robot_name}",
                lambda p=p, s=(q, dq, u, du): p.regressor_unchecked(*s),
                two,
                one,
                None,
            )
        else:
            paper = PaperTwoLinkParameterization()
            yield (
                f"paper_regressor/{robot_name}",
                lambda p=paper, s=(q, dq, u, du): p.regressor(*s),
                None,
                one,
                None,
            )


def run(number: int = 2000, repeat: int = 15, quick: bool = False, only=None) -> list[dict]:
    """Rows ``{name, median_us, floor_us, ratio, target_us, met, one_call_us}``.

    ``floor_us`` is the two ``pin.computeJointTorqueRegressor`` calls the standard regressor
    makes (``None`` for the closed-form paper regressor); ``one_call_us`` is one such call.
    ``only(name)`` skips the cases it rejects.
    """
    if quick:
        number, repeat = max(number // 4, 200), 7
    rows = []
    for name, fn, floor, one, target in _cases():
        if only is not None and not only(name):
            continue
        fns = [fn, one] if floor is None else [fn, floor, one]
        times = measure(fns, number, repeat)
        median_us, one_us = times[0], times[-1]
        floor_us = None if floor is None else times[1]
        rows.append(make_row(name, median_us, floor_us, target, one_call_us=one_us))
    return rows


def main() -> None:
    print(format_table(run()))


if __name__ == "__main__":
    main()
