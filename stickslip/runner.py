"""Run a scenario into a folder: ``trajectory.npz``, ``scenario.toml``, ``summary.json``.

Files are written atomically and ``summary.json`` last, so its presence means the
folder is complete. A run that stopped early still writes its partial trajectory and
a summary with ``success = false``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from .exceptions import OutputError
from .results.io import write_json, write_text
from .scenario import Scenario
from .results.summary import summarize
from .results import Trajectory


def run_to_dir(scenario: Scenario, out_dir: str | os.PathLike,
               observers: Sequence = ()) -> tuple[Trajectory, dict]:
    """Simulate ``scenario`` and write its outputs to ``out_dir``; return both.

    A ``summary.json`` left by an earlier run in the folder is removed first, so that
    an interrupted run (Ctrl-C, a crash) never leaves a folder whose summary belongs to
    other files.

    Raises:
        OutputError: the folder or a file in it cannot be written.
    """
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "summary.json").unlink(missing_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot write the output folder {out}: {exc.strerror or exc}") \
            from None
    traj = scenario.run(observers=observers)
    try:
        traj.save(out / "trajectory.npz")
        write_text(out / "scenario.toml", scenario.to_toml())
        summary = summarize(traj, scenario.controller, scenario.robot, scenario.reference)
        source = scenario.robot.source
        summary["robot"] = {
            "name": scenario.robot.name,
            "urdf": str(source.urdf) if source else None,
            "package_dirs": [str(p) for p in source.package_dirs] if source else [],
        }
        summary["scenario"] = str(Path(scenario.source).resolve()) if scenario.source else None
        estimate = scenario.controller.gravity_model
        if hasattr(estimate, "summary"):  # Appendix A's estimate (gravity = "estimated")
            summary["gravity_estimate"] = estimate.summary(scenario.robot)
        write_json(out / "summary.json", summary)
    except OSError as exc:
        raise OutputError(f"cannot write to {out}: {exc.strerror or exc} "
                          f"({getattr(exc, 'filename', None) or out})") from None
    return traj, summary
