"""How fast the ``stickslip`` command answers: ``--version``, ``--help`` and ``robots``.

    python benchmarks/startup.py [--repeats 7] [--json FILE]

Each command runs in a fresh interpreter (``python -m stickslip ...``, this checkout
first on the path), ``--repeats`` times, interleaved with the baseline
``python -c "import numpy, pinocchio"`` so that the machine's load hits both alike. The
median wall times are compared; the bar (issue 12) is ``--version`` at most 1.5 x the
baseline. Exits 1 if the bar is missed.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BAR = 1.5  # --version at most this many times the baseline
BASELINE = ("baseline: import numpy, pinocchio", ["-c", "import numpy, pinocchio"])
COMMANDS = (
    ("stickslip --version", ["-m", "stickslip", "--version"]),
    ("stickslip --help", ["-m", "stickslip", "--help"]),
    ("stickslip robots", ["-m", "stickslip", "robots"]),
)


def wall_time(args: list[str]) -> float:
    """Seconds for ``python ARGS`` to run to the end (it must succeed)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]))
    start = time.perf_counter()
    subprocess.run([sys.executable, *args], env=env, check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def measure(repeats: int) -> dict[str, list[float]]:
    """Every command and the baseline, ``repeats`` rounds, one of each per round."""
    times: dict[str, list[float]] = {name: [] for name, _ in (BASELINE, *COMMANDS)}
    for name, args in (BASELINE, *COMMANDS):  # warm the file cache once, untimed
        wall_time(args)
    for _ in range(repeats):
        for name, args in (BASELINE, *COMMANDS):
            times[name].append(wall_time(args))
    return times


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--json", metavar="FILE", help="also write the times as JSON")
    args = parser.parse_args()
    times = measure(args.repeats)
    base = statistics.median(times[BASELINE[0]])
    rows = {name: statistics.median(ts) for name, ts in times.items()}
    for name, median in rows.items():
        print(f"{name:36s} median {median:6.3f} s  ({median / base:4.2f} x baseline; "
              f"min {min(times[name]):.3f} s, {len(times[name])} runs)")
    ratio = rows["stickslip --version"] / base
    ok = ratio <= BAR
    print(f"bar: stickslip --version <= {BAR} x baseline: {ratio:.2f} x -> "
          f"{'PASS' if ok else 'FAIL'}")
    if args.json:
        Path(args.json).write_text(json.dumps({"times_s": times, "median_s": rows,
                                               "ratio": ratio, "bar": BAR, "pass": ok},
                                              indent=2), encoding="utf-8")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
