"""A sweep's output folder: what was asked, each completed point, the tables.

Layout of ``OUT``:

- ``sweep.json``: the sweep's identity (the scenario's tables and the grid's axes with
  all their values, :meth:`~.grid.Grid.spec`: the points follow from them), written once
  when the sweep starts;
- ``points/NNNNNN.json``: one record per completed point (see :mod:`.point`), written
  atomically as soon as the point finishes; this is the journal a resumed sweep reads;
- ``points.csv``, ``points.json``: the table of every completed point (see
  :mod:`.table`), rewritten atomically every few seconds (less often as they grow),
  when the sweep ends and when it is interrupted.

Every file is written to a temporary file and renamed (:mod:`stickslip.results.io`), so a crash
or Ctrl-C leaves each one whole or absent. Re-running the same sweep on the same folder
skips the points that have a record; a different scenario or grid is refused.
"""

from __future__ import annotations

import json
import os
import time
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..exceptions import OutputError, StickslipWarning, SweepError
from ..out_dir import OutLock, clean_stale, temp_patterns
from ..results.io import to_jsonable, write_json, write_text
from .schema import record_problem
from .table import columns_of, csv_text, row_of

FORMAT = 2  # 1: the grid as a list of every point (still resumed)
TABLES = ("sweep.json", "points.csv", "points.json")  # the files of OUT besides points/
TABLE_INTERVAL = 5.0  # [s] between rewrites of points.csv / points.json during a sweep, at least
TABLE_SHARE = 0.05  # and at most this share of the sweep's time spent rewriting them


