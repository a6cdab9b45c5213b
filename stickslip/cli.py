"""The ``stickslip`` command: a thin dispatcher over library functions.

Exit codes: 0 success, 1 the simulation ran but failed (diverged) or a paper check
missed its bar, 2 bad input (one line on stderr naming the culprit; ``--debug`` shows
the traceback).
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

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
    parser = argparse.ArgumentParser(
        prog="stickslip", description="Robot arms with stick-slip joint friction and the "
        "smooth robust compensators of Cai & Song (1994), on Pinocchio.",
        epilog="`stickslip COMMAND --help` for a command's options.")
    parser.add_argument("--version", action="version", version=f"stickslip {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(title="commands", metavar="COMMAND")
    _add_run(sub)
    _add_paper(sub)
    _add_view(sub)
    _add_plot(sub)
    _add_robots(sub)
    _add_bench(sub)
    _add_sweep(sub)
    _add_identify(sub)
    return parser


# ----------------------------------------------------------------------- run
def _add_run(sub) -> None:
    p = sub.add_parser("run", help="simulate a scenario file into a folder")
    p.add_argument("scenario", help="scenario TOML file")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE",
                   help="override a scenario value (TOML syntax), e.g. --set simulation.method="
                        '"timestep"; repeatable')
    p.add_argument("--quiet", action="store_true",
                   help="print nothing on success, no progress line (there is none when "
                        "stderr is not a terminal)")
    _add_package_dir(p)
    p.add_argument("--plot", action="store_true",
                   help="also draw the run into OUT/plot.png (needs stickslip[plot])")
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
    if args.meshcat or args.zmq_url:
        _check_frames_early(args)
    from .progress import RunProgress, wanted
    from .runner import run_to_dir
    from .scenario import Scenario

    if args.plot:  # before the run: a missing matplotlib is said at once
        from .results.plot import pyplot

        pyplot("stickslip run --plot")
    scenario = Scenario.from_toml(args.scenario)
    if args.set:
        scenario = scenario.with_values(parse_assignments(args.set))
    _declare_package_dirs(scenario.robot, args.package_dir)
    if args.meshcat or args.zmq_url:
        _check_viewer_args(args, scenario.options.duration)
    viewer = _start_viewer(args, scenario) if args.meshcat or args.zmq_url else None
    try:
        with warnings.catch_warnings(), RunProgress(enabled=wanted(args.quiet)) as progress:
            warnings.filterwarnings("ignore", message="MeshCat viewer stopped")
            traj, summary = run_to_dir(scenario, args.out, [progress, viewer])
        if viewer is not None:
            _report_viewer(viewer, args)
    finally:
        if viewer is not None:
            viewer.close()
    if args.plot:
        from .run_dir import run_title
        from .run_plot import PLOT_FILE, plot_run

        plot_run(traj, summary, os.path.join(args.out, PLOT_FILE), run_title(Path(args.out)))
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


def _add_package_dir(p) -> None:
    p.add_argument("--package-dir", action="append", default=[], metavar="DIR",
                   help="a folder holding the robot's ROS packages (or a package itself), "
                        "searched first for package:// meshes; repeatable (then "
                        "[robot] package_dirs, ROS_PACKAGE_PATH, the URDF's folder and its "
                        "parents)")


def _declare_package_dirs(robot, dirs) -> None:
    """Put the ``--package-dir`` folders first in ``robot``'s package folders."""
    if dirs and robot.source is not None:
        from .robot.catalog import with_package_dirs

        robot.source = with_package_dirs(robot.source, dirs)


def _check_viewer_args(args, duration: float) -> None:
    """Bad viewer options are bad input, found before anything runs."""
    from .visualization.animation import check_fps, check_frames
    from .visualization.connection import check_zmq_url

    if args.zmq_url is not None:
        check_zmq_url(args.zmq_url)
    check_frames(duration, check_fps(args.fps))


