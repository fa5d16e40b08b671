"""Configuration and Kinematics: each consumer computes into its own pin.Data."""

from __future__ import annotations

import numpy as np
import pytest

from holoforce.constraints import load_constraint
from holoforce.control import RobustAdaptiveController
from holoforce.robot import Configuration, Kinematics, Robot
from holoforce.simulation import TruePlant

FRAME = "panda_hand"


def _state(robot: Robot, seed: int):
    rng = np.random.default_rng(seed)
    return robot.random_configuration(rng), rng.normal(size=robot.nv)


def _read(config: Configuration) -> list[np.ndarray]:
    return [
        config.frame_position(FRAME),
        config.frame_rotation(FRAME),
        config.frame_jacobian(FRAME),
        config.frame_jacobian_dot(FRAME),
    ]


def test_a_configuration_reads_what_the_robot_methods_compute(panda):
    q, dq = _state(panda, 0)
    config = Configuration(panda, q, dq)
    # The robot's methods take other Pinocchio routes (computeFrameJacobian): equal to round-off.
    np.testing.assert_allclose(config.frame_position(FRAME), panda.frame_position(q, FRAME))
    np.testing.assert_allclose(
        config.frame_jacobian(FRAME), panda.frame_jacobian(q, FRAME), atol=1e-14
    )
    np.testing.assert_allclose(
        config.frame_jacobian_dot(FRAME), panda.frame_jacobian_dot(q, dq, FRAME), atol=1e-14
    )


def test_interleaved_consumers_on_one_robot_get_what_each_gets_alone(panda):
    """Two Kinematics (two consumers) and the robot's own methods, interleaved, read by read."""
    states = [_state(panda, seed) for seed in range(6)]
    alone = [_read(Kinematics(panda).configuration(q, dq)) for q, dq in states]
    a, b = Kinematics(panda), Kinematics(panda)
    assert a.data is not b.data and a.data is not panda.data
    for i in range(0, 6, 2):
        ca = a.configuration(*states[i])
        cb = b.configuration(*states[i + 1])
        panda.mass_matrix(states[(i + 3) % 6][0])  # the robot's methods use robot.data
        panda.frame_jacobian(states[(i + 4) % 6][0], FRAME)
        got_b = _read(cb)
        Configuration(panda, *states[(i + 5) % 6])  # the robot's shared default Kinematics
        got_a = _read(ca)
        for x, y in zip(got_a + got_b, alone[i] + alone[i + 1], strict=True):
            np.testing.assert_array_equal(x, y)


def test_an_older_configuration_on_the_same_kinematics_recomputes(panda):
    kin = Kinematics(panda)
    (q1, dq1), (q2, dq2) = _state(panda, 10), _state(panda, 11)
    first = kin.configuration(q1, dq1)
    second = kin.configuration(q2, dq2)
    expected = _read(Kinematics(panda).configuration(q1, dq1))
    for x, y in zip(_read(first), expected, strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(
        second.frame_position(FRAME), Kinematics(panda).configuration(q2).frame_position(FRAME)
    )


def test_kinematics_of_another_robot_are_refused(panda):
    other = Robot.load("paper_two_link")
    with pytest.raises(ValueError, match="cannot compute into the kinematics of robot"):
        Configuration(panda, panda.neutral(), kinematics=Kinematics(other))


def test_controller_and_plant_on_one_robot_interleave_as_each_alone():
    """The law and the plant share a Robot (no perturbation): each owns its pin.Data."""
    robot = Robot.load("paper_two_link")
    uc = load_constraint("paper_vertical_line", robot)

    def pair():
        ctl = RobustAdaptiveController(
            robot,
            robot.parameterization,
            uc.nominal,
            {"kind": "sinusoid", "offset": 0.8, "amplitude": 0.3, "omega": 1.0},
            5.0,
            {"Lambda_m": 10.0, "K": 20.0, "Pm": 5.0, "Lambda_f": 10.0, "delta": 0.1},
        )
        return ctl, TruePlant(robot, uc.nominal)

    assert pair()[0].kinematics is not pair()[1].kinematics
    rng = np.random.default_rng(3)
    states = []
    for _ in range(5):
        q = uc.nominal.on_manifold(rng.uniform(0.5, 1.0, 1), 0.0)
        states.append((q, rng.normal(size=2), float(rng.uniform(0, 2))))
    ctl, plant = pair()
    x = ctl.initial_state()
    alone_tau = [ctl.compute(t, q, dq, x).tau for q, dq, t in states]
    ctl, plant = pair()
    alone_ddq = [plant.solve(t, q, dq, np.ones(2)).ddq for q, dq, t in states]
    ctl, plant = pair()
    for (q, dq, t), tau, ddq in zip(states, alone_tau, alone_ddq, strict=True):
        out = ctl.compute(t, q, dq, x)
        sol = plant.solve(t, q, dq, np.ones(2))
        plant.project(q, dq, t)
        np.testing.assert_array_equal(out.tau, tau)
        np.testing.assert_array_equal(sol.ddq, ddq)
