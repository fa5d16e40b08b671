"""Benchmark: time per call of the Slotine–Li regressor Y(q, q̇, u, u̇).

Each row is measured beside its floor, one ``pin.computeJointTorqueRegressor`` call on the
same robot in the same run (repeats interleaved, so load on the machine hits both alike).
The standard regressor needs two such calls (see
:class:`holoforce.robot.parameters.StandardParameterization`), so its ratio cannot go below 2.

Run ``python benchmarks/bench_regressor.py``; :func:`run` returns the rows for
``holoforce bench``.
"""

from __future__ import annotations

import statistics
import timeit
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from holoforce.models import PaperTwoLinkParameterization
from holoforce.robot import Robot

#: Target time of one checked ``regressor`` call for the 7-DOF Panda (µs).
PANDA_TARGET_US = 15.0


def _per_call_us(fn: Callable[[], object], number: int) -> float:
    return timeit.timeit(fn, number=number) / number * 1e6


def measure(
    fn: Callable[[], object], floor: Callable[[], object], number: int, repeat: int
) -> tuple[float, float]:
    """Median µs per call of ``fn`` and of ``floor``, repeats interleaved."""
    fn(), floor()  # warm up
    times, floors = [], []
    for _ in range(repeat):
        times.append(_per_call_us(fn, number))
        floors.append(_per_call_us(floor, number))
    return statistics.median(times), statistics.median(floors)


def _cases(seed: int = 0):
    rng = np.random.default_rng(seed)
    for robot_name in ("panda", "paper_two_link"):
        robot = Robot.load(robot_name)
        q = robot.random_configuration(rng)
        dq, u, du = rng.normal(size=(3, robot.nv))
        data = robot.model.createData()

        def floor(m=robot.model, d=data, q=q, v=dq, a=du):
            return pin.computeJointTorqueRegressor(m, d, q, v, a)

        p = robot.parameterization
        target = PANDA_TARGET_US if robot_name == "panda" else None
        yield (
            f"regressor/{robot_name}",
            lambda p=p, s=(q, dq, u, du): p.regressor(*s),
            floor,
            target,
        )
        if robot_name == "panda":
            yield (
                f"regressor_unchecked/{robot_name}",
                lambda p=p, s=(q, dq, u, du): p.regressor_unchecked(*s),
                floor,
                None,
            )
        else:
            paper = PaperTwoLinkParameterization()
            yield (
                f"paper_regressor/{robot_name}",
                lambda p=paper, s=(q, dq, u, du): p.regressor(*s),
                floor,
                None,
            )


def run(number: int = 2000, repeat: int = 15) -> list[dict]:
    """Rows ``{name, median_us, floor_us, ratio, target_us, met}``, one per timed function.

    ``floor_us`` is one ``pin.computeJointTorqueRegressor`` call on the same robot;
    ``met`` is ``None`` where no target is set.
    """
    rows = []
    for name, fn, floor, target in _cases():
        median_us, floor_us = measure(fn, floor, number, repeat)
        rows.append(
            {
                "name": name,
                "median_us": median_us,
                "floor_us": floor_us,
                "ratio": median_us / floor_us,
                "target_us": target,
                "met": None if target is None else median_us <= target,
            }
        )
    return rows


def format_table(rows: list[dict]) -> str:
    """A plain-text table of :func:`run`'s rows."""
    lines = [f"{'name':34s} {'median µs':>10s} {'floor µs':>10s} {'ratio':>6s}  target"]
    for r in rows:
        target = "" if r["target_us"] is None else f"≤ {r['target_us']:g} µs: "
        verdict = "" if r["met"] is None else ("met" if r["met"] else "NOT met")
        lines.append(
            f"{r['name']:34s} {r['median_us']:10.2f} {r['floor_us']:10.2f} "
            f"{r['ratio']:6.2f}  {target}{verdict}"
        )
    return "\n".join(lines)


def main() -> None:
    print(format_table(run()))


if __name__ == "__main__":
    main()
