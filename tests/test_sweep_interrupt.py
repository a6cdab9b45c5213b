"""Ctrl-C during ``stickslip sweep`` keeps every completed point; re-running resumes."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Each point: 4000 steps of the general (numpy) loop, a fraction of a second.
SCENARIO = """
[robot]
name = "slider_1dof"
[friction]
model = "coulomb"
a = 0.1
[controller]
type = "pd"
kp = 1.0
kv = 0.2
[initial]
q = [1.0]
[simulation]
method = "timestep"
duration = 4.0
dt = 1e-3
output_dt = 0.01
loop = "general"
"""


def _records(out: Path) -> dict[str, int]:
    return {p.name: p.stat().st_mtime_ns for p in (out / "points").glob("[0-9]*.json")}


# The batch engine runs a chunk of points in milliseconds once its kernels are compiled:
# with only a few chunks left it could finish between the first records and the SIGINT
# on a loaded machine, so it gets more points.
@pytest.mark.parametrize("engine,n", [("process", 10), ("batch", 60)])
def test_sigint_keeps_completed_points_and_resume_runs_each_once(tmp_path, engine, n):
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "stickslip", "sweep", str(path), "--grid",
           f"controller.kp=linspace(1, 2, {n})", "--out", str(out), "--engine", engine,
           "--workers", "2", "--chunk", "2", "--quiet"]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.monotonic() + 120
    while len(_records(out)) < 2 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert proc.poll() is None, "the sweep ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.count("\n") == 1
    saved = _records(out)
    assert 2 <= len(saved) < n
    assert f"sweep interrupted: {len(saved)} points saved" in err
    with open(out / "points.csv", newline="") as fh:  # the table has every saved point
        assert sorted(int(r["index"]) for r in csv.DictReader(fh)) == sorted(
            int(name[:6]) for name in saved)
    assert not list(out.rglob("*.tmp"))

    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    with open(out / "points.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["index"]) for r in rows] == list(range(n))  # each point exactly once
    assert all(r["status"] == "ok" for r in rows)
    after = _records(out)
    assert len(after) == n and {k: after[k] for k in saved} == saved  # not run again
    doc = json.loads((out / "points.json").read_text())
    assert doc["completed"] == n and len(doc["points"]) == n
