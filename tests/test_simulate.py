"""The closed loop and simulate(): energy, convergence, seeds, sampling, divergence, errors."""


import numpy as np
import pytest

from holoforce.constraints.loader import load_constraint
from holoforce.control.baselines import ComputedTorqueController
from holoforce.control.controller import Controller, ControlOutput
from holoforce.exceptions import DivergenceError, ScenarioError, SimulationError
from holoforce.robot import PROJECT_URDF_DIR, Robot
from holoforce.signals import Constant, Sinusoid
from holoforce.simulation import (
    ClosedLoop,
    ForceLowPass,
    JointFriction,
    Log,
    MeasurementNoise,
    SimulationOptions,
    TangentialFriction,
    TruePlant,
    build_simulation,
    run,
    simulate,
    sinusoidal_disturbance,
)

PAPER = "examples/paper_two_link.toml"



class ZeroTorque(Controller):
    """τ = 0: the free constrained robot."""

    state_size = 0

    def __init__(self, n):
        self.n = n

    def initial_state(self):
        return np.zeros(0)

    def compute(self, t, q, dq, x):
        return ControlOutput(np.zeros(self.n), t, x)

    def derivative(self, out, lam):
        return np.zeros(0)


class NaNAfter(ZeroTorque):
    """τ = 0 until t_bad, then NaN (a controller that blows up)."""

    def __init__(self, n, t_bad):
        super().__init__(n)
        self.t_bad = t_bad

    def compute(self, t, q, dq, x):
        tau = np.zeros(self.n) if t < self.t_bad else np.full(self.n, np.nan)
        return ControlOutput(tau, t, x)


def _free_setup(which):
    if which == "paper":
        robot = Robot.load("paper_two_link")
        c = load_constraint("paper_vertical_line", robot).nominal  # the fixed wall x = 1
    else:
        robot = Robot.load("panda")
        c = load_constraint("panda_tilted_moving_plane", robot, overrides={"nominal.motion": 0.0})
        c = c.nominal  # a fixed tilted plane
    plant = TruePlant(robot, c)
    n, m = robot.nv, c.m
    q0 = c.on_manifold(c.reference_q[c.partition.q1] + 0.05, 0.0)
    st = c.state(q0, None, 0.0)
    dq0 = st.J @ np.random.default_rng(0).normal(scale=0.5, size=n - m) + st.v
    loop = ClosedLoop(plant, ZeroTorque(n), Constant(np.zeros(n - m)), Constant(np.zeros(m)))
    return plant, loop, q0, dq0


def _energy(plant, log):
    return np.array([plant.energy(q, dq) for q, dq in zip(log.q, log.dq, strict=True)])


@pytest.mark.parametrize("which", ["paper", "panda"])
def test_free_motion_conserves_energy_and_stays_on_the_constraint(which):
    plant, loop, q0, dq0 = _free_setup(which)
    log = run(loop, q0, dq0, SimulationOptions(duration=10.0, step=2e-3, log_every=10))
    assert log.t[-1] == pytest.approx(10.0)
    assert np.abs(log.phi).max() < 1e-9
    E = _energy(plant, log)
    kinetic = np.array(
        [0.5 * dq @ plant.mass_matrix(q) @ dq for q, dq in zip(log.q, log.dq, strict=True)]
    )
    # the arm falls along the constraint: energy moves between kinetic and potential ...
    assert kinetic.max() > 1.0
    # ... and is kept to the integrator's accuracy (RK4, h = 2 ms)
    assert np.abs(E - E[0]).max() < 1e-4 * kinetic.max()


def test_energy_error_shrinks_at_fourth_order():
    plant, loop, q0, dq0 = _free_setup("paper")
    drift = []
    for h in (4e-3, 2e-3):
        log = run(loop, q0, dq0, SimulationOptions(duration=2.0, step=h))
        E = _energy(plant, log)
        drift.append(np.abs(E - E[0]).max())
    assert drift[0] / drift[1] > 12.0  # 2⁴ = 16


