"""A user-defined friction law against the built-in one: cost per step on the compiled loop.

    python benchmarks/custom_law.py [--robot ur5] [--steps 20000] [--repeats 5] [--batch 256]

The user's model is a clone of the built-in Coulomb + viscous model, defined in this
script (a ``Friction`` subclass with its ``law``); the controller is ``pd_gravity``.
Both run the compiled ``timestep`` loop (single robot) and the compiled batch, repeats
interleaved; the least disturbed (minimum) time of each counts. Printed: the time per
step (per robot-step for the batch) and the ratio user / built-in. The two runs must
give the same trajectory (checked).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from stickslip import ClosedLoop, Robot, SetPoint, SimulationOptions, simulate  # noqa: E402
from stickslip.controllers import make_controller  # noqa: E402
from stickslip.friction import Friction, make_friction  # noqa: E402
from stickslip.params import Param  # noqa: E402
from stickslip.simulation.batch import simulate_batch  # noqa: E402


class MyCoulombViscous(Friction):
    """The user's copy of ``coulomb_viscous``: ``tau_slip = a + b |v|``, breakaway ``tau_max``."""

    name = "my_coulomb_viscous"
    params = (Param("a"), Param("b"), Param("tau_max"))

    @staticmethod
    def law(q, v, a, b, tau_max):
        return a + b * np.abs(v), tau_max


def loops(robot: Robot) -> dict[str, ClosedLoop]:
    values = dict(a=1.0, b=0.5, tau_max=1.5)
    mine = MyCoulombViscous(**values)
    mine.bind(robot.nv, robot.joint_names)
    out = {}
    for label, friction in (("built-in", make_friction("coulomb_viscous", robot, **values)),
                            ("user", mine)):
        ctrl = make_controller("pd_gravity", kp=50.0, kv=5.0)
        ctrl.bind(robot)
        out[label] = ClosedLoop(robot, friction, ctrl, SetPoint(robot.nv, robot.joint_names))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="ur5")
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--batch", type=int, default=256)
    args = parser.parse_args()
    robot = Robot.load(args.robot)
    rng = np.random.default_rng(0)
    q0 = rng.uniform(-1.0, 1.0, robot.nv)
    dt = 1e-3
    single = SimulationOptions(duration=args.steps * dt, method="timestep", dt=dt, loop="fast")
    batch_steps = max(1, args.steps // args.batch)
    batch = single.with_(duration=batch_steps * dt)
    Q0 = q0 + rng.uniform(-0.1, 0.1, (args.batch, robot.nv))
    runs = loops(robot)
    trajs = {k: simulate(loop, q0, np.zeros(robot.nv), single) for k, loop in runs.items()}
    if not np.array_equal(trajs["user"].q, trajs["built-in"].q):
        raise SystemExit("the user's clone does not reproduce the built-in model")
    for loop in runs.values():  # warm-up of the batch kernels
        simulate_batch(loop, Q0, np.zeros_like(Q0), batch)
    best: dict[tuple[str, str], float] = {}
    for _ in range(args.repeats):
        for label, loop in runs.items():
            start = time.perf_counter()
            traj = simulate(loop, q0, np.zeros(robot.nv), single)
            per = (time.perf_counter() - start) / args.steps
            assert traj.stats["loop"] == "fast"
            best[("single", label)] = min(best.get(("single", label), np.inf), per)
            start = time.perf_counter()
            out = simulate_batch(loop, Q0, np.zeros_like(Q0), batch)
            per = (time.perf_counter() - start) / (batch_steps * args.batch)
            assert out.stats["compiled"]
            best[("batch", label)] = min(best.get(("batch", label), np.inf), per)
    print(f"{args.robot}, compiled timestep, {args.steps} steps; batch B = {args.batch}, "
          f"{batch_steps} steps, one thread")
    for path in ("single", "batch"):
        mine, builtin = best[(path, "user")], best[(path, "built-in")]
        print(f"  {path:6s}  built-in {builtin * 1e6:8.3f} us/step   user {mine * 1e6:8.3f} "
              f"us/step   ratio {mine / builtin:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
