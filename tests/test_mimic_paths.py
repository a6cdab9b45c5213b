"""A robot with mimic joints runs every method; the compiled loop says why it stands aside."""

import numpy as np
import pytest

import stickslip as ss
from stickslip.exceptions import ParameterError


def _loop():
    robot = ss.Robot.load("panda")  # its second finger mimics the first: 8 DOF
    friction = ss.make_friction("coulomb", robot, a=0.5)
    controller = ss.make_controller("pd_gravity", kp=50.0, kv=10.0)
    controller.bind(robot)
    return robot, ss.ClosedLoop(robot, friction, controller,
                                ss.SetPoint(robot.nv, robot.joint_names, q=0.0))


def test_timestep_on_a_mimic_robot_takes_the_numpy_loop_and_says_why():
    robot, loop = _loop()
    assert robot.mimic_joints
    q0 = np.r_[np.full(7, 0.1), 0.01]
    traj = ss.simulate(loop, q0, np.zeros(robot.nv),
                       ss.SimulationOptions(method="timestep", duration=0.05))
    assert traj.success and traj.stats["loop"] == "general"
    assert "mimic joints" in traj.stats["loop_note"]
    with pytest.raises(ParameterError, match="mimic joints"):
        ss.simulate(loop, q0, np.zeros(robot.nv),
                    ss.SimulationOptions(method="timestep", duration=0.05, loop="fast"))


def test_a_batch_of_a_mimic_robot_is_refused_by_name():
    robot, loop = _loop()
    q0 = np.tile(np.r_[np.full(7, 0.1), 0.01], (2, 1))
    with pytest.raises(ParameterError, match="mimic joints"):
        ss.simulate_batch(loop, q0, np.zeros_like(q0),
                          ss.SimulationOptions(method="timestep", duration=0.05))