def test_without_projection_baumgarte_holds_the_constraint():
    _, loop, q0, dq0 = _free_setup("paper")
    log = run(loop, q0, dq0, SimulationOptions(duration=2.0, step=1e-3, project_every_step=False))
    assert 1e-14 < np.abs(log.phi).max() < 1e-6


class IntegralLogged(ComputedTorqueController):
    """The computed-torque baseline, logging its force integral z = ∫λ̃ dt as ``e_f``."""

    def compute(self, t, q, dq, x):
        out = super().compute(t, q, dq, x)
        out.signals["e_f"] = out.signals["lam_int"]
        return out


def _smooth_loop(control_rate=0.0):
    """The paper arm on the true moving wall, smooth plant (no sign terms), computed torque."""
    robot = Robot.load("paper_two_link")
    uc = load_constraint("paper_vertical_line", robot)
    true = uc.true
    plant = TruePlant(
        true.robot,
        true,
        friction=JointFriction(2, viscous=0.2),
        tangential_friction=TangentialFriction("ee", viscous=0.1),
        disturbance=sinusoidal_disturbance(2, 0.2, 20.0),
    )
    q1d, lamd = Sinusoid(np.pi / 4, 0.5, 1.0), Sinusoid(5.0, 1.0, 1.0)
    # Kp = Λm² = 100, Kd = 2Λm = 20, ki = kf = 20; J*, J̇*, M*, h* at the measured state
    gains = {"Lambda_m": 10.0, "kf": 20.0}
    options = {"jacobian_at": "measured", "evaluate_at": "measured"}
    ctrl = IntegralLogged(robot, None, uc.nominal, q1d, lamd, gains, options)
    loop = ClosedLoop(plant, ctrl, q1d, lamd)
    q0, dq0 = plant.initial_state([0.524, 0.913], [0.0, 0.0])
    return loop, q0, dq0


def test_closed_loop_converges_at_fourth_order_in_the_step():
    loop, q0, dq0 = _smooth_loop()
    final = {}
    for h in (4e-3, 2e-3, 1e-3, 5e-4):
        log = run(loop, q0, dq0, SimulationOptions(duration=0.5, step=h))
        final[h] = np.concatenate([log.q[-1], log.dq[-1], log.lam[-1], log.e_f[-1]])
    ref = final[5e-4]
    err = [np.abs(final[h] - ref).max() for h in (4e-3, 2e-3, 1e-3)]
    # errors against h/8 (h/4 for the last): ratios near 16 for a 4th-order method
    assert err[0] / err[1] > 12.0
    assert err[1] / err[2] > 12.0


def test_sampled_controller_holds_the_torque():
    loop, q0, dq0 = _smooth_loop()
    opts = SimulationOptions(duration=0.05, step=5e-4, control_rate=500.0)
    log = run(loop, q0, dq0, opts)
    tau = log.tau
    # 4 steps per sample: the torque changes only at the samples
    changes = np.flatnonzero(np.any(np.diff(tau, axis=0) != 0, axis=1)) + 1
    assert set(changes.tolist()) <= set(range(0, len(tau), 4))
    assert len(changes) >= 10
    # the controller's integral state jumps by T·ẋ_c at the samples: e_f is piecewise constant
    assert np.all(np.diff(log.e_f[:4, 0]) == 0)


def test_sampled_control_converges_to_continuous_as_the_rate_grows():
    loop, q0, dq0 = _smooth_loop()
    base = run(loop, q0, dq0, SimulationOptions(duration=0.25, step=5e-4))
    gaps = []
    for rate in (200.0, 1000.0):
        log = run(loop, q0, dq0, SimulationOptions(duration=0.25, step=5e-4, control_rate=rate))
        gaps.append(np.abs(log.q - base.q).max())
    assert gaps[1] < gaps[0] / 3.0  # ZOH error is first order in the period (5× here)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"step": 2e-3, "control_rate": 1000.0}, "a step larger than the control period"),
        ({"duration": 2.0, "step": 4e-4, "control_rate": 1000.0}, "must divide the control"),
        ({"duration": 1.0, "step": 3e-3}, "not a whole number of steps"),
        ({"integrator": "euler"}, r"integrator must be one of \[.rk4."),
        ({"log_every": 0}, "log_every"),
        ({"step": -1e-3}, "step"),
    ],
)
def test_bad_simulation_options(kwargs, match):
    with pytest.raises(SimulationError, match=match):
        SimulationOptions(**kwargs)