def _check_frames_early(args) -> None:
    """``--fps`` against the scenario file's own ``[simulation] duration``, before the
    scenario (Pinocchio, SciPy, the kernels) loads: a frame budget overrun is refused in
    a moment. A duration that is absent, set by ``--set`` or unreadable here is checked
    by :func:`_check_viewer_args` once the scenario is built."""
    from .results.io import tomllib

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
        from .visualization.animation import check_fps, check_frames

        check_frames(float(duration), check_fps(args.fps))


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
    p.add_argument("--plots", action="store_true",
                   help="with --html: show the run's plots (those of `stickslip plot DIR`) "
                        "under the 3D playback (needs stickslip[plot])")
    p.add_argument("--fps", type=float, default=30.0,
                   help="animation frames per simulated second (default 30)")
    p.add_argument("--once", action="store_true", help="play once instead of looping")
    p.add_argument("--no-markers", action="store_true",
                   help="do not mark stuck joints (red spheres)")
    p.add_argument("--zmq-url", metavar="URL",
                   help="load the animation into this running MeshCat server and return, "
                        "instead of starting one and serving until Ctrl-C")
    p.add_argument("--open", action="store_true", help="open the page in a web browser")
    _add_package_dir(p)
    p.set_defaults(func=_cmd_view)


def _cmd_view(args) -> int:
    from .exceptions import ParameterError
    from .run_dir import read_run

    if args.zmq_url is not None:
        from .visualization.connection import check_zmq_url

        check_zmq_url(args.zmq_url)
    if args.plots and not args.html:
        raise ParameterError("--plots goes with --html FILE (plots are drawn under the "
                             "playback in the page); `stickslip plot DIR` draws them alone")
    if args.html:
        from .visualization.html import check_output

        check_output(args.html)
    if args.plots:  # before the run is read: a missing matplotlib is said at once
        from .results.plot import pyplot

        pyplot("stickslip view --plots")
    record = read_run(args.run_dir, package_dirs=args.package_dir)
    traj = record.trajectory
    _check_viewer_args(args, float(traj.t[-1] - traj.t[0]))
    what = f"{record.title}: {len(traj)} samples, t = {traj.t[0]:g}..{traj.t[-1]:g} s"
    if args.html:
        from .visualization.html import run_plots, write_html

        page = write_html(record.robot, traj, args.html, fps=args.fps, loop=not args.once,
                          markers=not args.no_markers, title=record.title,
                          figures=run_plots(record) if args.plots else ())
        print(f"{page.path} ({page.describe()}; {what})")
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


# ---------------------------------------------------------------------- plot
def _add_plot(sub) -> None:
    p = sub.add_parser("plot", help="draw a finished run (q, error, torques, velocity, "
                                    "stick intervals) into DIR/plot.png")
    p.add_argument("run_dir", metavar="DIR",
                   help="a folder written by `stickslip run --out` (-> DIR/plot.png) or by "
                        "`stickslip paper --out` (-> DIR/plot_<run>.png per run)")
    p.add_argument("--joints", metavar="J1,J2,...",
                   help="the joints to draw, by name or 0-based index (default: all, or the "
                        "7 with the largest RMS error)")
    p.set_defaults(func=_cmd_plot)


def _cmd_plot(args) -> int:
    from .run_plot import plot_dir

    joints = [j.strip() for j in args.joints.split(",")] if args.joints else None
    for path in plot_dir(args.run_dir, joints):
        print(path)
    return 0


def parse_assignments(items: Sequence[str]) -> dict:
    """``["controller.kp=40", "simulation.method=\\"timestep\\""]`` -> dotted dict."""
    from .exceptions import ScenarioError
    from .results.io import tomllib
    from .scenario import loads_toml

    out = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ScenarioError(f"--set {item!r}: expected TABLE.KEY=VALUE")
        try:
            value = loads_toml(f"v = {text}", f"--set {key.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text  # a bare word: take it as a string
        out[key.strip()] = value
    return out


# --------------------------------------------------------------------- paper
def _add_paper(sub) -> None:
    p = sub.add_parser("paper", help="reproduce a case of Cai & Song (1994), Section 5")
    p.add_argument("case", choices=["case1", "case2"], help="Section 5.1 or 5.2")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--workers", type=int, default=None,
                   help="processes for the runs (default: one per core, at most 4)")
    p.add_argument("--quiet", action="store_true",
                   help="no progress line (there is none when stderr is not a terminal); "
                        "the checks are still printed")
    p.set_defaults(func=_cmd_paper)


