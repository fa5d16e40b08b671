"""Benchmark: the simulator's real-time factor, beside the cost of its parts, in one run.

For the paper's arm (``examples/paper_two_link.toml``) and the 7-DOF Panda on a plane
(``examples/panda_plane.toml``), at the example's converged step (:data:`CONVERGED_STEP`, from
the step study of rfc/0003-simulation.md and rfc/0008-performance.md):

* ``plant_rhs/<robot>/m=<m>``: one ``TruePlant.solve`` (kinematics, constraint, friction,
  disturbance, M, C q̇ + g, KKT solve); floor: the raw Pinocchio calls it makes
  (``computeJointJacobiansTimeVariation``, ``updateFramePlacements``, the frame Jacobian and
  its time variation, ``crba``, ``nonLinearEffects``). ``plant_rhs/panda/m=2`` is the Panda
  example's true robot and joint friction on the true ``constraints/panda_line.toml`` (no
  surface friction), on states along that line;
* ``controller_step_example/<robot>/m=1``: ``controller.compute`` + ``controller.derivative``
  of the example's own controller (its gains and parameterisation: the Panda example uses base
  parameters); floor: the same kinematics calls plus two ``computeJointTorqueRegressor`` for a
  Pinocchio regressor (``bench_controller.py`` has the controller rows of issue #5);
* ``projection/<robot>/m=1``: ``TruePlant.project`` after a step; floor: kinematics without
  rates and one frame Jacobian;
* ``closed_loop_rhs/<robot>/m=1``: one right-hand side of the closed loop; floor: the plant
  RHS + controller step medians above (the difference is the loop's own overhead);
* ``simulation/<robot>/m=1``: a full run of ``duration`` simulated seconds (10 s by default,
  1 s with ``quick``): ``median_us`` per integration step, ``floor_us`` = 4 closed-loop RHS +
  1 projection (RK4), and ``realtime_factor`` = simulated / wall time (the target for the
  paper's example: ≥ 10).

States are taken from a short run of each scenario (cycled). Medians over ``repeat``
interleaved repeats. Run ``python benchmarks/bench_simulation.py [--duration S] [--repeats N]``;
:func:`run` returns the rows.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import format_table, make_row, measure, time_once, trajectory

from holoforce.constraints import load_constraint
from holoforce.resources import data_dir
from holoforce.simulation import build_simulation
from holoforce.simulation.friction import JointFriction
from holoforce.simulation.plant import TruePlant

EXAMPLES = data_dir("examples")
SCENARIOS = {"paper_two_link": EXAMPLES / "paper_two_link.toml",
             "panda": EXAMPLES / "panda_plane.toml"}  # fmt: skip

#: Each example's converged step (s): its scenario's step. The paper's arm at 1 ms matches
#: 0.25 ms to 0.03 % in its summary metrics (rfc/0003, rfc/0008); the Panda needs 0.5 ms for
#: stability of RK4 (λmin(M_r) ≈ 0.007 kg·m² with K = 20).
CONVERGED_STEP = {"paper_two_link": 1e-3, "panda": 5e-4}

#: Target real-time factor of the paper's example at its converged step.
PAPER_TARGET_RTF = 10.0

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class _Cycle:
    """Calls ``fn(*state)`` over logged states in turn."""

    def __init__(self, states: list, fn) -> None:
        self.states, self.fn, self.k = states, fn, 0

    def __call__(self):
        s = self.states[self.k]
        self.k = (self.k + 1) % len(self.states)
        return self.fn(*s)


def _overrides(name: str, duration: float) -> dict:
    return {"simulation.duration": duration, "simulation.step": CONVERGED_STEP[name]}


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


def _kinematics_floor(model, data, fid):
    def floor(q, dq):
        pin.computeJointJacobiansTimeVariation(model, data, q, dq)
        pin.updateFramePlacements(model, data)
        pin.getFrameJacobian(model, data, fid, _LWA)
        pin.getFrameJacobianTimeVariation(model, data, fid, _LWA)

    return floor


def _plant_functions(plant):
    """(plant RHS, its floor), each f(t, q, q̇, τ, x_c)."""
    model, data = plant.robot.model, plant.robot.model.createData()
    kin = _kinematics_floor(model, data, plant.robot.frame_id(plant.constraint.frame))

    def plant_rhs(t, q, dq, tau, xc):
        return plant.solve(t, q, dq, tau)

    def plant_floor(t, q, dq, tau, xc):
        kin(q, dq)
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, dq)

    return plant_rhs, plant_floor


def bench_robot(name: str, path: Path, duration: float, number: int, repeat: int,
                sim_repeats: int, only=None) -> list[dict]:  # fmt: skip
    m_label = "m=1"
    parts = ("plant_rhs", "controller_step_example", "projection", "closed_loop_rhs")
    wanted = [f"{k}/{name}/{m_label}" for k in parts]
    want_parts = only is None or any(only(w) for w in wanted)
    want_sim = only is None or only(f"simulation/{name}/{m_label}")
    rows: list[dict] = []
    if not (want_parts or want_sim):
        return rows
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = build_simulation(path, overrides=_overrides(name, duration))
        states = _states(sim)
    plant, ctrl, loop = sim.plant, sim.controller, sim.loop
    model, data = plant.robot.model, plant.robot.model.createData()
    fid = plant.robot.frame_id(sim.constraint.true.frame)
    kin = _kinematics_floor(model, data, fid)
    lam = np.full(plant.m, 5.0)
    plant_rhs, plant_floor = _plant_functions(plant)
    pinocchio_regressor = hasattr(sim.parameterization, "standard") or hasattr(
        sim.parameterization, "regressor_unchecked"
    )
    zero = np.zeros(plant.n)

    def controller_step(t, q, dq, tau, xc):
        out = ctrl.compute(t, q, dq, xc)
        return ctrl.derivative(out, lam)

    def controller_floor(t, q, dq, tau, xc):
        kin(q, dq)
        if pinocchio_regressor:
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

    r = pr = None
    if want_parts or want_sim:
        fns = [plant_rhs, plant_floor, controller_step, controller_floor, project, project_floor,
               rhs]  # fmt: skip
        p, pf, c, cf, pr, prf, r = measure([_Cycle(states, f) for f in fns], number, repeat)
        if want_parts:
            rows += [
                make_row(f"plant_rhs/{name}/{m_label}", p, pf),
                make_row(f"controller_step_example/{name}/{m_label}", c, cf),
                make_row(f"projection/{name}/{m_label}", pr, prf),
                make_row(f"closed_loop_rhs/{name}/{m_label}", r, p + c),
            ]
    if want_sim:
        walls = []
        for _ in range(sim_repeats):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                run_sim = build_simulation(path, overrides=_overrides(name, duration))
            walls.append(time_once(run_sim.run))
        wall = statistics.median(walls)
        steps = sim.options.n_steps
        rtf = duration / wall
        row = make_row(
            f"simulation/{name}/{m_label}",
            wall / steps * 1e6,
            4 * r + pr,
            realtime_factor=rtf,
            step=sim.options.step,
            duration=duration,
        )
        if name == "paper_two_link":
            row["target_rtf"] = PAPER_TARGET_RTF
            row["met"] = bool(rtf >= PAPER_TARGET_RTF)
        rows.append(row)
    return rows


def bench_panda_line(number: int, repeat: int) -> list[dict]:
    """``plant_rhs/panda/m=2``: the Panda example's true robot on the true line (m = 2)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = build_simulation(SCENARIOS["panda"], overrides={"simulation.duration": 0.01})
    true = load_constraint("panda_line", sim.robot, true_robot=sim.true_robot).true
    robot = true.robot
    plant = TruePlant(robot, true, friction=JointFriction(robot.nv, viscous=0.05, coulomb=0.1))
    states = []
    for t, q, dq, _ in trajectory(true, steps=200):
        tau = robot.gravity(q)
        states.append((t, q, dq, tau, None))
    plant_rhs, plant_floor = _plant_functions(plant)
    p, pf = measure([_Cycle(states, plant_rhs), _Cycle(states, plant_floor)], number, repeat)
    return [make_row("plant_rhs/panda/m=2", p, pf)]


def run(duration: float = 10.0, number: int = 200, repeat: int = 7, sim_repeats: int = 1,
        robots: tuple[str, ...] = tuple(SCENARIOS), quick: bool = False,
        only=None) -> list[dict]:  # fmt: skip
    """All rows (see the module docstring). ``quick``: 1 s simulations, fewer calls."""
    if quick:
        duration, number, repeat = min(duration, 1.0), max(number // 2, 50), 7
    rows: list[dict] = []
    for name in robots:
        rows += bench_robot(name, SCENARIOS[name], duration, number, repeat, sim_repeats, only)
        if name == "panda" and (only is None or only("plant_rhs/panda/m=2")):
            rows += bench_panda_line(number, repeat)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="simulated s (default 10)")
    parser.add_argument("--repeats", type=int, default=1, help="full runs per robot (default 1)")
    parser.add_argument("--robot", action="append", choices=sorted(SCENARIOS), help="only these")
    args = parser.parse_args()
    robots = tuple(args.robot) if args.robot else tuple(SCENARIOS)
    print(format_table(run(duration=args.duration, sim_repeats=args.repeats, robots=robots)))


if __name__ == "__main__":
    main()