def test_a_nan_torque_stops_the_run_and_keeps_the_log():
    plant, _, q0, dq0 = _free_setup("paper")
    loop = ClosedLoop(plant, NaNAfter(2, 0.1), Constant(np.zeros(1)), Constant(np.zeros(1)))
    with pytest.raises(DivergenceError, match=r"diverged at t = 0.1") as info:
        run(loop, q0, dq0, SimulationOptions(duration=1.0, step=1e-3))
    err = info.value
    assert err.time == pytest.approx(0.1)
    assert isinstance(err.log, Log)
    assert 95 <= len(err.log) <= 101
    assert np.isfinite(err.log.q).all()
    assert err.log.meta["diverged"]["time"] == pytest.approx(0.1)


class RaiseAfter(ZeroTorque):
    """τ = 0 until t_bad, then raises (a user's controller with a bug, or a Ctrl-C)."""

    def __init__(self, n, t_bad, error):
        super().__init__(n)
        self.t_bad, self.error = t_bad, error

    def compute(self, t, q, dq, x):
        if t >= self.t_bad:
            raise self.error
        return super().compute(t, q, dq, x)


def test_any_exception_of_user_code_keeps_the_log_and_names_the_function():
    from holoforce.exceptions import UserCodeError

    plant, _, q0, dq0 = _free_setup("paper")
    broken = RaiseAfter(2, 0.1, RuntimeError("sensor cable unplugged"))
    loop = ClosedLoop(plant, broken, Constant(np.zeros(1)), Constant(np.zeros(1)))
    with pytest.raises(UserCodeError, match="RuntimeError: sensor cable unplugged") as info:
        run(loop, q0, dq0, SimulationOptions(duration=1.0, step=1e-3))
    err = info.value
    assert isinstance(err, DivergenceError)  # every handler of a stopped run keeps the log
    assert err.function.startswith("compute() at ") and "test_simulate.py" in err.function
    assert err.function in str(err)
    assert 0.099 <= err.time <= 0.1 and 95 <= len(err.log) <= 101  # in the step from 0.099
    assert isinstance(err.__cause__, RuntimeError)


def test_ctrl_c_keeps_the_log_and_is_still_an_interrupt():
    from holoforce.exceptions import RunInterrupted

    plant, _, q0, dq0 = _free_setup("paper")
    loop = ClosedLoop(plant, RaiseAfter(2, 0.05, KeyboardInterrupt()), Constant(np.zeros(1)),
                      Constant(np.zeros(1)))  # fmt: skip
    with pytest.raises(KeyboardInterrupt) as info:
        run(loop, q0, dq0, SimulationOptions(duration=1.0, step=1e-3))
    assert isinstance(info.value, RunInterrupted)
    assert 45 <= len(info.value.log) <= 51 and 0.049 <= info.value.time <= 0.05


def test_a_torque_beyond_the_bound_stops_the_scenario():
    ramp = {"kind": "polynomial", "coefficients": [5.0, 0.0, 2000.0]}  # λd = 5 + 2000 t²
    with pytest.raises(DivergenceError, match="exceeds max_torque") as info:
        simulate(PAPER, overrides={"simulation.duration": 0.5, "simulation.max_torque": 150.0,
                                   "desired.lambda": ramp})
    log = info.value.log
    assert log is not None
    assert log.t[-1] == pytest.approx(info.value.time)
    assert 0.05 < log.t[-1] < 0.5
    assert np.abs(log.tau[:-1]).max() <= 150.0 < np.abs(log.tau[-1]).max()