def _cmd_paper(args) -> int:
    from .out_dir import OutLock, check_out, temp_patterns
    from .paper import CASES
    from .progress import wanted

    out = check_out(args.out)
    if not args.no_figures:  # before minutes of runs: a missing matplotlib is said at once
        from .results.plot import pyplot

        pyplot("stickslip paper's figures (--no-figures skips them)")
    stale = temp_patterns(("summary.json", "*.npz", "*.toml")) + (".fig*.tmp.png",)
    with OutLock(out, stale):
        summary = CASES[args.case](out, figures=not args.no_figures, workers=args.workers,
                                   progress=wanted(args.quiet))
    failed = [name for name, run in summary["runs"].items() if not run["success"]]
    missed = [name for name, check in summary.get("checks", {}).items() if not check["pass"]]
    for line in summary_lines(summary):
        print(line)
    if failed:
        print(f"stickslip: runs failed: {', '.join(failed)}", file=sys.stderr)
    if missed:
        print(f"stickslip: checks failed: {', '.join(missed)}", file=sys.stderr)
    return 1 if failed or missed else 0


def summary_lines(summary: dict) -> list[str]:
    lines = [f"{summary['case']}: {len(summary['runs'])} runs in {summary['wall_time_s']:.1f} s"]
    for name, run in summary["runs"].items():
        err = ", ".join(f"{e:.3g}" for e in run["final_error"])
        rate = ", ".join(f"{r:.3g}" for r in run["max_torque_rate"])
        lines.append(f"  {name:30s} {run['method']:8s} final error [{err}] rad, "
                     f"max torque rate [{rate}] N·m/s")
    from .paper.checks import check_line

    for key, value in summary.get("checks", {}).items():
        lines.append(f"  {check_line(key, value)}")
    if "beta_from_bounds" in summary:  # case2: Eqs. (B4)-(B6) beside Table V
        b = summary["beta_from_bounds"]
        lines.append("  beta1-3 from the model error (B4-B6, k = 1): "
                     f"[{', '.join(f'{x:.3g}' for x in b['derived'])}]; Table V: "
                     f"[{', '.join(f'{x:g}' for x in b['table_v'])}]")
    return lines


# -------------------------------------------------------------------- robots
def _add_robots(sub) -> None:
    p = sub.add_parser("robots", help="list the robots that load by name")
    p.set_defaults(func=_cmd_robots)


def _cmd_robots(args) -> int:
    from .robot.catalog import ERD_HINT, erd_robots, have_erd, robots_dir, shipped_robots

    print(f"robots/ ({robots_dir()}):")
    for name in shipped_robots():
        print(f"  {name}")
    if have_erd():
        print("example-robot-data:")
        print("  " + ", ".join(erd_robots()))
    else:
        print(f"example-robot-data: not installed ({ERD_HINT})")
    return 0


# --------------------------------------------------------------------- bench
def _add_bench(sub) -> None:
    p = sub.add_parser("bench", help="measure speed and accuracy; write JSON, Markdown, plot")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--quick", action="store_true",
                   help="fewer robots, repeats and step sizes, no run with an empty numba "
                        "cache (under two minutes)")
    p.add_argument("--quiet", action="store_true",
                   help="no progress lines (there are none when stderr is not a terminal)")
    p.add_argument("--docs", default=None, metavar="FILE",
                   help="also write the tables into FILE between its performance markers "
                        "(the project's docs/performance.md)")
    p.set_defaults(func=_cmd_bench)


def _cmd_bench(args) -> int:
    from .bench import run_benchmarks, summary_line
    from .progress import wanted

    say = (lambda line: print(f"bench: {line}", file=sys.stderr)) if wanted(args.quiet) else None
    results = run_benchmarks(args.out, quick=args.quick, progress=say)
    print(f"{summary_line(results)} -> {args.out}/results.md")
    if args.docs:
        from pathlib import Path

        from .bench.report import update_docs
        from .exceptions import OutputError

        try:
            update_docs(Path(args.docs), results)
        except (OSError, ValueError) as exc:
            raise OutputError(f"bench --docs {args.docs}: {exc}") from None
    return 0


