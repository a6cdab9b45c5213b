"""Accuracy and cost of Appendix A's gravity estimation (the README's table).

    PYTHONPATH=. python benchmarks/gravity_estimation.py [--method timestep|event]

For each arm: estimate G(q) from breakaway torques measured in simulation, then
compare it with Pinocchio's G at 200 random configurations; print one Markdown row.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from stickslip import Robot, estimate_gravity, make_friction
from stickslip.identification.gravity import sample_configurations

ARMS = {
    "cai_song_2link": ("exponential_viscous",
                       dict(tau_max=[1.0, 0.75], tau_a=[0.5, 0.325], qdot0=10.0, k_v=5.0)),
    "ur5": ("coulomb", dict(a=[3.0, 4.0, 3.5, 1.0, 1.0, 0.5])),
    "panda": ("coulomb", dict(a=[1.0] * 7 + [0.1, 0.1])),
}


def row(name: str, method: str, resolution: float) -> str:
    robot = Robot.load(name)
    model, params = ARMS[name]
    friction = make_friction(model, robot, **params)
    start = time.perf_counter()
    est = estimate_gravity(robot, friction, resolution=resolution, method=method)
    wall = time.perf_counter() - start
    qs = sample_configurations(robot, 200, np.random.default_rng(7))
    err = max(np.abs(est.G(q) - robot.G(q)).max() for q in qs)
    bound = max(est.error_bound(q).max() for q in qs)
    return (f"| {name} | {est.regressor.n_parameters} | {len(est.configurations)} | "
            f"{est.condition:.3g} | {est.stats['probes']} | {wall:.2f} s | {err:.2e} N·m | "
            f"{bound:.2e} N·m |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", default="timestep", choices=("timestep", "event"))
    parser.add_argument("--resolution", type=float, default=1e-4)
    args = parser.parse_args()
    for name in ARMS:
        print(row(name, args.method, args.resolution), flush=True)


if __name__ == "__main__":
    main()
