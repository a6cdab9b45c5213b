"""Batch runs on their two paths, one and two threads: wall time against abaInParallel.

    python benchmarks/batch_paths.py [--robot ur5] [--batch 1024] [--steps 200]
        [--repeats 5] [--out FILE.json]

The loop is the benchmark's (``stickslip.bench.speed.batch_loop``: ``pd_gravity`` with
per-copy gains, Coulomb + viscous friction with per-copy levels), every step's torques
recorded. Each repeat runs, interleaved, ``abaInParallel`` over the batch for the same
number of steps and the batch on the compiled path (``simulation.loop = "fast"``) and on
the numpy path (``"general"``), for each thread count; the least disturbed (minimum)
time of each counts. Printed: the times, their ratio to ``abaInParallel`` on the same
thread count, and the gain of the second thread.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from stickslip import Robot  # noqa: E402
from stickslip.bench import cases  # noqa: E402
from stickslip.bench.speed import ParallelAbaReference, batch_loop  # noqa: E402
from stickslip.simulation import SimulationOptions  # noqa: E402
from stickslip.simulation.batch import simulate_batch  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="ur5")
    parser.add_argument("--batch", type=int, default=1024)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    robot = Robot.load(args.robot)
    B, steps = args.batch, args.steps
    loop = batch_loop(robot, B)
    q0, v0 = cases.batch_states(robot.nv, B)
    runs = {path: SimulationOptions(duration=steps * cases.DT, method="timestep",
                                    dt=cases.DT, loop=path) for path in ("fast", "general")}
    best: dict[str, float] = {}
    for th in (1, 2):  # warm-up: compile, load caches
        for opts in runs.values():
            simulate_batch(loop, q0, v0, opts, threads=th)
    refs = {th: ParallelAbaReference(robot, B, th, calls=steps) for th in (1, 2)}
    for _ in range(args.repeats):
        for th in (1, 2):
            key = f"abaInParallel, {th} thread(s)"
            best[key] = min(best.get(key, float("inf")), refs[th]() * B * steps)
            for path, opts in runs.items():
                start = time.perf_counter()
                traj = simulate_batch(loop, q0, v0, opts, threads=th)
                elapsed = time.perf_counter() - start
                assert traj.stats["compiled"] == (path == "fast")
                key = f"{'compiled' if path == 'fast' else 'numpy'} path, {th} thread(s)"
                best[key] = min(best.get(key, float("inf")), elapsed)
    print(f"{args.robot}, B = {B}, {steps} steps, every step's torques recorded; "
          f"best of {args.repeats}")
    print("| run | 1 thread [s] | 2 threads [s] | gain | / abaInParallel (1, 2 threads) |")
    print("|---|---|---|---|---|")
    for name in ("abaInParallel", "compiled path", "numpy path"):
        one, two = best[f"{name}, 1 thread(s)"], best[f"{name}, 2 thread(s)"]
        a1, a2 = best["abaInParallel, 1 thread(s)"], best["abaInParallel, 2 thread(s)"]
        print(f"| {name} | {one:.3f} | {two:.3f} | {one / two:.2f} | "
              f"{one / a1:.2f}, {two / a2:.2f} |")
    if args.out:
        Path(args.out).write_text(json.dumps({"robot": args.robot, "B": B, "steps": steps,
                                              "repeats": args.repeats, "best_s": best},
                                             indent=2), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
