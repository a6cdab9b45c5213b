"""The ``stickslip`` command: a thin dispatcher over library functions.

Exit codes: 0 success, 1 the simulation ran but failed (diverged), 2 bad input
(one line on stderr naming the culprit; ``--debug`` shows the traceback).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from . import __version__
from .exceptions import StickslipError


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except StickslipError as exc:
        if args.debug:
            raise
        print(f"stickslip: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("stickslip: interrupted", file=sys.stderr)
        return 130


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="stickslip", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"stickslip {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(title="commands", metavar="COMMAND")
    _add_run(sub)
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
    p.set_defaults(func=_cmd_run)


def _cmd_run(args) -> int:
    from .runner import run_to_dir
    from .scenario import Scenario

    scenario = Scenario.from_toml(args.scenario)
    if args.set:
        scenario = scenario.with_values(parse_assignments(args.set))
    traj, summary = run_to_dir(scenario, args.out)
    if not traj.success:
        print(f"stickslip: run failed: {traj.message} (partial trajectory kept in {args.out})",
              file=sys.stderr)
        return 1
    if not args.quiet:
        err = summary["max_abs_final_error"]
        print(f"{summary['method']}: {len(traj)} samples, t = {traj.t[-1]:g} s, "
              f"max |final error| = {err:.3g}, stuck at end = {summary['stuck_at_end']}, "
              f"wall {summary['wall_time_s']:.2f} s -> {args.out}")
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
