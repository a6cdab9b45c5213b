"""Accuracy: the analytic Coulomb oscillator, holding under load, the friction solvers,
and the paper's Case 1 with the ``event`` method."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pinocchio as pin

from ..controllers import make_controller
from ..friction import make_friction
from ..reference import SetPoint
from ..robot import Robot
from ..simulation import ClosedLoop, SimulationOptions, simulate, solve_box_lcp
from ..simulation.pin_friction import PinocchioBoxSolver
from . import cases
from .speed import AbaReference
from .timing import clock, interleaved, timed

SPRING = {"x0": 1.05, "k": 1.0, "F": 0.1}
SPRING_DURATION = 20.0


def coulomb_oscillator(x0: float, k: float, F: float, m: float = 1.0) -> tuple[float, float]:
    """Rest position and time of a unit mass on a spring ``k`` with dry friction ``F``
    (stiction = Coulomb), released at rest from ``x0``: each half-cycle lasts
    ``pi sqrt(m / k)`` and moves the extreme from ``x`` to ``-(x - 2 F / k sgn x)``."""
    x, half_cycles = x0, 0
    while k * abs(x) > F:
        x = -(x - 2 * F / k * np.sign(x))
        half_cycles += 1
    return x, half_cycles * np.pi * np.sqrt(m / k)


def spring_loop() -> ClosedLoop:
    robot = Robot.load("slider_1dof")
    fr = make_friction("coulomb", robot, a=SPRING["F"])
    ctrl = make_controller("pd", kp=SPRING["k"], kv=0.0)
    ctrl.bind(robot)
    return ClosedLoop(robot, fr, ctrl, SetPoint(1, robot.joint_names))


def oscillator_settings(quick: bool) -> list[tuple[str, dict[str, float]]]:
    """The oscillator's runs: (method, options); ``quick`` leaves out dt = 1e-4 and the
    event method at rtol = 1e-6 (each event run takes seconds)."""
    runs = [("timestep", {"dt": dt}) for dt in ((1e-2, 1e-3) if quick else (1e-2, 1e-3, 1e-4))]
    runs += [("karnopp", {"dt": dt, "zero_velocity_band": 1e-3})
             for dt in ((1e-3,) if quick else (1e-3, 1e-4))]
    runs += [("event", {"rtol": rtol, "atol": rtol * 1e-2})
             for rtol in ((1e-9,) if quick else (1e-6, 1e-9))]
    return runs


def oscillator_runs(quick: bool) -> dict[str, Any]:
    """Every method and step size against :func:`coulomb_oscillator`."""
    x_end, t_end = coulomb_oscillator(SPRING["x0"], SPRING["k"], SPRING["F"])
    loop = spring_loop()
    rows = []
    for method, extra in oscillator_settings(quick):
        opts = SimulationOptions(duration=SPRING_DURATION, method=method, **extra)
        traj = simulate(loop, [SPRING["x0"]], [0.0], opts)
        t_stick = traj.stick_times()[0]
        rows.append({"method": method, **extra, "x_error": abs(float(traj.q[-1, 0]) - x_end),
                     "t_stick_error": None if t_stick is None else abs(t_stick - t_end),
                     "v_end": float(traj.v[-1, 0]), "wall_s": traj.stats["wall_time_s"],
                     "loop": traj.stats.get("loop")})
    return {"x_end": x_end, "t_end": t_end, **SPRING, "duration": SPRING_DURATION,
            "runs": rows}


def holding(robot: Robot, duration: float, margin: float = 1.2) -> dict[str, Any]:
    """The creep test of :func:`~.mujoco_runs.creep` with the ``timestep`` method."""
    q0 = 0.5 * np.cos(np.arange(robot.nv) + 0.5)
    bound = margin * np.abs(robot.G(q0)) + 0.1
    fr = make_friction("coulomb", robot, a=bound)
    ctrl = make_controller("pd", kp=0.0, kv=0.0)
    ctrl.bind(robot)
    loop = ClosedLoop(robot, fr, ctrl, SetPoint(robot.nv, robot.joint_names))
    traj = simulate(loop, q0, np.zeros(robot.nv),
                    SimulationOptions(duration=duration, method="timestep", dt=cases.DT))
    return {"duration": duration, "max_drift_rad": float(np.max(np.abs(traj.q - q0))),
            "all_stuck": bool(traj.stuck[1:].all())}


def friction_solvers(robot: Robot, duration: float, repeats: int) -> dict[str, Any]:
    """Exact box solve vs Pinocchio's PGS and ADMM: accuracy and cost, in a run and alone."""
    loop = cases.pd_loop(robot)
    q0, v0 = cases.initial_state(robot.nv)
    base = SimulationOptions(duration=duration, method="timestep", dt=cases.DT, loop="fast")
    exact = simulate(loop, q0, v0, base)
    ref = AbaReference(robot)
    runs: dict[str, Any] = {}
    for name, opts in (("exact (fast loop)", base),
                       ("exact (general loop)", base.with_(loop="general")),
                       ("pgs", base.with_(friction_solver="pgs", loop="general")),
                       ("admm", base.with_(friction_solver="admm", loop="general"))):
        holder: dict[str, Any] = {}

        def target(opts=opts, holder=holder) -> float:
            elapsed, holder["traj"] = timed(lambda: simulate(loop, q0, v0, opts))
            return elapsed / holder["traj"].stats["steps"]

        result = interleaved(ref, target, max(1, repeats // 2))
        traj = holder["traj"]
        result.update(max_q_error=float(np.max(np.abs(traj.q - exact.q))),
                      max_f_error=float(np.max(np.abs(traj.tau_friction - exact.tau_friction))),
                      same_stuck=bool(np.array_equal(traj.stuck, exact.stuck)),
                      friction_solves=traj.stats["friction_solves"])
        runs[name] = result
    return {"robot": robot.name, "duration": duration, "tol": base.solver_tol,
            "runs": runs, "single_solve": single_solves(robot)}


def single_solves(robot: Robot, n_problems: int = 40, calls: int = 50) -> dict[str, Any]:
    """One box solve of random UR5-like problems, each solver: time and error vs exact."""
    rng = np.random.default_rng(11)
    dt = cases.DT
    problems = []
    for _ in range(n_problems):
        q = pin.randomConfiguration(robot.model)
        Minv = robot.Minv(q)
        active = np.flatnonzero(rng.random(robot.nv) < 0.8)
        if active.size == 0:
            active = np.arange(robot.nv)
        A = Minv[np.ix_(active, active)]
        problems.append((A, 0.02 * rng.standard_normal(active.size),
                         rng.uniform(0.3, 2.0, active.size), active))
    solvers = {
        # the reference's own call: one signature of the compiled box solve, compiled once
        "exact (compiled)": lambda A, c, b, act: solve_box_lcp(dt * A, c, b)[0],
        "pgs": _pin_solver(robot, "pgs", dt),
        "admm": _pin_solver(robot, "admm", dt),
    }
    out = {}
    for name, solve in solvers.items():
        err, elapsed = 0.0, 0.0
        for A, c, b, act in problems:
            f_ref = solve_box_lcp(dt * A, c, b)[0]
            err = max(err, float(np.max(np.abs(solve(A, c, b, act) - f_ref))))
            now = clock(1)
            start = now()
            for _ in range(calls):
                solve(A, c, b, act)
            elapsed += (now() - start) / calls
        out[name] = {"time_s": elapsed / n_problems, "max_f_error": err}
    return out


def _pin_solver(robot: Robot, kind: str, dt: float):
    solver = PinocchioBoxSolver(robot.model, kind, dt, tol=1e-12)
    return lambda A, c, b, act: solver.solve(A, c, b, act)[0]


def case1_timing() -> dict[str, Any]:
    """The paper's Case 1 (Tables II-III) with the ``event`` method, 8 s."""
    robot = Robot.load("cai_song_2link")
    fr = make_friction("exponential_viscous", robot, tau_max=[1.0, 0.75],
                       tau_a=[0.5, 0.325], qdot0=10.0, k_v=5.0)
    ctrl = make_controller("cai_song_regulator", kp=[41.9, 40.1], kv=30.0, eps=[0.04, 0.02],
                           alpha=1e8, tau_max=[1.0, 0.75])
    ctrl.bind(robot)
    loop = ClosedLoop(robot, fr, ctrl, SetPoint(2, robot.joint_names))
    start = time.perf_counter()
    traj = simulate(loop, [1.0, 0.65], [0.0, 0.0], SimulationOptions(duration=8.0))
    wall = time.perf_counter() - start
    return {"wall_s": wall, "success": traj.success, "stick_time": traj.stick_times(),
            "final_q": traj.q[-1].tolist(), "q_max": ctrl.q_max().tolist(),
            "steps": traj.stats["steps"]}
