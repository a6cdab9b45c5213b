"""The MeshCat viewer of ``stickslip run --meshcat`` and ``stickslip view``: its options
checked before anything runs, started, reported on, held open."""

from __future__ import annotations

import sys
from pathlib import Path

VIEWER_TIMEOUT = 10.0  # [s] for a MeshCat server to start, and for each of its replies


def check_viewer_args(args, duration: float) -> None:
    """Bad viewer options are bad input, found before anything runs."""
    from ..visualization.animation import check_fps, check_frames
    from ..visualization.connection import check_zmq_url

    if args.zmq_url is not None:
        check_zmq_url(args.zmq_url)
    check_frames(duration, check_fps(args.fps))


def check_frames_early(args) -> None:
    """``--fps`` against the scenario file's own ``[simulation] duration``, before the
    scenario (Pinocchio, SciPy, the kernels) loads: a frame budget overrun is refused in
    a moment. A duration that is absent, set by ``--set`` or unreadable here is checked
    by :func:`check_viewer_args` once the scenario is built."""
    from ..results.io import tomllib

    if any(item.partition("=")[0].strip() == "simulation.duration" for item in args.set):
        return
    try:
        tables = tomllib.loads(Path(args.scenario).read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):  # reported when the scenario loads
        return
    simulation = tables.get("simulation")
    duration = simulation.get("duration") if isinstance(simulation, dict) else None
    if isinstance(duration, (int, float)) and not isinstance(duration, bool) \
            and 0 < duration < float("inf"):
        from ..visualization.animation import check_fps, check_frames

        check_frames(float(duration), check_fps(args.fps))


def start_viewer(args, scenario):
    """A streaming MeshCat viewer with the robot drawn, or None (and why) if none starts."""
    from ..exceptions import OptionalDependencyError, ViewerError

    try:
        from ..visualization import MeshcatViewer

        viewer = MeshcatViewer(args.zmq_url, fps=args.fps, rate=args.rate,
                               markers=not args.no_markers, timeout=VIEWER_TIMEOUT)
    except (ViewerError, OptionalDependencyError) as exc:
        print(f"stickslip: MeshCat viewer could not start ({exc}); running without it",
              file=sys.stderr)
        return None
    try:
        viewer.show(scenario.robot, scenario.q0)
    except ViewerError as exc:
        viewer.close()
        print(f"stickslip: MeshCat viewer could not draw {scenario.robot.name} ({exc}); "
              "running without it", file=sys.stderr)
        return None
    pace = f"{viewer.rate:g} x real time" if viewer.rate else "unpaced"
    print(f"MeshCat: {viewer.url} ({viewer.fps:g} fps, {pace})", flush=True)
    if args.open:
        viewer.open()
    if args.wait:
        print("MeshCat: waiting for a browser to open the page (Ctrl-C to stop)", flush=True)
        viewer.wait_for_browser()
    return viewer


def report_viewer(viewer, args) -> None:
    if viewer.error:
        print(f"stickslip: MeshCat viewer stopped during the run ({viewer.error}); the run "
              "completed without it", file=sys.stderr)
        return
    if not args.quiet:
        st = viewer.stats
        print(f"MeshCat: {st['frames']} frames streamed in {st['send_time_s']:.2f} s "
              f"(+{st['sleep_time_s']:.2f} s pacing)")
    if args.hold:
        print(f"MeshCat: replaying the run at {viewer.url}; Ctrl-C to stop", flush=True)
        hold()


def hold() -> None:
    """Sleep until Ctrl-C (or SIGTERM), keeping a viewer's server alive."""
    import signal
    import time

    def stop(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)