def test_paper_scenario_runs_and_logs_every_array():
    log = simulate(PAPER, overrides={"simulation.duration": 0.05})
    n, m, r = 2, 1, 6
    N = len(log)
    assert N == 51  # 0.05 s at 1 ms steps, log_every = 1, plus t = 0
    shapes = {
        "q": n, "dq": n, "lam": m, "lam_d": m, "q1d": n - m, "dq1d": n - m, "tau": n,
        "theta_hat": r, "e_m": n - m, "s": n - m, "e_f": m, "phi": m,
    }  # fmt: skip
    for name, width in shapes.items():
        assert log[name].shape == (N, width), name
    # projected onto the true wall (docs/example.md#initial-state)
    np.testing.assert_allclose(log.q[0], [0.524, 0.868385], atol=5e-7)
    np.testing.assert_allclose(log.e_m[:, 0], log.q1d[:, 0] - log.q[:, 0])
    np.testing.assert_allclose(log.lam_d[:, 0], 5 + np.sin(log.t))
    np.testing.assert_allclose(log.theta_hat[0], [4, 1, 1, 3, 0, 0])
    assert np.abs(log.phi).max() < 1e-9
    meta = log.meta
    assert meta["scenario_name"] == "paper_two_link"
    assert meta["partition"] == {"q1": [0], "q2": [1]}
    assert meta["controller"]["kind"] == "paper"
    assert meta["choices"]["tangential_friction_direction"] == "tangent"
    assert meta["choices"]["kappa"] == 0.8
    assert meta["true_robot_source"] == "scenario [plant]"
    assert meta["initial"]["q_given"] == [0.524, 0.913]
    assert "[plant.friction]" in meta["scenario_text"]


def test_the_true_robot_has_the_true_link_length():
    sim = build_simulation(PAPER, overrides={"simulation.duration": 0.01})
    p_true = sim.true_robot.frame_position(np.zeros(2), "ee")
    p_nom = sim.robot.frame_position(np.zeros(2), "ee")
    assert p_true[0] == pytest.approx(1.95) and p_nom[0] == pytest.approx(2.0)
    assert sim.plant.robot is sim.true_robot
    assert sim.controller.constraint is sim.constraint.nominal


NOISY = {
    "simulation.duration": 0.02,
    "plant.noise.q": 1e-3,
    "plant.noise.dq": 1e-2,
    "plant.noise.lam": 0.1,
}


def test_same_seed_same_log_other_seed_other_noise():
    a = simulate(PAPER, overrides={**NOISY, "simulation.seed": 7})
    b = simulate(PAPER, overrides={**NOISY, "simulation.seed": 7})
    c = simulate(PAPER, overrides={**NOISY, "simulation.seed": 8})
    for name in a.names:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    assert not np.array_equal(a["lam_meas"], c["lam_meas"])
    assert not np.array_equal(a.tau, c.tau)
    noise = a["lam_meas"] - a.lam
    assert 0.02 < noise.std() < 0.5  # about the 0.1 N asked for


def test_force_sensor_low_pass():
    loop, q0, dq0 = _smooth_loop()
    fc = 20.0
    loop.force_sensor = ForceLowPass(fc)
    loop.nl = loop.m
    loop.size += loop.m
    loop._sl_ls = slice(loop.size - loop.m, loop.size)
    log = run(loop, q0, dq0, SimulationOptions(duration=0.3, step=5e-4))
    lam, meas, t = log.lam[:, 0], log["lam_meas"][:, 0], log.t
    assert meas[0] == pytest.approx(lam[0])  # starts settled
    # λ̇_s = ω_c (λ − λ_s), checked by central differences of the logged sensor output
    rate = (meas[2:] - meas[:-2]) / (t[2:] - t[:-2])
    np.testing.assert_allclose(rate, 2 * np.pi * fc * (lam[1:-1] - meas[1:-1]), atol=0.05)


