"""The ``stickslip`` command: a thin dispatcher over library functions.

Exit codes: 0 success, 1 the simulation ran but failed (diverged), 2 bad input
(one line on stderr naming the culprit; ``--debug`` shows the traceback).
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence

from . import __version__
from .exceptions import StickslipError, StickslipWarning

VIEWER_TIMEOUT = 10.0  # [s] for a MeshCat server to start, and for each of its replies


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 2
    with warnings.catch_warnings():
        warnings.simplefilter("always", StickslipWarning)
        warnings.showwarning = _show_warning
        try:
            return int(args.func(args) or 0)
        except StickslipError as exc:
            if args.debug:
                raise
            print(f"stickslip: error: {one_line(exc)}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            if args.debug:
                raise
            print("stickslip: interrupted (no summary.json written)", file=sys.stderr)
            return 130


def one_line(message: object) -> str:
    """``message`` with every run of whitespace (newlines included) made one space."""
    return " ".join(str(message).split())


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Every warning as one line on stderr (numerical guards by their message alone)."""
    if issubclass(category, StickslipWarning):
        print(f"stickslip: warning: {one_line(message)}", file=sys.stderr)
    else:
        where = f"{os.path.basename(filename)}:{lineno}"
        print(f"stickslip: warning: {category.__name__}: {one_line(message)} ({where})",
              file=sys.stderr)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="stickslip", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"stickslip {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(title="commands", metavar="COMMAND")
    _add_run(sub)
    _add_view(sub)
    _add_robots(sub)
    _add_bench(sub)
    return parser


# ----------------------------------------------------------------------- run
def _add_run(sub) -> None:
    p = sub.add_parser("run", help="simulate a scenario file into a folder")
    p.add_argument("scenario", help="scenario TOML file")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE",
                   help="override a scenario value (TOML syntax), e.g. --set simulation.method="
                        '"timestep"; repeatable')
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    g = p.add_argument_group("MeshCat viewer (needs stickslip[meshcat])")
    g.add_argument("--meshcat", action="store_true",
                   help="stream the run to MeshCat (a server is started on 127.0.0.1 unless "
                        "--zmq-url names one); the page's URL is printed")
    g.add_argument("--zmq-url", metavar="URL",
                   help="a running MeshCat server, e.g. tcp://127.0.0.1:6000 (implies --meshcat)")
    g.add_argument("--rate", type=float, default=1.0,
                   help="real-time factor of the stream: 1 = real time (default), 0.1 = ten "
                        "times slower, 0 = as fast as the simulation runs")
    g.add_argument("--fps", type=float, default=30.0,
                   help="frames sent per simulated second (default 30)")
    g.add_argument("--no-markers", action="store_true",
                   help="do not mark stuck joints (red spheres)")
    g.add_argument("--open", action="store_true", help="open the page in a web browser")
    g.add_argument("--wait", action="store_true",
                   help="start simulating only once a browser shows the page")
    g.add_argument("--hold", action="store_true",
                   help="after the run, keep the viewer open, replaying the run in a loop, "
                        "until Ctrl-C")
    p.set_defaults(func=_cmd_run)


def _cmd_run(args) -> int:
    from .runner import run_to_dir
    from .scenario import Scenario

    scenario = Scenario.from_toml(args.scenario)
    if args.set:
        scenario = scenario.with_values(parse_assignments(args.set))
    viewer = _start_viewer(args, scenario) if args.meshcat or args.zmq_url else None
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="MeshCat viewer stopped")
            traj, summary = run_to_dir(scenario, args.out, [viewer] if viewer else [])
        if viewer is not None:
            _report_viewer(viewer, args)
    finally:
        if viewer is not None:
            viewer.close()
    if not traj.success:
        print(f"stickslip: run failed: {one_line(traj.message)} (partial trajectory kept in "
              f"{args.out})", file=sys.stderr)
        return 1
    if not args.quiet:
        err = summary["max_abs_final_error"]
        print(f"{summary['method']}: {len(traj)} samples, t = {traj.t[-1]:g} s, "
              f"max |final error| = {err:.3g}, stuck at end = {summary['stuck_at_end']}, "
              f"wall {summary['wall_time_s']:.2f} s -> {args.out}")
    return 0


