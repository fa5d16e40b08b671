"""Benchmark: the simulator's real-time factor, beside the cost of its parts, in one run.

For the paper's arm (``examples/paper_two_link.toml``) and the 7-DOF Panda on a plane
(``examples/panda_plane.toml``), at the scenario's step (the one the step study of
rfc/0003-simulation.md found necessary):

* ``plant_rhs/<robot>/m=1``: one ``TruePlant.solve`` (kinematics, constraint, friction,
  disturbance, M, C q̇ + g, KKT solve); floor: the raw Pinocchio calls it makes
  (``computeJointJacobiansTimeVariation``, ``updateFramePlacements``, the frame Jacobian and
  its time variation, ``crba``, ``nonLinearEffects``);
* ``controller_step/<robot>/m=1``: ``controller.compute`` + ``controller.derivative`` (the
  paper's law); floor: the same kinematics calls plus two ``computeJointTorqueRegressor``;
* ``projection/<robot>/m=1``: ``TruePlant.project`` after a step; floor: kinematics without
  rates and one frame Jacobian;
* ``closed_loop_rhs/<robot>/m=1``: one right-hand side of the closed loop; floor: the plant
  RHS + controller step medians above (the difference is the loop's own overhead);
* ``simulation/<robot>/m=1``: a full run of ``--duration`` simulated seconds (10 s by default):
  ``median_us`` per integration step, ``floor_us`` = 4 closed-loop RHS + 1 projection (RK4),
  and ``realtime_factor`` = simulated / wall time.

States are taken from a short run of each scenario (cycled). Medians over ``repeat``
interleaved repeats. Run ``python benchmarks/bench_simulation.py [--duration S] [--repeats N]``;
:func:`run` returns the rows.
"""

from __future__ import annotations

import argparse
import statistics
import time
import timeit
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin

from holoforce.simulation import build_simulation

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCENARIOS = {"paper_two_link": EXAMPLES / "paper_two_link.toml",
             "panda": EXAMPLES / "panda_plane.toml"}  # fmt: skip
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _per_call_us(fn: Callable[[], object], number: int) -> float:
    return timeit.timeit(fn, number=number) / number * 1e6


def measure(fns: list[Callable[[], object]], number: int, repeat: int) -> list[float]:
    """Median µs per call of each function, repeats interleaved."""
    for fn in fns:
        fn()
    samples: list[list[float]] = [[] for _ in fns]
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            samples[k].append(_per_call_us(fn, number))
    return [statistics.median(s) for s in samples]


class _Cycle:
    """Calls ``fn(state)`` over logged states in turn."""

    def __init__(self, states: list, fn: Callable) -> None:
        self.states, self.fn, self.k = states, fn, 0

    def __call__(self):
        s = self.states[self.k]
        self.k = (self.k + 1) % len(self.states)
        return self.fn(*s)


def _states(sim, samples: int = 200):
    log = build_simulation(sim.scenario, overrides={"simulation.duration": 0.2}).run()
    idx = np.linspace(0, len(log) - 1, samples).astype(int)
    xc0 = sim.controller.initial_state()
    out = []
    for i in idx:
        th, ef = log.theta_hat[i], log.e_f[i]
        xc = np.concatenate([th, ef]) if len(xc0) == len(th) + len(ef) else xc0
        out.append((float(log.t[i]), log.q[i].copy(), log.dq[i].copy(), log.tau[i].copy(), xc))
    return out


