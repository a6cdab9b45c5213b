"""Run the stickslip benchmark (the same as ``stickslip bench``) and refresh docs/performance.md.

    python benchmarks/run.py [--quick] [--out benchmarks/results] [--docs docs/performance.md]
    python benchmarks/run.py --results benchmarks/results/results.json --docs docs/performance.md

Writes results.json, results.md and cost_vs_n.png into the output folder; with
``--docs``, replaces the block between the performance markers of that file with the
run's tables. ``--results`` renders an earlier run instead of measuring again.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from stickslip.bench import run_benchmarks, summary_line  # noqa: E402
from stickslip.bench.report import update_docs  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    parser.add_argument("--results", default=None, help="an earlier results.json to render")
    parser.add_argument("--docs", default=None,
                        help="the Markdown file to update between its performance markers "
                             "(docs/performance.md)")
    args = parser.parse_args()
    if args.results:
        results = json.loads(Path(args.results).read_text(encoding="utf-8"))
    else:
        results = run_benchmarks(args.out, quick=args.quick,
                                 progress=lambda line: print(f"bench: {line}", file=sys.stderr))
    print(summary_line(results))
    if args.docs:
        update_docs(Path(args.docs), results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