# --------------------------------------------------------------------- sweep
class _AxisAction(argparse.Action):
    """``--grid`` and ``--zip`` into one ordered list of ``(kind, spec)``."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        items = list(getattr(namespace, self.dest) or [])
        items.append((option_string.lstrip("-"), values))
        setattr(namespace, self.dest, items)


def _add_sweep(sub) -> None:
    p = sub.add_parser("sweep", help="run a scenario over a grid of values; one row of "
                                     "metrics per point (points.csv, points.json)")
    p.add_argument("scenario", help="scenario TOML file")
    p.add_argument("--grid", action=_AxisAction, dest="axes", metavar="KEY=VALUES",
                   help="one axis of the grid: KEY=V1,V2,... (TOML values), "
                        "KEY=linspace(START,STOP,N) or KEY=geomspace(START,STOP,N); "
                        "repeatable, the points are the cartesian product")
    p.add_argument("--zip", action=_AxisAction, dest="axes", metavar="KEY=VALUES",
                   help="keys that change together (same syntax, equal lengths); all "
                        "--zip keys form one axis")
    p.add_argument("--out", required=True,
                   help="output folder; re-running the same sweep on it resumes")
    p.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE",
                   help="a fixed override for every point (TOML syntax); repeatable")
    p.add_argument("--engine", default="auto", choices=("auto", "batch", "process", "dask"),
                   help="auto (default): batch where every grid key is a per-copy "
                        "parameter of run_batch and the method is timestep, else process")
    p.add_argument("--workers", type=int, metavar="N",
                   help="worker processes (process, batch) or LocalCluster workers (dask); "
                        "default: the cores available")
    p.add_argument("--chunk", type=int, metavar="N",
                   help="batch: points per run_batch call at most (default: by memory, at "
                        "most 64, and at most the points divided by the workers)")
    p.add_argument("--batch-threads", type=int, default=1, metavar="N",
                   help="batch with --workers 1: Pinocchio threads per run_batch (default 1)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="dask: a running scheduler, e.g. tcp://10.0.0.5:8786 (implies "
                        "--engine dask; default: a LocalCluster on 127.0.0.1)")
    p.add_argument("--dask-threads", action="store_true",
                   help="dask LocalCluster: thread workers instead of processes (implies "
                        "--engine dask)")
    p.add_argument("--max-points", type=int, metavar="N",
                   help="the most points the grid may have (default 10,000,000)")
    p.add_argument("--retry-failed", action="store_true",
                   help="when resuming, run again the points recorded as failed")
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar (there is none when stderr is not a terminal), no "
                        "summary line")
    p.set_defaults(func=_cmd_sweep, axes=[])


def _cmd_sweep(args) -> int:
    from .exceptions import SweepError
    from .out_dir import check_out
    from .progress import wanted
    from .scenario import Scenario
    from .sweeps import parse_axes, sweep
    from .sweeps.grid import MAX_POINTS
    from .sweeps.store import TABLES

    if args.workers is not None and args.workers < 1:
        raise SweepError(f"--workers must be >= 1, got {args.workers}")
    for name in ("chunk", "batch_threads"):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise SweepError(f"--{name.replace('_', '-')} must be >= 1, got {value}")
    engine = args.engine
    if args.scheduler and engine not in ("auto", "dask"):
        raise SweepError(f"--scheduler applies to --engine dask, not {engine}")
    if args.scheduler or args.dask_threads:
        engine = "dask"
    if args.max_points is not None and args.max_points < 1:
        raise SweepError(f"--max-points must be >= 1, got {args.max_points}")
    max_points = args.max_points or MAX_POINTS
    check_out(args.out, TABLES, [args.scenario])
    grid = parse_axes(args.axes, max_points)
    scenario = Scenario.from_toml(args.scenario)
    if args.set:
        scenario = scenario.with_values(parse_assignments(args.set))
    try:
        result = sweep(scenario, grid, out=args.out, engine=engine, workers=args.workers,
                       chunk=args.chunk, threads=args.batch_threads, scheduler=args.scheduler,
                       processes=not args.dask_threads,
                       progress=wanted(args.quiet), retry_failed=args.retry_failed,
                       max_points=max_points)
    except KeyboardInterrupt:
        saved = len(list((Path(args.out) / "points").glob("[0-9]*.json")))
        print(f"stickslip: sweep interrupted: {saved} points saved in {args.out}; run the same "
              "command again to resume", file=sys.stderr)
        return 130
    failed = len(result.failed)
    if not args.quiet:
        resumed = f", {result.skipped} already in {args.out}" if result.skipped else ""
        engine = f"engine {result.engine} ({result.note})" if result.engine else result.note
        print(f"sweep: {result.n_points} points ({result.n_points - failed} ok, {failed} "
              f"failed{resumed}); {engine}; {result.wall_time_s:.2f} s -> "
              f"{Path(args.out) / 'points.csv'}")
    if failed:
        first = result.failed[0]
        print(f"stickslip: {failed} of {result.n_points} points failed (first: point "
              f"{first['index']}: {one_line(first['message'])})", file=sys.stderr)
        return 1
    return 0


# ------------------------------------------------------------------ identify
def _add_identify(sub) -> None:
    p = sub.add_parser("identify", help="fit friction (and the rigid-body model) to a joint "
                                        "log; judge on a hold-out part; design a controller")
    p.add_argument("log", help="CSV (t, q_<joint>, v_<joint>, tau_<joint>) or NPZ log; "
                               "see docs/identification.md")
    p.add_argument("--out", required=True, help="output folder (report.json, figures, URDF)")
    p.add_argument("--robot", metavar="NAME|URDF",
                   help="the arm: its rigid-body torque is removed before fitting friction")
    p.add_argument("--inertia", choices=("urdf", "identify"), default="urdf",
                   help="rigid-body model from the URDF (default) or identified from the log")
    p.add_argument("--models", nargs="+", metavar="MODEL",
                   help="friction models to fit (default: every static model)")
    p.add_argument("--holdout", type=float, default=0.3,
                   help="fraction at the end of the log never fitted (default 0.3)")
    p.add_argument("--window", type=float, default=0.05,
                   help="Savitzky-Golay window [s] applied to every signal (default 0.05)")
    p.add_argument("--design", choices=("regulator", "tracking"),
                   help="write scenario.toml running this controller on the identified arm")
    p.add_argument("--q-max", type=float, default=1e-2,
                   help="--design regulator: requested final-error bound [rad]")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--quiet", action="store_true",
                   help="no progress line (there is none when stderr is not a terminal); "
                        "the results are still printed")
    p.set_defaults(func=_cmd_identify)


def _cmd_identify(args) -> int:
    from pathlib import Path

    from .exceptions import ParameterError
    from .identification.design import design_scenario
    from .identification.friction_fit import STATIC_MODELS
    from .identification.identified_urdf import write_identified_urdf
    from .identification.pipeline import identify
    from .identification.report import add_design, write_report
    from .progress import wanted

    if args.design and not args.robot:
        raise ParameterError("--design needs --robot: the scenario simulates the arm")
    result = identify(args.log, args.robot, inertia=args.inertia, holdout=args.holdout,
                      models=tuple(args.models or STATIC_MODELS), window=args.window,
                      progress=wanted(args.quiet))
    out = Path(args.out)
    report = write_report(result, out, figures=not args.no_figures)
    print(f"identify: {len(result.joint_names)} joints; hold-out winner {result.winner}")
    for key, value in result.torque_rms.items():
        rms = value if isinstance(value, float) else value.get("overall", value.get("best"))
        print(f"  hold-out RMS {key}: {rms:.4g} N·m")
    if result.robot is not None:
        rigid = result.rigid
        urdf = write_identified_urdf(result.robot, None if rigid is None else rigid.pi,
                                     out / ("identified.urdf" if rigid else "arm.urdf"))
        print(f"  URDF -> {urdf}")
        if "whole_arm" in report:
            w = report["whole_arm"]
            print(f"  whole arm: {w['holdout_rms']:.4g} N·m = {w['ratio_to_baseline']:.3g} x "
                  f"URDF baseline; bodies consistent: {report['rigid_body']['all_consistent']}")
        if args.design:
            nominal = None
            if args.design == "tracking":  # the controller's model: the URDF's inertias
                nominal = write_identified_urdf(result.robot, None, out / "nominal.urdf")
            design = design_scenario(result, urdf, kind=args.design, q_max=args.q_max,
                                     nominal_urdf=nominal)
            (out / "scenario.toml").write_text(design.text)
            add_design(out, design.record)
            print(f"  scenario -> {out / 'scenario.toml'} ({design.summary}; stickslip run it)")
    print(f"  report -> {out / 'report.json'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
