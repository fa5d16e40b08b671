"""Benchmark: time per call of the Slotine–Li regressor Y(q, q̇, u, u̇).

Each row is measured beside its floor, the raw Pinocchio calls it makes on the same robot in
the same run (repeats interleaved, so load on the machine hits both alike): the standard
regressor makes two ``pin.computeJointTorqueRegressor`` calls (the polarised Coriolis term of
:class:`holoforce.robot.parameters.StandardParameterization`), so its floor is those two
calls and ``one_call_us`` is one of them alone (issue #2 prints it beside the regressor).
The paper's six-parameter regressor is closed-form: it makes no Pinocchio call (no floor).

Rows: ``regressor/<robot>`` (checked, the public call), ``regressor_unchecked/panda`` and
``paper_regressor/paper_two_link``. Target: ``regressor/panda`` ≤ 15 µs.

The law needs Y only through Y θ̂, Yᵀ J* s and the rows E2ᵀ Y; ``products/panda`` times them by
the recursion (:class:`holoforce.robot.regressor_product.RegressorProducts`, W of two columns,
the law's at m = 1), with ``explicit_us`` the same products of the formed Y in the same run
(``ratio_to_explicit``). ``products/panda (C++)``: the compiled core's recursion, one column,
timed in C++ (``_core.floor_us``'s ``recursion``), against the two joint torque regressors the
explicit form makes (``explicit_us``), both in C++ RNEAs of the Panda (``rneas``,
``explicit_rneas``) measured in the same run.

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


def product_rows(number: int, repeat: int) -> list[dict]:
    """``products/panda`` (Python) and ``products/panda (C++)`` (see the module docstring)."""
    from holoforce.compiled import core_module
    from holoforce.robot.regressor_product import RegressorProducts

    robot = Robot.load("panda")
    p = robot.parameterization
    products = RegressorProducts(p)
    rng = np.random.default_rng(0)
    q = robot.random_configuration(rng)
    dq, u, du = rng.normal(size=(3, robot.nv))
    theta, W = rng.normal(size=p.size), rng.normal(size=(robot.nv, 2))

    def explicit():
        Y = p.regressor_unchecked(q, dq, u, du)
        return Y.dot(theta), Y.T.dot(W)

    rec_us, exp_us = measure([lambda: products(q, dq, u, du, theta, W), explicit], number, repeat)
    rows = [make_row("products/panda", rec_us, None, explicit_us=exp_us,
                     ratio_to_explicit=rec_us / exp_us)]  # fmt: skip
    core, _ = core_module()
    if core is None or not hasattr(core, "floor_us"):
        return rows
    fid = robot.frame_id("panda_hand")
    text = robot.model.saveToString()
    Q = np.array([robot.random_configuration(rng) for _ in range(50)])
    DQ = rng.normal(size=(50, robot.nv))
    cpp = core.floor_us(text, fid, text, fid, Q, DQ, 0, True, number * 5, repeat,
                        recursive=True, product_columns=1)  # fmt: skip
    two = 2.0 * cpp["regressor"]
    rows.append(make_row("products/panda (C++)", cpp["recursion"], None, backend="compiled",
                         explicit_us=two, ratio_to_explicit=cpp["recursion"] / two,
                         rnea_us=cpp["rnea"], rneas=cpp["recursion"] / cpp["rnea"],
                         explicit_rneas=two / cpp["rnea"]))  # fmt: skip
    return rows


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
    if only is None or only("products/panda") or only("products/panda (C++)"):
        rows += [r for r in product_rows(number, repeat) if only is None or only(r["name"])]
    return rows


def main() -> None:
    print(format_table(run()))


if __name__ == "__main__":
    main()