def _start_viewer(args, scenario):
    """A streaming MeshCat viewer with the robot drawn, or None (and why) if none starts."""
    from .exceptions import OptionalDependencyError, ViewerError

    try:
        from .visualization import MeshcatViewer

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


def _report_viewer(viewer, args) -> None:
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
        _hold()


def _hold() -> None:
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


# ---------------------------------------------------------------------- view
def _add_view(sub) -> None:
    p = sub.add_parser("view", help="play a finished run back in MeshCat, or write it as one "
                                    "self-contained HTML file")
    p.add_argument("run_dir", metavar="DIR", help="a folder written by `stickslip run --out`")
    p.add_argument("--html", metavar="FILE",
                   help="write one HTML file (viewer and meshes embedded; opens offline) "
                        "instead of serving")
    p.add_argument("--fps", type=float, default=30.0,
                   help="animation frames per simulated second (default 30)")
    p.add_argument("--once", action="store_true", help="play once instead of looping")
    p.add_argument("--no-markers", action="store_true",
                   help="do not mark stuck joints (red spheres)")
    p.add_argument("--zmq-url", metavar="URL",
                   help="load the animation into this running MeshCat server and return, "
                        "instead of starting one and serving until Ctrl-C")
    p.add_argument("--open", action="store_true", help="open the page in a web browser")
    p.set_defaults(func=_cmd_view)


def _cmd_view(args) -> int:
    from .run_dir import read_run

    record = read_run(args.run_dir)
    traj = record.trajectory
    what = f"{record.title}: {len(traj)} samples, t = {traj.t[0]:g}..{traj.t[-1]:g} s"
    if args.html:
        from .visualization import export_html

        path = export_html(record.robot, traj, args.html, fps=args.fps, loop=not args.once,
                           markers=not args.no_markers, title=record.title)
        print(f"{path} ({path.stat().st_size / 1e6:.1f} MB; {what})")
        return 0
    from .visualization import MeshcatViewer

    with MeshcatViewer(args.zmq_url, fps=args.fps, markers=not args.no_markers,
                       timeout=VIEWER_TIMEOUT) as viewer:
        viewer.play(traj, record.robot, loop=not args.once)
        print(f"MeshCat: {viewer.url} ({what})", flush=True)
        if args.open:
            viewer.open()
        if viewer.server is not None:
            print("MeshCat: serving until Ctrl-C", flush=True)
            _hold()
    return 0


def parse_assignments(items: Sequence[str]) -> dict:
    """``["controller.kp=40", "simulation.method=\\"timestep\\""]`` -> dotted dict."""
    from .exceptions import ScenarioError
    from .scenario import tomllib

    out = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ScenarioError(f"--set {item!r}: expected TABLE.KEY=VALUE")
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = text  # a bare word: take it as a string
        out[key.strip()] = value
    return out


# -------------------------------------------------------------------- robots
def _add_robots(sub) -> None:
    p = sub.add_parser("robots", help="list the robots that load by name")
    p.set_defaults(func=_cmd_robots)


def _cmd_robots(args) -> int:
    from .catalog import erd_robots, robots_dir, shipped_robots

    print(f"robots/ ({robots_dir()}):")
    for name in shipped_robots():
        print(f"  {name}")
    print("example-robot-data:")
    print("  " + ", ".join(erd_robots()))
    return 0


# --------------------------------------------------------------------- bench
def _add_bench(sub) -> None:
    p = sub.add_parser("bench", help="measure speed and accuracy; write JSON, Markdown, plot")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--quick", action="store_true",
                   help="fewer robots, repeats and step sizes (under two minutes)")
    p.set_defaults(func=_cmd_bench)


def _cmd_bench(args) -> int:
    from .bench import run_benchmarks, summary_line

    results = run_benchmarks(args.out, quick=args.quick,
                             progress=lambda line: print(f"bench: {line}", file=sys.stderr))
    print(f"{summary_line(results)} -> {args.out}/results.md")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
