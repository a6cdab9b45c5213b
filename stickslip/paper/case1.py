"""Case 1 (Section 5.1): positional regulation with the time-invariant regulator.

Runs the shipped ``case1.toml`` four ways: with and without the nonlinear
compensator (Eq. 7; without it the controller is PD + gravity, Fig. 6), each with the
exact ``event`` method (the reference, an analog controller) and with the paper's
own ``karnopp`` scheme (fixed-step RK4, zero-velocity band DV = 1e-7).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..controllers import q_max
from ..controllers.invariant_set import invariant_radius
from ..results.io import write_json, write_text
from .runs import Variant, case_data, case_text, run_summary, run_variants, save_trajectories

#: fixed step of the Karnopp runs [s]; DV = 1e-7 would need ~1e-7 s to be landed in.
KARNOPP_DT = 1e-4
#: what summary.json keeps of each run
RUN_KEYS = ("success", "message", "method", "control", "final_error", "max_abs_final_error",
            "stuck_at_end", "stick_time", "events", "rms_error", "max_torque_rate",
            "torque_total_variation", "chattering_count", "control_effort", "regulator",
            "steps", "wall_time_s")


def variants(karnopp_dt: float = KARNOPP_DT) -> list[Variant]:
    without = {"controller.type": "pd_gravity", "controller.eps": None,
               "controller.alpha": None, "controller.tau_max": None}
    karnopp = {"simulation.method": "karnopp", "simulation.dt": karnopp_dt,
               "simulation.output_dt": max(karnopp_dt, 1e-3)}
    return [
        Variant("with_compensator", "with compensator (event)"),
        Variant("without_compensator", "PD + gravity only (event)", without),
        Variant("karnopp_with_compensator", f"with compensator (Karnopp RK4, dt={karnopp_dt:g})",
                karnopp),
        Variant("karnopp_without_compensator",
                f"PD + gravity only (Karnopp RK4, dt={karnopp_dt:g})", {**without, **karnopp}),
    ]


def run_case1(out: str | os.PathLike, figures: bool = True, workers: int | None = None,
              karnopp_dt: float = KARNOPP_DT) -> dict[str, Any]:
    """Run Case 1 into ``out``: ``summary.json``, one ``.npz`` per run, Figures 6-13."""
    start = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = case_data("case1")
    runs = run_variants(data, variants(karnopp_dt), workers)
    save_trajectories(out, runs)
    trajectories = {name: traj for name, (_, traj) in runs.items()}
    write_text(out / "case1.toml", case_text("case1"))
    ctrl, fric = data["controller"], data["friction"]
    bound = q_max(ctrl["tau_max"], ctrl["eps"], ctrl["alpha"])
    dead_band = np.asarray(fric["tau_max"]) / np.asarray(ctrl["kp"])
    summary: dict[str, Any] = {
        "case": "case1",
        "q_max": bound.tolist(),
        "invariant_radius": invariant_radius(ctrl["kp"], ctrl["tau_max"], ctrl["eps"],
                                             ctrl["alpha"]).tolist(),
        "dead_band": dead_band.tolist(),
        "runs": {name: run_summary(*run, RUN_KEYS) for name, run in runs.items()},
    }
    with_err = np.abs(trajectories["with_compensator"].error[-1])
    without_err = np.abs(trajectories["without_compensator"].error[-1])
    summary["checks"] = {
        "with_compensator_within_q_max": (with_err <= bound).tolist(),
        "without_compensator_dead_band_relative_error":
            (np.abs(without_err - dead_band) / dead_band).tolist(),
    }
    if figures:
        from .figures import case1_figures

        summary["figures"] = case1_figures(out, trajectories, bound, dead_band)
    summary["wall_time_s"] = time.perf_counter() - start
    write_json(out / "summary.json", summary)
    return summary