def test_noise_is_held_over_a_step():
    noise = MeasurementNoise(2, 1, q=1.0, seed=3)
    loop, q0, dq0 = _smooth_loop()
    loop.noise = noise
    loop.draw_noise()
    X = loop.pack(q0, dq0, loop.controller.initial_state())
    a = loop.rhs(0.0, X)[1].out.tau
    b = loop.rhs(0.0, X)[1].out.tau
    np.testing.assert_array_equal(a, b)
    loop.draw_noise()
    assert not np.array_equal(loop.rhs(0.0, X)[1].out.tau, a)


def test_scenario_errors_name_the_key():
    with pytest.raises(ScenarioError, match=r"constraint.name.*no_such_wall"):
        build_simulation(PAPER, overrides={"constraint.name": "no_such_wall"})
    with pytest.raises(ScenarioError, match=r"plant.initial.q.*away from the true constraint"):
        build_simulation(PAPER, overrides={"plant.initial.q": [0.524, 1.4]})
    with pytest.raises(ScenarioError, match=r"plant.initial.q.*2 numbers"):
        build_simulation(PAPER, overrides={"plant.initial.q": [0.524, 0.9, 0.1]})
    with pytest.raises(ScenarioError, match="a step larger than the control period"):
        build_simulation(PAPER, overrides={"simulation.control_rate": 1000.0,
                                           "simulation.step": 2e-3})
    with pytest.raises(ScenarioError, match=r"robot.model.*no_such_robot"):
        build_simulation(PAPER, overrides={"robot.model": "no_such_robot"})
    with pytest.raises(ScenarioError, match=r"controller.kind"):
        build_simulation(PAPER, overrides={"controller.kind": "pid"})
    with pytest.raises(ScenarioError, match="controller"):
        build_simulation(PAPER, overrides={"controller.gains.K": -1.0})
    with pytest.raises(ScenarioError, match=r"desired.q1"):
        build_simulation(PAPER, overrides={"desired.q1": [0.1, 0.2]})


@pytest.mark.parametrize(
    ("scenario", "overrides", "band"),
    [
        (PAPER, {}, 0.0),  # the paper's sign(q̇)
        (PAPER, {"robot.parameterization.coulomb_band": 2e-3}, 2e-3),
        ("examples/ur5_sphere.toml", {}, 1e-3),  # base of a standard one: set on the standard
        ("examples/ur5_sphere.toml", {"robot.parameterization.kind": "standard"}, 1e-3),
        ("examples/ur5_sphere.toml", {"robot.parameterization.coulomb_band": 0.0}, 0.0),
    ],
)
def test_the_coulomb_band_reaches_the_parameterisation(scenario, overrides, band):
    sim = build_simulation(scenario, overrides={**overrides, "simulation.duration": 0.01})
    param = sim.parameterization
    assert getattr(param, "standard", param).coulomb_band == band
    assert sim.controller.parameterization is param


@pytest.mark.validation
def test_the_paper_scenario_runs_its_ten_seconds():
    log = simulate(PAPER)
    assert log.t[-1] == pytest.approx(10.0)
    assert np.isfinite(log.q).all() and np.isfinite(log.lam).all()
    assert np.abs(log.phi).max() < 1e-9
    bounds = np.array([4.3075, 1.05, 1.05, 3.15, 0.4, 1.0])
    assert np.all(np.abs(log.theta_hat) < bounds + 0.5)  # projection (11), property (a)


def test_the_paper_arm_with_a_continuous_first_joint_runs_as_the_revolute_one(tmp_path):
    text = (PROJECT_URDF_DIR / "paper_two_link.urdf").read_text()
    first = text.index('<joint name="joint1" type="revolute">')
    path = tmp_path / "paper_continuous.urdf"
    path.write_text(text[:first] + text[first:].replace('type="revolute"', 'type="continuous"', 1))
    short = {"simulation.duration": 0.05}
    revolute = simulate(PAPER, overrides=short)
    continuous = simulate(PAPER, overrides={**short, "robot.model": str(path)})
    assert continuous.meta["joint_types"][0] == revolute.meta["joint_types"][0]
    for name in ("q", "dq", "tau", "lam", "theta_hat"):
        np.testing.assert_array_equal(continuous[name], revolute[name])


