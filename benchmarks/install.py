"""What an install costs: a fresh venv per extra, its install time and its size on disk.

    python benchmarks/install.py [--extras core,fast,plot,...] [--quick-start] [--json FILE]

Each extra is installed alone (``pip install ".[EXTRA]"``, ``core`` = ``pip install .``)
into a new ``python -m venv`` in a temporary folder, from this checkout; the size is the
whole venv (``du``), pip and setuptools included, so an extra's own weight is its size
minus the core's. ``--quick-start`` also times the README's first command: a fresh
venv, ``pip install ".[plot]"`` and ``stickslip paper case1``. Package downloads come
from pip's cache or index as configured, so the times depend on the network.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXTRAS = ("core", "fast", "robots", "plot", "meshcat", "bench", "sweep", "dask", "test", "all")


def size_mb(path: Path) -> float:
    """Disk usage of ``path`` [MB] as ``du`` counts it (blocks, hard links once)."""
    out = subprocess.run(["du", "-sk", str(path)], capture_output=True, text=True, check=True)
    return int(out.stdout.split()[0]) / 1024


def install(venv: Path, spec: str) -> float:
    """Make ``venv`` and pip-install ``spec`` into it; the wall time [s]."""
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    subprocess.run([str(venv / "bin" / "pip"), "install", "-q", spec], check=True, cwd=ROOT)
    return time.perf_counter() - start


def measure_extra(extra: str, work: Path) -> dict[str, float]:
    venv = work / f"venv-{extra}"
    spec = "." if extra == "core" else f".[{extra}]"
    seconds = install(venv, spec)
    row = {"install_s": seconds, "size_mb": size_mb(venv)}
    shutil.rmtree(venv)
    return row


def quick_start(work: Path) -> dict[str, float]:
    """The README's first command, timed in parts: install [plot], then paper case1."""
    venv = work / "venv-quick-start"
    seconds = install(venv, ".[plot]")
    start = time.perf_counter()
    subprocess.run([str(venv / "bin" / "stickslip"), "paper", "case1", "--out",
                    str(work / "case1")], check=True, cwd=work)
    run = time.perf_counter() - start
    row = {"install_s": seconds, "paper_case1_s": run, "total_s": seconds + run,
           "size_mb": size_mb(venv)}
    shutil.rmtree(venv)
    return row


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--extras", default=",".join(EXTRAS))
    parser.add_argument("--quick-start", action="store_true")
    parser.add_argument("--json", metavar="FILE")
    args = parser.parse_args()
    results: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory(prefix="stickslip-install-") as tmp:
        for extra in filter(None, args.extras.split(",")):
            results[extra] = measure_extra(extra, Path(tmp))
            print(f"{extra:12s} install {results[extra]['install_s']:6.1f} s, "
                  f"venv {results[extra]['size_mb']:6.0f} MB", flush=True)
        if args.quick_start:
            results["quick_start"] = row = quick_start(Path(tmp))
            print(f"quick start: install {row['install_s']:.1f} s + paper case1 "
                  f"{row['paper_case1_s']:.1f} s = {row['total_s']:.1f} s, venv "
                  f"{row['size_mb']:.0f} MB", flush=True)
    if "core" in results:
        core = results["core"]["size_mb"]
        for extra, row in results.items():
            if extra not in ("core", "quick_start"):
                row["adds_mb"] = row["size_mb"] - core
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
