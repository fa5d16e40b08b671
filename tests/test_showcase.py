"""The showcase scenarios (rfc/0009-showcase.md): n-DOF arms on uncertain surfaces.

Fast checks: each scenario builds, its q1d is a task-space path with the partition its file
states, and its gains satisfy (14)–(16) and certify γ through LMI (22) with the bounds written
in the file. Validation (closed loop, a short run): the loop converges to the bounds the RFC
states, under the scenario's uncertainty.
"""

import functools

import numpy as np
import pytest

from holoforce.control import Gains, certify, check_conditions
from holoforce.reference.task_space import TaskSpaceTrajectory
from holoforce.scenario import load_scenario
from holoforce.simulation import build_simulation, simulate

#: scenario → (q2 joints, the bounds of rfc/0009 for the short run: max |e_m| after the
#: transient (rad), max |λ̃| after it (N), max |φ_true| (m)).
SHOWCASE = {
    "panda_wipe_plane": (["panda_joint4"], 4e-3, 2.5, 1e-9),
    "panda_slot_line": (["panda_joint2", "panda_joint4"], 4e-3, 2.0, 1e-9),
    "ur5_sphere": (["elbow_joint"], 8e-3, 2.0, 1e-9),
}

#: The short closed-loop run of the validation tests (s) and where its transient ends.
DURATION = 2.5
TRANSIENT = 1.0



@pytest.mark.parametrize("name", sorted(SHOWCASE))
def test_scenario_builds_with_its_partition_and_a_task_space_q1d(name):
    sim = build_simulation(f"examples/{name}.toml", overrides={"simulation.duration": 0.2})
    q2_names = SHOWCASE[name][0]
    _, q2 = sim.constraint.nominal.partition.names(sim.robot.joint_names)
    assert list(q2) == q2_names
    assert isinstance(sim.q1d, TaskSpaceTrajectory)
    assert sim.q1d.size == sim.robot.nv - len(q2_names)
    assert sim.q1d.report.max_path_error < 1e-6
    assert sim.q1d.report.min_limit_margin > 0.1


@pytest.mark.parametrize("name", sorted(SHOWCASE))
def test_gains_satisfy_lemma_1_and_certify_gamma(name):
    scn = load_scenario(f"examples/{name}.toml")
    gains = Gains.from_dict(scn.get("controller.gains"))
    sim = build_simulation(scn.with_overrides({"simulation.duration": 0.2}))
    n1, m = sim.robot.nv - sim.constraint.m, sim.constraint.m
    conditions = check_conditions(gains, gains.k_bar, gains.d3_bar, n1, m)
    assert all(c.holds for c in conditions), [str(c) for c in conditions]
    assert certify(gains, gains.k_bar, gains.d3_bar, None, n1, m).gamma >= gains.gamma


@functools.cache
def _run(name):
    log = simulate(f"examples/{name}.toml", overrides={"simulation.duration": DURATION})
    assert log.t[-1] == pytest.approx(DURATION)
    assert not log.meta.get("diverged")
    return log


@pytest.mark.validation
@pytest.mark.parametrize("name", sorted(SHOWCASE))
def test_closed_loop_converges_to_the_stated_bounds(name):
    _, e_max, lam_max, phi_max = SHOWCASE[name]
    log = _run(name)
    after = log.t >= TRANSIENT
    lam_err = np.abs(log.lam_d - log.lam)
    assert np.isfinite(log.q).all() and np.isfinite(log.tau).all()
    assert np.abs(log.e_m[after]).max() <= e_max
    assert lam_err[after].max() <= lam_max
    assert np.abs(log.phi).max() <= phi_max
    # converging, not just bounded: the force error starts larger than it ends up
    assert lam_err[after].max() < lam_err[0].max()
    # the projection (11) keeps every estimate within M_i + ε (Pomet–Praly property (a))
    bounds = log.records.theta_bounds
    epsilon = load_scenario(f"examples/{name}.toml").get("controller.gains.epsilon")
    assert np.all(np.abs(log.theta_hat) < bounds + epsilon)


@pytest.mark.validation
def test_the_ur5_motion_error_converges_from_its_offset_start():
    log = _run("ur5_sphere")
    e = np.abs(log.e_m).max(axis=1)
    assert e[0] > 0.1  # the circle starts 8 cm from the reference pose
    assert e[log.t >= 0.5].max() < 0.05 * e[0]