class SweepStore:
    """The output folder of one sweep (see the module docstring)."""

    def __init__(self, out: str | os.PathLike, grid: Any, identity: dict[str, Any]) -> None:
        """``grid``: the sweep's :class:`~.grid.Grid`; ``identity``: its scenario, keys,
        axes' descriptions and joint names (JSON-ready)."""
        self.out, self.grid = Path(out), grid
        self.identity = dict(to_jsonable(identity), grid=grid.spec(),  # JSON-ready already
                             n_points=len(grid))
        self.records: dict[int, dict[str, Any]] = {}  # without summaries (point_object)
        self._last_tables = 0.0
        self._interval = TABLE_INTERVAL  # grows with the cost of a rewrite

    @property
    def points_dir(self) -> Path:
        return self.out / "points"

    @contextmanager
    def owned(self) -> Iterator[SweepStore]:
        """Hold the folder's lock (:class:`~stickslip.out_dir.OutLock`) and clean the
        temporary files a killed sweep left, for the time of the block."""
        lock = OutLock(self.out, temp_patterns(TABLES)).acquire()
        try:
            if self.points_dir.is_dir():
                clean_stale(self.points_dir, temp_patterns(["[0-9]*.json"]))
            yield self
        finally:
            lock.release()

    def open(self, retry_failed: bool = False) -> dict[int, dict[str, Any]]:
        """Create the folder or check it belongs to this sweep; return the records kept.

        Raises:
            SweepError: the folder holds another sweep (its scenario or grid differ).
            OutputError: it cannot be written.
        """
        manifest = self.out / "sweep.json"
        try:
            if manifest.exists():
                self._check(json.loads(manifest.read_text(encoding="utf-8")))
            elif self.points_dir.exists() and any(self.points_dir.glob("*.json")):
                raise SweepError(f"{self.out}: has point records but no sweep.json; it is not "
                                 "a sweep folder this command can resume (use another --out)")
            else:
                # compact: one line per grid of any size, by json's C encoder
                write_text(manifest, json.dumps(dict(self.identity, format=FORMAT)) + "\n")
            self.points_dir.mkdir(parents=True, exist_ok=True)
        except json.JSONDecodeError as exc:
            raise SweepError(f"{manifest}: not valid JSON ({exc}); use another --out") \
                from None
        except OSError as exc:
            raise OutputError(f"cannot write the sweep folder {self.out}: "
                              f"{exc.strerror or exc}") from None
        self._read_records(retry_failed)
        return self.records  # the same table: the sweep adds to it (no second copy)

    def _read_records(self, retry_failed: bool) -> None:
        """Keep the records that pass :func:`.schema.record_problem`; warn, naming the
        others (their points run again)."""
        n_points = len(self.grid)
        bad: list[str] = []
        for path in sorted(self.points_dir.glob("[0-9]*.json")):
            if not path.stem.isdigit() or not 0 <= int(path.stem) < n_points:
                bad.append(f"{path}: not a point of this grid ({n_points} points)")
                continue
            index = int(path.stem)
            try:
                record = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                bad.append(f"{path}: unreadable ({' '.join(str(exc).split())})")
                continue
            problem = record_problem(record, index, self.grid.point(index))
            if problem is not None:
                bad.append(f"{path}: {problem}")
                continue
            if retry_failed and record["status"] != "ok":
                continue
            self.records[index] = point_object(record)
        if bad:
            more = f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""
            warnings.warn(f"sweep resume: {bad[0]}{more}; those points run again",
                          StickslipWarning, stacklevel=3)

    def _check(self, old: dict[str, Any]) -> None:
        where = f"{self.out} holds another sweep"
        hint = "use another --out, or delete the folder to start again"
        if not isinstance(old, dict) or old.get("format") not in (1, FORMAT):
            old = old if isinstance(old, dict) else {}
            raise SweepError(f"{where} (format {old.get('format')!r}); {hint}")
        if old.get("scenario") != self.identity["scenario"]:
            raise SweepError(f"{where}: its scenario differs from this one (the scenario file "
                             f"or a --set value changed); {hint}")
        same = (old.get("grid") == self.identity["grid"] if old["format"] == FORMAT
                else old.get("points") == list(self.grid.points()))  # format 1
        if not same:
            axes = old.get("axes")
            axes = "; ".join(map(str, axes)) if isinstance(axes, list) else "?"
            n = old.get("n_points", len(old.get("points") or []))
            raise SweepError(f"{where}: its grid differs ({n} points: {axes}; now "
                             f"{len(self.grid)} points: {'; '.join(self.identity['axes'])}); "
                             f"{hint}")

    def add(self, record: dict[str, Any]) -> None:
        """Save one point's record now; refresh the tables if they are a while old."""
        index = int(record["index"])
        try:
            write_json(self.points_dir / f"{index:06d}.json", record)
        except OSError as exc:
            raise OutputError(f"cannot write to {self.points_dir}: {exc.strerror or exc}") \
                from None
        self.records[index] = point_object(record)
        if time.monotonic() - self._last_tables > self._interval:
            self.write_tables()

    def write_tables(self, extra: dict[str, Any] | None = None) -> tuple[list, list]:
        """Write ``points.csv`` and ``points.json`` from every record; return (rows, columns).

        A rewrite costs time in proportion to the records; the next one during the sweep
        waits long enough that rewriting takes at most :data:`TABLE_SHARE` of the time.
        """
        started = time.monotonic()
        rows, columns = table_of(self.records, self.identity["keys"])
        doc = {
            "scenario_file": self.identity.get("scenario_file"),
            "axes": self.identity["axes"], "keys": self.identity["keys"],
            "n_points": len(self.grid), "completed": len(rows),
            "failed": sum(row["status"] != "ok" for row in rows),
            "joint_names": self.identity.get("joint_names"),
            "columns": columns,
            **(extra or {}),
            "points": [self.records[i] for i in sorted(self.records)],
        }
        try:
            write_text(self.out / "points.csv", csv_text(rows, columns))
            write_json(self.out / "points.json", doc)
        except OSError as exc:
            raise OutputError(f"cannot write to {self.out}: {exc.strerror or exc}") from None
        self._last_tables = time.monotonic()
        self._interval = max(TABLE_INTERVAL, (self._last_tables - started) / TABLE_SHARE)
        return rows, columns


def table_of(records: dict[int, dict[str, Any]], keys: list[str]) -> tuple[list, list]:
    """Rows in grid order and their columns."""
    rows = [row_of(records[i]) for i in sorted(records)]
    return rows, columns_of(rows, keys)


def point_object(record: dict[str, Any]) -> dict[str, Any]:
    """A point in ``points.json`` and in memory: the record without its (long) summary
    (which stays in the point's own file)."""
    return {k: v for k, v in record.items() if k not in ("summary", "traceback")}
