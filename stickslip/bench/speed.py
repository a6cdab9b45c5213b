"""Cost per step of each method, as multiples of Pinocchio's own calls timed alongside."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from ..controllers import make_controller
from ..friction import make_friction
from ..reference import SetPoint
from ..robot import Robot
from ..simulation import ClosedLoop, SimulationOptions, simulate
from ..simulation.batch import simulate_batch
from . import cases
from .timing import clock, interleaved, timed


class AbaReference:
    """``pin.aba`` on varied states, ``n`` calls; returns the cost of one call [s]."""

    def __init__(self, robot: Robot, n: int = 2000, seed: int = 1) -> None:
        rng = np.random.default_rng(seed)
        self.model, self.data, self.n = robot.model, robot.model.createData(), n
        self.args = [(pin.randomConfiguration(robot.model), rng.standard_normal(robot.nv),
                      rng.standard_normal(robot.nv)) for _ in range(16)]

    def __call__(self) -> float:
        model, data, aba, args = self.model, self.data, pin.aba, self.args
        now = clock(1)
        start = now()
        for i in range(self.n):
            q, v, tau = args[i & 15]
            aba(model, data, q, v, tau)
        return (now() - start) / self.n


class ParallelAbaReference:
    """``abaInParallel`` over B robots on one or more threads; cost per robot [s]."""

    def __init__(self, robot: Robot, B: int, threads: int = 1, calls: int = 10) -> None:
        rng = np.random.default_rng(2)
        self.pool = pin.ModelPool(robot.model, threads)
        self.threads, self.B, self.calls = threads, B, calls
        self.q = np.ascontiguousarray([pin.randomConfiguration(robot.model) for _ in range(B)])
        self.v, self.tau = rng.standard_normal((2, B, robot.nv))
        self.out = np.empty((B, robot.nv))

    def __call__(self) -> float:
        now = clock(self.threads)
        start = now()
        for _ in range(self.calls):
            pin.abaInParallel(self.threads, self.pool, self.q.T, self.v.T, self.tau.T,
                              self.out.T)
        return (now() - start) / (self.calls * self.B)


def pinocchio_calls(robot: Robot, repeats: int) -> dict[str, Any]:
    """Cost of one call of ``aba``, ``computeGeneralizedGravity``, ``rnea``,
    ``nonLinearEffects`` and ``computeMinverse``, each as a ratio to ``aba``."""
    ref = AbaReference(robot)
    model, data = robot.model, robot.model.createData()
    q, v, tau = ref.args[0]
    calls = {
        "computeGeneralizedGravity": lambda: pin.computeGeneralizedGravity(model, data, q),
        "rnea": lambda: pin.rnea(model, data, q, v, tau),
        "nonLinearEffects": lambda: pin.nonLinearEffects(model, data, q, v),
        "computeMinverse": lambda: pin.computeMinverse(model, data, q),
    }
    out: dict[str, Any] = {}
    for name, fn in calls.items():
        def target(fn=fn, n=ref.n) -> float:
            now = clock(1)
            start = now()
            for _ in range(n):
                fn()
            return (now() - start) / n
        out[name] = interleaved(ref, target, repeats)
    out["aba_s"] = min(ref() for _ in range(repeats))
    return out


def method_costs(robot: Robot, duration: float, repeats: int,
                 event_duration: float) -> dict[str, Any]:
    """Per-step cost (per 1 ms simulated for ``event``) of each method, ratio to ``aba``."""
    loop = cases.pd_loop(robot)
    q0, v0 = cases.initial_state(robot.nv)
    ref = AbaReference(robot)
    runs = {
        "timestep": SimulationOptions(duration=duration, method="timestep", dt=cases.DT,
                                      loop="fast"),
        "timestep_decimated": SimulationOptions(duration=duration, method="timestep",
                                                dt=cases.DT, output_dt=10 * cases.DT,
                                                loop="fast"),
        "timestep_general": SimulationOptions(duration=duration, method="timestep",
                                              dt=cases.DT, loop="general"),
        "karnopp_rk4": SimulationOptions(duration=min(duration, 0.5), method="karnopp",
                                         dt=cases.DT, zero_velocity_band=1e-3, loop="fast"),
        "event": SimulationOptions(duration=event_duration, method="event"),
    }
    out: dict[str, Any] = {}
    for name, opts in runs.items():
        info: dict[str, Any] = {}

        def target(opts=opts, info=info) -> float:
            elapsed, traj = timed(lambda: simulate(loop, q0, v0, opts))
            info.update(traj.stats)
            info["success"] = traj.success
            units = traj.t[-1] / cases.DT if opts.method == "event" else traj.stats["steps"]
            return elapsed / units

        result = interleaved(ref, target, repeats if name != "event" else max(1, repeats // 2))
        result.update({k: info[k] for k in ("loop", "friction_solves", "steps",
                                            "rhs_evaluations", "success") if k in info})
        out[name] = result
    return out


def batch_loop(robot: Robot, B: int, seed: int = 3) -> ClosedLoop:
    """The benchmark loop with per-copy gains and friction levels (Monte Carlo)."""
    rng = np.random.default_rng(seed)
    fr = make_friction("coulomb_viscous", robot, a=rng.uniform(0.5, 1.0, (B, 1)),
                       b=cases.FRICTION["b"], tau_max=cases.FRICTION["tau_max"])
    ctrl = make_controller("pd_gravity", kp=rng.uniform(30.0, 70.0, (B, 1)),
                           kv=cases.GAINS["kv"])
    ctrl.bind(robot)
    return ClosedLoop(robot, fr, ctrl, SetPoint(robot.nv, robot.joint_names))


def batch_costs(robot: Robot, B: int, steps: int, repeats: int,
                threads: tuple[int, ...] = (1, 2), decimated: bool = True) -> dict[str, Any]:
    """Per robot-step cost of ``run_batch`` as a ratio to ``abaInParallel`` per robot."""
    loop = batch_loop(robot, B)
    q0, v0 = cases.batch_states(robot.nv, B)
    out: dict[str, Any] = {"B": B, "steps": steps}
    for th in threads:
        ref = ParallelAbaReference(robot, B, th)
        variants = (("", None, True), ("_decimated", 10 * cases.DT, True),
                    ("_state", None, False)) if decimated and th == 1 else (("", None, True),)
        for label, output_dt, torques in variants:
            opts = SimulationOptions(duration=steps * cases.DT, method="timestep",
                                     dt=cases.DT, output_dt=output_dt)
            info: dict[str, Any] = {}

            def target(opts=opts, th=th, info=info, torques=torques) -> float:
                elapsed, traj = timed(lambda: simulate_batch(loop, q0, v0, opts, threads=th,
                                                             record_torques=torques), th)
                info["solves_per_robot_step"] = float(np.mean(traj.stats["friction_solves"])
                                                      / steps)
                return elapsed / (B * steps)

            result = interleaved(ref, target, repeats)
            result.update(info)
            out[f"threads{th}{label}"] = result
    return out
