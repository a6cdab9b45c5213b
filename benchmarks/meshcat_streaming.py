"""What streaming a run to MeshCat costs, against the simulation itself, in one process.

    python benchmarks/meshcat_streaming.py [SCENARIO.toml] [--fps 30] [--repeats 5]
                                           [--method event] [--browser] [--json FILE]

Runs the scenario (default ``examples/ur5_stick_slip.toml``: UR5, 2 s) alternately
without and with a :class:`~stickslip.visualization.MeshcatViewer` observer, unpaced
(``rate = 0``: pacing to real time is a deliberate slow-down, not a cost), against a
MeshCat server started on 127.0.0.1. Reports medians of:

- ``sim_s``: wall time of the plain run (the reference, measured in the same run);
- ``stream_s``: wall time of the run with the viewer attached;
- ``overhead_ratio = (stream_s - sim_s) / sim_s`` (the bar: < 1, streaming costs less
  than the simulation);
- ``send_s``: time the viewer itself spent sending frames (its own clock);
- ``cpu_overhead_ratio``: the same ratio in this process's CPU time (less sensitive to
  other load on the machine), and ``server_cpu_s``: CPU time the MeshCat server process
  spent per streamed run (Linux: from /proc), which runs beside the simulation;
- ``setup_s``: drawing the robot once (meshes sent) before the run, and
  ``server_start_s``: starting the MeshCat server; both paid once per viewer, reported
  apart and also as ``with_setup_ratio = (stream_s - sim_s + setup_s) / sim_s``.

``--browser`` keeps a headless Chromium on the page while streaming (the server then
forwards every frame to it, and its rendering competes for the same cores).
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import stickslip as ss  # noqa: E402
from stickslip.visualization import MeshcatViewer  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default=str(HERE.parent / "examples" /
                                                           "ur5_stick_slip.toml"))
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--method", default=None, help="override [simulation] method")
    parser.add_argument("--browser", action="store_true",
                        help="keep headless Chromium on the page while streaming")
    parser.add_argument("--json", metavar="FILE", help="also write the results here")
    args = parser.parse_args(argv)

    scenario = ss.Scenario.from_toml(args.scenario)
    overrides = {"method": args.method} if args.method else {}
    scenario.run(**overrides)  # warm-up: imports, caches

    start = time.perf_counter()
    viewer = MeshcatViewer(fps=args.fps, rate=0.0)
    server_start = time.perf_counter() - start
    browser = _open_browser(viewer.url) if args.browser else None
    try:
        start = time.perf_counter()
        viewer.show(scenario.robot, scenario.q0)
        setup = time.perf_counter() - start
        sim, stream, send, frames = [], [], [], []
        cpu_sim, cpu_stream, server_cpu = [], [], []
        for _ in range(args.repeats):
            start, cpu = time.perf_counter(), time.process_time()
            scenario.run(**overrides)
            sim.append(time.perf_counter() - start)
            cpu_sim.append(time.process_time() - cpu)
            server = _cpu_seconds(viewer.server.process.pid)
            start, cpu = time.perf_counter(), time.process_time()
            scenario.run(observers=[viewer], **overrides)
            stream.append(time.perf_counter() - start)
            cpu_stream.append(time.process_time() - cpu)
            server_cpu.append(_cpu_seconds(viewer.server.process.pid) - server)
            send.append(viewer.stats["send_time_s"])
            frames.append(viewer.stats["frames"])
            if viewer.error:
                raise SystemExit(f"viewer failed: {viewer.error}")
    finally:
        if browser is not None:
            browser.terminate()
            browser.wait(10)
        viewer.close()

    sim_s, stream_s = statistics.median(sim), statistics.median(stream)
    result = {
        "scenario": str(args.scenario), "robot": scenario.robot.name,
        "method": args.method or scenario.options.method,
        "duration_s": scenario.options.duration, "fps": args.fps, "frames": frames[-1],
        "browser": bool(args.browser), "repeats": args.repeats,
        "sim_s": sim_s, "stream_s": stream_s,
        "overhead_ratio": (stream_s - sim_s) / sim_s,
        "send_s": statistics.median(send), "setup_s": setup, "server_start_s": server_start,
        "with_setup_ratio": (stream_s - sim_s + setup) / sim_s,
        "cpu_sim_s": statistics.median(cpu_sim), "cpu_stream_s": statistics.median(cpu_stream),
        "cpu_overhead_ratio": (statistics.median(cpu_stream) - statistics.median(cpu_sim))
        / statistics.median(cpu_sim),
        "server_cpu_s": statistics.median(server_cpu),
        "sim_all_s": sim, "stream_all_s": stream,
    }
    for key in ("robot", "method", "duration_s", "fps", "frames", "browser", "sim_s",
                "stream_s", "overhead_ratio", "send_s", "setup_s", "server_start_s",
                "with_setup_ratio", "cpu_sim_s", "cpu_stream_s", "cpu_overhead_ratio",
                "server_cpu_s"):
        value = result[key]
        print(f"{key:>17}: {value:.3f}" if isinstance(value, float) else f"{key:>17}: {value}")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    return 0 if result["overhead_ratio"] < 1.0 else 1


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process [s] (Linux /proc; NaN elsewhere)."""
    import os

    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return float("nan")


def _open_browser(url: str) -> subprocess.Popen:
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise SystemExit("--browser: install chromium (apt-get install chromium)")
    profile = tempfile.mkdtemp(prefix="stickslip-bench-chromium-")
    proc = subprocess.Popen(
        [chromium, "--headless", "--no-sandbox", "--use-angle=swiftshader",
         "--enable-unsafe-swiftshader", f"--user-data-dir={profile}",
         "--remote-debugging-port=0", "--window-size=800,600", url],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(5.0)  # let it load the page and open its websocket
    return proc


if __name__ == "__main__":
    sys.exit(main())
