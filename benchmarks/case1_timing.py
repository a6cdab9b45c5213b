"""Case 1's arrival time: which single reading of the paper moves it where.

    PYTHONPATH=. python benchmarks/case1_timing.py [--workers 2] [--out benchmarks/results]

The paper shows both joints arriving near t = 4.7 s (Figs. 7, 10-13); the exact
simulator (event method, analog control) with the printed parameters does not. Every
row below is the shipped ``stickslip/paper/case1.toml`` with ONE change (the Karnopp rows
share the paper's scheme: ``method = "karnopp"``, RK4 at ``dt = 1e-4`` s, DV = 1e-7, the
controller evaluated at every RK stage, unless the row changes one of these).

Per joint it reports the arrival ``t_rest`` (the joint's last ``stick`` event, i.e. when it
came to rest for good: in the Karnopp rows when it entered the zero-velocity band for
the last time), the first time ``|e| < 1e-4`` rad, the time from which it stays below
(``settling_time``), the overshoot past the target, and the torque-rate reversals
(``chattering_count`` at the 1 ms output rate). Writes ``case1_timing.json`` and
``case1_timing.md`` and prints the table; the total wall time is in both.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from stickslip import metrics
from stickslip.paper.runs import build, case_data

KARNOPP = {"simulation.method": "karnopp", "simulation.dt": 1e-4, "simulation.output_dt": 1e-3}
EPS, KP = np.array([0.04, 0.02]), np.array([41.9, 40.1])
ROWS: list[tuple[str, dict]] = [
    ("exact (event), printed", {}),
    ("exact, eps x 2", {"controller.eps": (2 * EPS).tolist()}),
    ("exact, eps = (0.08, 0.1)", {"controller.eps": [0.08, 0.1]}),
    ("exact, kp x 1.1", {"controller.kp": (1.1 * KP).tolist()}),
    ("exact, friction k_v = 2", {"friction.k_v": 2.0}),
    ("exact, qdot0 = 0.1", {"friction.qdot0": 0.1}),
    ("Karnopp, printed", KARNOPP),
    ("Karnopp, control held over the step", {**KARNOPP, "simulation.karnopp_control": "hold"}),
    *[(f"Karnopp, DV = {dv:g}", {**KARNOPP, "simulation.zero_velocity_band": dv})
      for dv in (1e-4, 1e-3, 2e-3, 3e-3, 4e-3, 6e-3, 1e-2)],
    *[(f"Karnopp, dt = {dt:g}", {**KARNOPP, "simulation.dt": dt, "simulation.output_dt": dt})
      for dt in (1e-3, 5e-3)],
    ("Karnopp, eps x 2", {**KARNOPP, "controller.eps": (2 * EPS).tolist()}),
    ("Karnopp, eps = (0.08, 0.1)", {**KARNOPP, "controller.eps": [0.08, 0.1]}),
    ("Karnopp, kp x 1.1", {**KARNOPP, "controller.kp": (1.1 * KP).tolist()}),
    ("Karnopp, friction k_v = 2", {**KARNOPP, "friction.k_v": 2.0}),
    ("Karnopp, qdot0 = 0.1", {**KARNOPP, "friction.qdot0": 0.1}),
]


def measure(changes: dict) -> dict:
    start = time.perf_counter()
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the SamplingWarning of alpha = 1e8 is expected
        traj = build(case_data("case1"), changes).run()
    return {"changes": changes, "t_rest": traj.stick_times(),
            "t_e_below_1e-4": metrics.arrival_time(traj, 1e-4),
            "t_settle_1e-4": metrics.settling_time(traj, band=1e-4),
            "overshoot": metrics.overshoot(traj).tolist(),
            "final_error": traj.error[-1].tolist(),
        "chattering_count": metrics.chattering_count(traj).tolist(),
        "wall_time_s": time.perf_counter() - start}


def _fmt(values) -> str:
    return " / ".join("-" if v is None else f"{v:.3f}" for v in values)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default=str(Path(__file__).parent / "results"))
    args = parser.parse_args()
    start = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        results = dict(zip([name for name, _ in ROWS],
                           pool.map(measure, [c for _, c in ROWS]), strict=True))
    total = time.perf_counter() - start
    lines = ["| run (one change) | t_rest j1 / j2 [s] | first abs(e) < 1e-4 [s] | stays "
             "< 1e-4 from [s] | overshoot [rad] | torque reversals j1 / j2 | wall [s] |",
             "|---|---|---|---|---|---|---|"]
    for name, r in results.items():
        over = " / ".join(f"{x:.1e}" for x in r["overshoot"])
        lines.append(f"| {name} | {_fmt(r['t_rest'])} | {_fmt(r['t_e_below_1e-4'])} | "
                     f"{_fmt(r['t_settle_1e-4'])} | {over} | "
                     f"{' / '.join(str(c) for c in r['chattering_count'])} | "
                     f"{r['wall_time_s']:.0f} |")
    lines.append(f"\nTotal wall time {total:.0f} s with {args.workers} workers.")
    text = "\n".join(lines)
    print(text)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "case1_timing.md").write_text(text + "\n", encoding="utf-8")
    (out / "case1_timing.json").write_text(json.dumps(
        {"rows": results, "wall_time_s": total, "workers": args.workers}, indent=1) + "\n",
        encoding="utf-8")


if __name__ == "__main__":
    main()
