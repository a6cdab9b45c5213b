"""A sweep's output folder: what was asked, each completed point, the tables.

Layout of ``OUT``:

- ``sweep.json``: the sweep's identity (the scenario's tables and the grid's axes with
  all their values, :meth:`~.grid.Grid.spec`: the points follow from them), written once
  when the sweep starts;
- ``points/NNNNNN.json``: one record per completed point (see :mod:`.point`), written
  atomically as soon as the point finishes; this is the journal a resumed sweep reads;
- ``points.csv``, ``points.json``: the table of every completed point (see
  :mod:`.table`), rewritten atomically every few seconds (less often as they grow),
  when the sweep ends and when it is interrupted, by streaming the records from
  ``points/``: the memory a sweep holds does not grow with its completed points (a few
  bytes a grid point: which are done, which failed, their columns).

Every file is written to a temporary file and renamed (:mod:`stickslip.results.io`), so a crash
or Ctrl-C leaves each one whole or absent. Re-running the same sweep on the same folder
skips the points that have a record; a different scenario or grid is refused.
"""

from __future__ import annotations

import csv
import json
import os
import time
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import OutputError, StickslipWarning, SweepError
from ..out_dir import OutLock, clean_stale, temp_patterns
from ..results.io import atomic_path, to_jsonable, write_json, write_text
from .schema import record_problem
from .table import StoredRows, cells, columns_of, point_object, row_of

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
        n = len(grid)  # what is kept of each record in memory: ~6 bytes a grid point
        self.done = np.zeros(n, dtype=bool)  # the points with a (valid) record in points/
        self.failed = np.zeros(n, dtype=bool)  # ... whose status is not "ok"
        self.shape = np.full(n, -1, dtype=np.int32)  # ... their row's columns, in _shapes
        self._shapes: dict[tuple[str, ...], int] = {}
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

    def open(self, retry_failed: bool = False) -> np.ndarray:
        """Create the folder or check it belongs to this sweep; return :attr:`done`, the
        mask of the points whose records are kept (the sweep marks the others done).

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
        return self.done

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
            self._note(index, record)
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
        self._note(index, record)
        if time.monotonic() - self._last_tables > self._interval:
            self.write_tables()

    def _note(self, index: int, record: dict[str, Any]) -> None:
        """Mark ``index`` done, keeping its status and its row's columns (not the row)."""
        names = tuple(row_of(record))
        self.done[index], self.failed[index] = True, record["status"] != "ok"
        self.shape[index] = self._shapes.setdefault(names, len(self._shapes))

    def point(self, index: int) -> dict[str, Any]:
        """The point object (:func:`.table.point_object`) of a done point, from its file."""
        path = self.points_dir / f"{index:06d}.json"
        try:
            return point_object(json.loads(path.read_text(encoding="utf-8")))
        except (OSError, ValueError) as exc:
            raise OutputError(f"cannot read the point record {path} "
                              f"({' '.join(str(exc).split())})") from None

    def columns(self) -> list[str]:
        """Every column of the table, as :func:`.table.columns_of` orders them (the
        columns of the rows in grid order, first seen first)."""
        ids = self.shape[self.done]
        kinds, first = np.unique(ids, return_index=True)
        shapes = list(self._shapes)
        return columns_of((shapes[k] for k in kinds[np.argsort(first)]), self.identity["keys"])

    def rows(self) -> StoredRows:
        """The table's rows, read from the records on demand (grid order)."""
        indices = np.flatnonzero(self.done)
        return StoredRows(indices, self.failed[indices],
                          lambda index: row_of(self.point(index)))

    def write_tables(self, extra: dict[str, Any] | None = None) -> list[str]:
        """Write ``points.csv`` and ``points.json`` from the records in ``points/``, one
        record at a time; return the columns.

        A rewrite costs time in proportion to the records; the next one during the sweep
        waits long enough that rewriting takes at most :data:`TABLE_SHARE` of the time.
        """
        started = time.monotonic()
        columns = self.columns()
        head = {
            "scenario_file": self.identity.get("scenario_file"),
            "axes": self.identity["axes"], "keys": self.identity["keys"],
            "n_points": len(self.grid), "completed": int(self.done.sum()),
            "failed": int(self.failed.sum()),
            "joint_names": self.identity.get("joint_names"),
            "columns": columns,
            **to_jsonable(extra or {}),
        }
        try:
            with atomic_path(self.out / "points.csv") as csv_tmp, \
                    atomic_path(self.out / "points.json") as json_tmp, \
                    open(csv_tmp, "w", encoding="utf-8", newline="") as csv_fh, \
                    open(json_tmp, "w", encoding="utf-8") as json_fh:
                writer = csv.writer(csv_fh, lineterminator="\n")
                writer.writerow(columns)
                json_fh.write(json.dumps(head, indent=2)[:-2] + ',\n  "points": [')
                for k, index in enumerate(np.flatnonzero(self.done)):
                    point = self.point(int(index))
                    writer.writerow(cells(row_of(point), columns))
                    json_fh.write(("\n    " if k == 0 else ",\n    ") + json.dumps(point))
                json_fh.write("\n  ]\n}\n")
        except OSError as exc:
            raise OutputError(f"cannot write to {self.out}: {exc.strerror or exc}") from None
        self._last_tables = time.monotonic()
        self._interval = max(TABLE_INTERVAL, (self._last_tables - started) / TABLE_SHARE)
        return columns
