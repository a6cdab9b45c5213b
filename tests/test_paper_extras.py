"""The paper's readings the toolkit offers beside its defaults: Karnopp's zero-order hold,
Appendix A as printed, the exact invariant set of Eqs. (17)-(18), beta from bounds."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from stickslip import ClosedLoop, Robot, SetPoint, SimulationOptions, simulate
from stickslip.controllers import make_controller
from stickslip.exceptions import UnknownNameError
from stickslip.friction import make_friction


def _slider_run(karnopp_control: str, dt: float = 0.01, duration: float = 0.5):
    robot = Robot.load("slider_1dof")  # unit mass, no gravity along the rail
    controller = make_controller("pd", kp=40.0, kv=3.0)
    controller.bind(robot)
    friction = make_friction("none")
    friction.bind(robot.nv, robot.joint_names)
    loop = ClosedLoop(robot, friction, controller, SetPoint(1, robot.joint_names, q=0.0))
    options = SimulationOptions(duration=duration, method="karnopp", dt=dt,
                                karnopp_control=karnopp_control)
    return simulate(loop, np.array([0.2]), np.array([0.0]), options)


def test_karnopp_hold_is_an_exact_zero_order_hold():
    # a unit mass under u_k = -kp q_k - kv v_k held over [t_k, t_k + dt): the exact sampled
    # loop is x_{k+1} = (Phi - Gamma K) x_k; RK4 is exact for a constant acceleration.
    dt, kp, kv = 0.01, 40.0, 3.0
    held = _slider_run("hold", dt)
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    Phi = expm(A * dt)
    Gamma = np.array([[dt * dt / 2], [dt]])
    closed = Phi - Gamma @ np.array([[kp, kv]])
    x = np.array([0.2, 0.0])
    expected = [x]
    for _ in range(len(held.t) - 1):
        x = closed @ x
        expected.append(x)
    expected = np.array(expected)
    assert held.control == "sampled"
    np.testing.assert_allclose(held.q[:, 0], expected[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(held.v[:, 0], expected[:, 1], rtol=0, atol=1e-12)
    staged = _slider_run("stage", dt)
    assert staged.control == "continuous"
    assert np.max(np.abs(staged.q[:, 0] - expected[:, 0])) > 1e-3  # the other reading


def test_karnopp_control_is_validated():
    with pytest.raises(UnknownNameError, match="karnopp_control"):
        SimulationOptions(method="karnopp", karnopp_control="sampled")
