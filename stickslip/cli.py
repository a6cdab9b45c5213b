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
    _add_paper(sub)
    _add_view(sub)
    _add_robots(sub)
    _add_bench(sub)
    _add_sweep(sub)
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


# --------------------------------------------------------------------- paper
def _add_paper(sub) -> None:
    p = sub.add_parser("paper", help="reproduce a case of Cai & Song (1994), Section 5")
    p.add_argument("case", choices=["case1", "case2"], help="Section 5.1 or 5.2")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--workers", type=int, default=None,
                   help="processes for the runs (default: one per core, at most 4)")
    p.set_defaults(func=_cmd_paper)


def _cmd_paper(args) -> int:
    from .paper import CASES

    summary = CASES[args.case](args.out, figures=not args.no_figures, workers=args.workers)
    failed = [name for name, run in summary["runs"].items() if not run["success"]]
    for line in summary_lines(summary):
        print(line)
    if failed:
        print(f"stickslip: runs failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


def summary_lines(summary: dict) -> list[str]:
    lines = [f"{summary['case']}: {len(summary['runs'])} runs in {summary['wall_time_s']:.1f} s"]
    for name, run in summary["runs"].items():
        err = ", ".join(f"{e:.3g}" for e in run["final_error"])
        rate = ", ".join(f"{r:.3g}" for r in run["max_torque_rate"])
        lines.append(f"  {name:30s} {run['method']:8s} final error [{err}] rad, "
                     f"max torque rate [{rate}] N·m/s")
    for key, value in summary.get("checks", {}).items():
        lines.append(f"  check {key}: {value}")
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
    from .robot.catalog import erd_robots, robots_dir, shipped_robots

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
    p.add_argument("--retry-failed", action="store_true",
                   help="when resuming, run again the points recorded as failed")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary line")
    p.set_defaults(func=_cmd_sweep, axes=[])


def _cmd_sweep(args) -> int:
    from pathlib import Path

    from .exceptions import SweepError
    from .scenario import Scenario
    from .sweeps import parse_axes, sweep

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
    grid = parse_axes(args.axes)
    scenario = Scenario.from_toml(args.scenario)
    if args.set:
        scenario = scenario.with_values(parse_assignments(args.set))
    try:
        result = sweep(scenario, grid, out=args.out, engine=engine, workers=args.workers,
                       chunk=args.chunk, threads=args.batch_threads, scheduler=args.scheduler,
                       processes=not args.dask_threads,
                       progress=not args.quiet, retry_failed=args.retry_failed)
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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