def test_a_floating_base_robot_by_name_is_refused_unless_the_scenario_fixes_its_base():
    with pytest.raises(ScenarioError, match=r"robot.model.*'solo12'.*robot.base = \"fixed\""):
        build_simulation(PAPER, overrides={"robot.model": "solo12"})
    with pytest.raises(ScenarioError, match=r"robot 'solo12' has 12 joints"):  # past the robot
        build_simulation(PAPER, overrides={"robot.model": "solo12", "robot.base": "fixed"})
    with pytest.raises(ScenarioError, match=r"robot.base.*'auto', 'fixed'"):
        build_simulation(PAPER, overrides={"robot.base": "floating"})


def test_a_desired_motion_that_leaves_the_reachable_region_is_refused_before_the_run():
    # x = cos q1 + cos(q1 + q2) = 1 needs cos q1 ≥ 0: q1d = 1.2 + 0.5 sin t passes π/2 at 0.9 s
    leaves = {"kind": "sinusoid", "offset": 1.2, "amplitude": 0.5, "omega": 1.0}
    with pytest.raises(
        ScenarioError, match=r"desired.q1.*leaves the feasible region .*at t = 0\.84:"
    ):
        build_simulation(PAPER, overrides={"desired.q1": leaves, "simulation.duration": 2.0})
    # within the region for the first 0.8 s: it runs
    build_simulation(PAPER, overrides={"desired.q1": leaves, "simulation.duration": 0.8})


@pytest.mark.parametrize("rate", [0.0, 250.0], ids=["continuous", "zero_order_hold"])
def test_noise_draws_are_the_draws_of_the_python_loop_in_its_order(rate):
    """ClosedLoop.noise_draws (what the compiled loop is given) = every draw run() makes."""
    overrides = {**NOISY, "simulation.control_rate": rate, "simulation.backend": "python"}
    sim = build_simulation(PAPER, overrides=overrides)
    made = []
    sample = sim.loop.noise.sample

    def recording():
        made.append(sample())
        return made[-1]

    sim.loop.noise.sample = recording
    sim.run()
    fresh = build_simulation(PAPER, overrides=overrides)
    rows = fresh.loop.noise_draws(fresh.options.n_steps, fresh.options.steps_per_sample)
    assert rows.shape == (len(made), 5)
    expected = np.array([np.concatenate([s.q, s.dq, s.lam]) for s in made])
    np.testing.assert_array_equal(rows, expected)


@pytest.mark.parametrize("action", ["raise ValueError('bad phi')", "sys.exit(4)"])
def test_a_phi_that_fails_in_the_pre_run_check_is_a_user_code_error_naming_it(tmp_path, action):
    """#29 (12): a φ raising during the pre-run check of the desired motion gave a raw
    traceback (CLI and hf.simulate), with no function named."""
    from rogue_code import rogue_scenario

    from holoforce.exceptions import UserCodeError

    scenario = rogue_scenario(tmp_path, action, part="nominal", after=0.05)
    with pytest.raises(UserCodeError, match=r"pre-run check of desired\.q1") as info:
        simulate(scenario, overrides={"simulation.duration": 0.2})
    assert info.value.function.startswith("failing() at") and "rogue.py" in str(info.value)
    assert info.value.log is None


@pytest.mark.parametrize("name", ["paper_two_link", "panda_plane", "panda_wipe_plane"])
def test_the_logged_scenario_table_is_plain_json_as_it_is(name):
    """The metadata's scenario table goes in unconverted: it must be JSON's types already."""
    import json

    from holoforce.resources import data_dir

    sim = build_simulation(data_dir("examples") / f"{name}.toml",
                           overrides={"simulation.duration": 0.01})  # fmt: skip
    table = sim.meta["scenario"]
    assert json.loads(json.dumps(table)) == table  # a tuple or an array would not come back
    assert table == sim.scenario.to_table()
    assert list(sim.meta).index("scenario") == list(sim.meta).index("scenario_text") + 1
