"""Sweep engines side by side: one 64-point grid on UR5, wall time per engine.

    python benchmarks/sweep_engines.py [--scenario examples/ur5_stick_slip.toml]
        [--repeats 3] [--duration 2.0] [--general] [--out FILE.json]

The grid is ``controller.kp`` x ``controller.kv`` (8 x 8, one gain for every joint) on
the scenario (default the UR5 example) with ``method = "timestep"`` (``dt = 1e-3``), so
every engine applies. Each engine runs
the grid ``--repeats`` times (the best time counts; the first run also compiles or
warms caches, so one warm-up run of each precedes the timing); the times are reported
with their ratio to the inline process engine (one worker, no pool) measured in the
same run, and the largest relative difference of every metric from that reference.
``--general`` adds the inline process engine on the general (numpy) loop, run once.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from stickslip import Scenario, sweep  # noqa: E402

ENGINES = [  # (label, sweep keyword arguments)
    ("process, 1 worker (inline)", {"engine": "process", "workers": 1}),
    ("process, 2 workers", {"engine": "process", "workers": 2}),
    ("batch, 1 process, 1 thread", {"engine": "batch", "workers": 1}),
    ("batch, 1 process, 2 threads", {"engine": "batch", "workers": 1, "threads": 2}),
    ("batch, 2 worker processes", {"engine": "batch", "workers": 2}),
    ("dask LocalCluster, 2 process workers", {"engine": "dask", "workers": 2}),
]


def max_rel_diff(a, b) -> float:
    worst = 0.0
    for ra, rb in zip(a.rows, b.rows, strict=True):
        for key, va in ra.items():
            vb = rb.get(key)
            if key in ("wall_time_s", "engine") or not isinstance(va, float) or vb is None:
                continue
            worst = max(worst, abs(va - vb) / max(abs(va), abs(vb), 1e-300))
    return worst


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--scenario", default=str(ROOT / "examples" / "ur5_stick_slip.toml"))
    parser.add_argument("--general", action="store_true",
                        help="also time the general loop (inline, once)")
    parser.add_argument("--out", default=None, help="write the numbers as JSON here")
    args = parser.parse_args()
    os.environ.setdefault("PYTHONPATH", str(ROOT))  # for dask's spawned workers
    scenario = Scenario.from_toml(args.scenario).with_values(
        {"simulation.method": "timestep", "simulation.dt": 1e-3,
         "simulation.duration": args.duration})
    grid = {"controller.kp": [20.0 + 10.0 * i for i in range(8)],
            "controller.kv": [2.0 + 2.0 * i for i in range(8)]}
    load_start = os.getloadavg()[0]
    results, reference = [], None
    engines = [(label, kwargs, scenario, args.repeats) for label, kwargs in ENGINES]
    if args.general:
        engines.append(("process, 1 worker, general loop", ENGINES[0][1],
                        scenario.with_values({"simulation.loop": "general"}), 1))
    for label, kwargs, case, repeats in engines:
        if repeats > 1:
            sweep(case, grid, **kwargs)  # warm-up: numba caches, imports
        times, cpu = [], []
        for _ in range(repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            result = sweep(case, grid, **kwargs)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        if reference is None:
            reference = (result, min(times))
        row = {"engine": label, "used": result.engine, "wall_s": min(times),
               "wall_all_s": times, "parent_cpu_s": min(cpu),
               "ratio_to_inline": min(times) / reference[1],
               "max_rel_diff": max_rel_diff(reference[0], result),
               "failed": len(result.failed)}
        results.append(row)
        print(f"{label:40s} {row['wall_s']:7.2f} s  x{row['ratio_to_inline']:.2f}  "
              f"max rel diff {row['max_rel_diff']:.1e}  ({result.engine}: {result.note})",
              flush=True)
    doc = {"points": 64, "scenario": args.scenario, "robot": scenario.robot.name,
           "duration_s": args.duration, "dt_s": 1e-3, "cores": len(os.sched_getaffinity(0)),
           "load_avg_1min": [load_start, os.getloadavg()[0]], "results": results}
    if args.out:
        Path(args.out).write_text(json.dumps(doc, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