def bench_robot(name: str, path: Path, duration: float, number: int, repeat: int,
                sim_repeats: int) -> list[dict]:  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = build_simulation(path, overrides={"simulation.duration": duration})
        states = _states(sim)
    plant, ctrl, loop = sim.plant, sim.controller, sim.loop
    model, data = plant.robot.model, plant.robot.model.createData()
    fid = plant.robot.frame_id(sim.constraint.true.frame)
    m = plant.m
    lam = np.full(m, 5.0)

    def plant_rhs(t, q, dq, tau, xc):
        return plant.solve(t, q, dq, tau)

    def plant_floor(t, q, dq, tau, xc):
        pin.computeJointJacobiansTimeVariation(model, data, q, dq)
        pin.updateFramePlacements(model, data)
        pin.getFrameJacobian(model, data, fid, _LWA)
        pin.getFrameJacobianTimeVariation(model, data, fid, _LWA)
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, dq)

    def controller_step(t, q, dq, tau, xc):
        out = ctrl.compute(t, q, dq, xc)
        return ctrl.derivative(out, lam)

    zero = np.zeros(plant.n)

    def controller_floor(t, q, dq, tau, xc):
        pin.computeJointJacobiansTimeVariation(model, data, q, dq)
        pin.updateFramePlacements(model, data)
        pin.getFrameJacobian(model, data, fid, _LWA)
        pin.getFrameJacobianTimeVariation(model, data, fid, _LWA)
        pin.computeJointTorqueRegressor(model, data, q, dq, zero)
        pin.computeJointTorqueRegressor(model, data, q, dq, zero)

    def project(t, q, dq, tau, xc):
        return plant.project(q, dq, t)

    def project_floor(t, q, dq, tau, xc):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        pin.getFrameJacobian(model, data, fid, _LWA)

    def rhs(t, q, dq, tau, xc):
        return loop.rhs(t, loop.pack(q, dq, xc, np.zeros(loop.nl) if loop.nl else None))

    fns = [plant_rhs, plant_floor, controller_step, controller_floor, project, project_floor, rhs]
    med = measure([_Cycle(states, f) for f in fns], number, repeat)
    p, pf, c, cf, pr, prf, r = med
    rows = [
        {"name": f"plant_rhs/{name}/m={m}", "median_us": p, "floor_us": pf},
        {"name": f"controller_step/{name}/m={m}", "median_us": c, "floor_us": cf},
        {"name": f"projection/{name}/m={m}", "median_us": pr, "floor_us": prf},
        {"name": f"closed_loop_rhs/{name}/m={m}", "median_us": r, "floor_us": p + c},
    ]
    walls = []
    for _ in range(sim_repeats):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            run_sim = build_simulation(path, overrides={"simulation.duration": duration})
        start = time.perf_counter()
        run_sim.run()
        walls.append(time.perf_counter() - start)
    wall = statistics.median(walls)
    steps = sim.options.n_steps
    rows.append(
        {
            "name": f"simulation/{name}/m={m}",
            "median_us": wall / steps * 1e6,
            "floor_us": 4 * r + pr,
            "realtime_factor": duration / wall,
            "step": sim.options.step,
            "duration": duration,
        }
    )
    return rows


def run(duration: float = 10.0, number: int = 200, repeat: int = 7, sim_repeats: int = 1,
        robots: tuple[str, ...] = tuple(SCENARIOS)) -> list[dict]:  # fmt: skip
    """All rows (see the module docstring)."""
    rows: list[dict] = []
    for name in robots:
        rows += bench_robot(name, SCENARIOS[name], duration, number, repeat, sim_repeats)
    for row in rows:
        row["ratio"] = row["median_us"] / row["floor_us"]
    return rows


def _table(rows: list[dict]) -> str:
    lines = [f"{'name':36s} {'median_us':>11s} {'floor_us':>10s} {'ratio':>7s} {'RTF':>6s}"]
    for r in rows:
        rtf = f"{r['realtime_factor']:.2f}" if "realtime_factor" in r else ""
        lines.append(
            f"{r['name']:36s} {r['median_us']:11.1f} {r['floor_us']:10.1f} "
            f"{r['ratio']:7.2f} {rtf:>6s}"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="simulated s (default 10)")
    parser.add_argument("--repeats", type=int, default=1, help="full runs per robot (default 1)")
    parser.add_argument("--robot", action="append", choices=sorted(SCENARIOS), help="only these")
    args = parser.parse_args()
    robots = tuple(args.robot) if args.robot else tuple(SCENARIOS)
    print(_table(run(duration=args.duration, sim_repeats=args.repeats, robots=robots)))


if __name__ == "__main__":
    main()
