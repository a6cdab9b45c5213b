"""Run the stickslip benchmark (the same as ``stickslip bench``) and refresh the README table.

    python benchmarks/run.py [--quick] [--out benchmarks/results] [--readme README.md]

Writes results.json, results.md and cost_vs_n.png into the output folder and, with
``--readme``, replaces the table between the README's performance markers with the
run's headline tables.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from stickslip.bench import run_benchmarks, summary_line  # noqa: E402
from stickslip.bench.report import readme_block  # noqa: E402

MARK = "<!-- PERFORMANCE-TABLE -->"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    parser.add_argument("--readme", default=None, help="README to update (between markers)")
    args = parser.parse_args()
    results = run_benchmarks(args.out, quick=args.quick,
                             progress=lambda line: print(f"bench: {line}", file=sys.stderr))
    print(summary_line(results))
    if args.readme:
        path = Path(args.readme)
        text = path.read_text(encoding="utf-8")
        start, end = text.find(MARK), text.find(MARK.replace("<!-- ", "<!-- END "))
        block = f"{MARK}\n{readme_block(results)}\n{MARK.replace('<!-- ', '<!-- END ')}"
        if start < 0:
            raise SystemExit(f"{path}: no {MARK} marker")
        rest = text[end + len(MARK) + 4:] if end >= 0 else text[start + len(MARK):]
        path.write_text(text[:start] + block + rest, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
