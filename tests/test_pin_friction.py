"""Pinocchio's PGS/ADMM friction solvers as the timestep box solve, against the exact one."""

from __future__ import annotations

import numpy as np
import pytest

from stickslip import ClosedLoop, Robot, SetPoint, SimulationOptions, simulate
from stickslip.controllers import make_controller
from stickslip.friction import make_friction
from stickslip.simulation import solve_box_lcp
from stickslip.simulation.pin_friction import PinocchioBoxSolver


@pytest.mark.parametrize("kind", ["pgs", "admm"])
def test_single_solve_matches_exact_box_solution(kind, rng):
    robot = Robot.load("ur5")
    dt = 1e-3
    lo = np.maximum(robot.model.lowerPositionLimit, -np.pi)
    hi = np.minimum(robot.model.upperPositionLimit, np.pi)
    for _ in range(20):
        q = rng.uniform(lo, hi)  # seeded, unlike Pinocchio's own random configurations
        Minv = robot.Minv(q)
        active = np.flatnonzero(rng.random(6) < 0.7)
        if active.size == 0:
            continue
        A = Minv[np.ix_(active, active)]
        c = 0.01 * rng.standard_normal(active.size)
        bound = rng.uniform(0.5, 3.0, active.size)
        f_ref, _, held_ref = solve_box_lcp(dt * A, c, bound)
        f, w, held = PinocchioBoxSolver(robot.model, kind, dt, tol=1e-12).solve(A, c, bound,
                                                                                active)
        np.testing.assert_array_equal(held, held_ref)
        np.testing.assert_allclose(f, f_ref, atol=1e-5 * (1 + bound.max()))
        assert np.all(np.abs(f) <= bound)
        # The solvers stop on their iterates' change, not on the held velocity; the exact
        # solve holds them at w = 0, so w = dt A (f - f_ref) there bounds it (+ rounding).
        bound_w = dt * np.abs(A).sum(axis=1).max() * np.max(np.abs(f - f_ref)) + 1e-15
        assert np.max(np.abs(w[held]), initial=0.0) <= bound_w


@pytest.mark.parametrize("kind", ["pgs", "admm"])
def test_ur5_run_with_pinocchio_solver_tracks_the_exact_run(kind):
    robot = Robot.load("ur5")
    fr = make_friction("coulomb_viscous", robot, a=1.0, b=0.5, tau_max=1.5)
    ctrl = make_controller("pd_gravity", kp=50.0, kv=5.0)
    ctrl.bind(robot)
    loop = ClosedLoop(robot, fr, ctrl, SetPoint(6, robot.joint_names))
    q0 = [0.3, -0.5, 0.4, 0.2, -0.3, 0.1]
    opts = SimulationOptions(duration=1.0, method="timestep", dt=1e-3)
    exact = simulate(loop, q0, np.zeros(6), opts)
    other = simulate(loop, q0, np.zeros(6), opts.with_(friction_solver=kind))
    assert other.stats["loop"] == "general"
    np.testing.assert_array_equal(other.stuck, exact.stuck)
    np.testing.assert_allclose(other.q, exact.q, atol=1e-6)
    assert np.all(other.v[other.stuck] == 0.0)
