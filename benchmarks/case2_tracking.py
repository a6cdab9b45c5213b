"""Case 2 of Cai & Song: which integrator for the stiff tracking loop, and how much it chatters.

    PYTHONPATH=. python benchmarks/case2_tracking.py                 # both parts
    PYTHONPATH=. python benchmarks/case2_tracking.py integrators --duration 10 --rk45
    PYTHONPATH=. python benchmarks/case2_tracking.py chattering --duration 1 --dt 1e-5

``integrators``: the scenario ``stickslip/paper/case2.toml`` (analog control,
event method) with each scipy integrator at the default tolerances and at loose ones;
wall time as a ratio to BDF measured in the same run, and the largest deviation of ``q``
from the Radau run at default tolerances. ``chattering``: ``cai_song_tracking``,
``boundary_layer`` (phi = 1/a) and ``sliding_mode`` sampled at ``dt`` (the ``timestep``
method; sign switching cannot be integrated as an analog controller), recorded at 1 ms.
"""

from __future__ import annotations

import argparse
import copy
import time
from pathlib import Path

import numpy as np

import stickslip.paper
from stickslip import Scenario, metrics

CASE2 = Path(stickslip.paper.__file__).resolve().parent / "case2.toml"  # as shipped


def integrators(duration: float, rk45: bool) -> None:
    base = Scenario.from_toml(CASE2).with_values({"simulation.duration": duration})
    runs = [("BDF", 1e-9, 1e-11), ("Radau", 1e-9, 1e-11), ("LSODA", 1e-9, 1e-11),
            ("BDF", 1e-6, 1e-9), ("Radau", 1e-6, 1e-9), ("LSODA", 1e-6, 1e-9)]
    if rk45:
        runs.append(("RK45", 1e-9, 1e-11))
    results = {}
    for integrator, rtol, atol in runs:
        start = time.perf_counter()
        traj = base.run(integrator=integrator, rtol=rtol, atol=atol)
        results[(integrator, rtol)] = (time.perf_counter() - start, traj)
    t_ref, ref = results[("BDF", 1e-9)][0], results[("Radau", 1e-9)][1]
    print(f"Case 2, {duration:g} s simulated, analog control (event method)")
    print(f"{'integrator':<10} {'rtol':>6} {'wall/BDF':>9} {'steps':>7} {'rhs':>8} "
          f"{'max|dq| vs Radau':>17} {'chatter':>8}")
    for (integrator, rtol), (wall, traj) in results.items():
        dq = np.max(np.abs(traj.q - ref.q))
        print(f"{integrator:<10} {rtol:>6.0e} {wall / t_ref:>9.2f} {traj.stats['steps']:>7} "
              f"{traj.stats['rhs_evaluations']:>8} {dq:>17.2e} "
              f"{str(metrics.chattering_count(traj).tolist()):>8}")
    print(f"(BDF at rtol 1e-9: {t_ref:.2f} s wall on this machine)")


def chattering(duration: float, dt: float) -> None:
    base = Scenario.from_toml(CASE2)
    print(f"Case 2, {duration:g} s, controller sampled at dt = {dt:g} s, recorded at 1 ms")
    print(f"{'controller':<20} {'chatter count':>15} {'TV [N·m]':>18} {'max rate [N·m/s]':>22} "
          f"{'rms e [rad]':>22} {'wall [s]':>8}")
    for kind in ("cai_song_tracking", "boundary_layer", "sliding_mode"):
        data = copy.deepcopy(base.data)
        table = data["controller"]
        table["type"] = kind
        if kind != "cai_song_tracking":
            a = table.pop("a")
            del table["b"]
            if kind == "boundary_layer":
                table["phi"] = 1.0 / a
        data["simulation"].update(method="timestep", dt=dt, output_dt=1e-3, duration=duration)
        start = time.perf_counter()
        traj = Scenario.from_dict(data, base_dir=CASE2.parent).run()
        wall = time.perf_counter() - start
        fmt = lambda x: "[" + ", ".join(f"{v:.3g}" for v in x) + "]"  # noqa: E731
        print(f"{kind:<20} {str(metrics.chattering_count(traj).tolist()):>15} "
              f"{fmt(metrics.torque_total_variation(traj)):>18} "
              f"{fmt(metrics.max_torque_rate(traj)):>22} {fmt(metrics.rms_error(traj)):>22} "
              f"{wall:>8.1f}" + ("" if traj.success else f"  FAILED: {traj.message}"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("part", nargs="?", choices=("integrators", "chattering", "all"),
                        default="all")
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--dt", type=float, default=1e-5, help="control period of chattering")
    parser.add_argument("--rk45", action="store_true", help="also time RK45 (minutes)")
    args = parser.parse_args()
    if args.part in ("integrators", "all"):
        integrators(args.duration or 10.0, args.rk45)
    if args.part in ("chattering", "all"):
        chattering(args.duration or 1.0, args.dt)


if __name__ == "__main__":
    main()
