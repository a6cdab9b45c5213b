"""The first compiled run after an install: the UR5 ``timestep`` run of :mod:`.cases`
(2 s, dt = 1e-3) as ``stickslip run`` in a new process with an empty numba cache
(``NUMBA_CACHE_DIR`` a fresh folder), then the same run again on the cache it left.

Both are whole commands, timed in wall time from start to exit (what a user waits:
imports, loading the robot, compiling or loading the kernels, the run, the files), in
the same bench run; ``ratio`` is cold / warm. Each run's stderr is searched for the line
a compilation longer than :data:`~stickslip.simulation.jit.COMPILE_NOTICE_S` writes.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from ..simulation.jit import COMPILE_LINE, COMPILE_NOTICE_S
from . import cases

DURATION = 2.0
ROBOT = "ur5"


def scenario_toml(nv: int = 6) -> str:
    """The benchmark's UR5 closed loop (:mod:`.cases`) as a scenario file."""
    q0, _ = cases.initial_state(nv)
    fr, gains = cases.FRICTION, cases.GAINS
    return "\n".join([
        "[robot]", f'name = "{ROBOT}"', "",
        "[friction]", 'model = "coulomb_viscous"',
        *(f"{key} = {value!r}" for key, value in fr.items()), "",
        "[controller]", 'type = "pd_gravity"',
        *(f"{key} = {value!r}" for key, value in gains.items()), "",
        "[reference]", f"q = {[0.0] * nv}", "",
        "[initial]", f"q = {[float(x) for x in q0]}", "",
        "[simulation]", 'method = "timestep"', f"duration = {DURATION}", f"dt = {cases.DT}",
        'loop = "fast"', ""])


def cold_and_warm(folder: Path) -> dict[str, Any]:
    """Time the run with an empty numba cache, then with the cache it filled.

    Returns:
        ``cold`` and ``warm``: ``wall_s`` [s], ``compile_line`` (the compilation notice
        was written), ``loop`` (which loop ran: ``fast`` is the compiled one);
        ``ratio`` (cold / warm wall time) and ``notice_s``.
    """
    folder.mkdir(parents=True, exist_ok=True)
    scenario = folder / "ur5_timestep.toml"
    scenario.write_text(scenario_toml(), encoding="utf-8")
    cache = folder / "numba-cache"
    cache.mkdir()  # empty: every kernel and law compiles in the first run
    package_root = str(Path(__file__).resolve().parents[2])
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache),
           "PYTHONPATH": os.pathsep.join(filter(None, [package_root,
                                                       os.environ.get("PYTHONPATH")]))}
    rows: dict[str, Any] = {}
    for label in ("cold", "warm"):
        out = folder / label
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "stickslip", "run", str(scenario),
                               "--out", str(out), "--quiet"], env=env, capture_output=True,
                              text=True)
        wall = time.perf_counter() - start
        if done.returncode != 0:
            raise RuntimeError(f"bench: the {label} UR5 run failed: {done.stderr.strip()}")
        summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
        rows[label] = {"wall_s": wall, "compile_line": COMPILE_LINE in done.stderr,
                       "loop": summary.get("loop")}
    rows["ratio"] = rows["cold"]["wall_s"] / rows["warm"]["wall_s"]
    rows["notice_s"] = COMPILE_NOTICE_S
    return rows
