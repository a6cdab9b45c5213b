"""The sweep's table: one row per point, its values, status and flattened metrics.

Column names:

- ``index``: the point's position in grid order (0-based);
- one column per grid key, named by the key (``controller.alpha``); list values are
  written as JSON text in the CSV;
- ``status`` (``ok`` or ``failed``), ``message`` (why it failed, else empty),
  ``failed_at`` [s] (the divergence time, or the last sample of a run that stopped; empty
  for ``ok``), ``wall_time_s`` (the point's share of the engine's wall time), ``engine``,
  ``warnings`` (the numerical guards' messages, ``; ``-separated);
- the metrics of :func:`~stickslip.results.summary.summarize` listed in :data:`METRIC_KEYS`,
  flattened: a per-joint list ``rms_error`` becomes ``rms_error[0]``, ``rms_error[1]``,
  ... (joint ``i`` in the robot's joint order, ``joint_names`` in ``points.json``); a
  table becomes ``table.key`` (``event_counts.stick[0]``, ``regulator.q_max[1]``,
  ``sliding.rms[0]``). ``None`` (a joint that never settled) is an empty CSV cell and
  ``null`` in JSON.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..results.io import to_jsonable

# Keys of summary.json that are columns, in this order (the engine-specific counters such
# as steps, friction_solves or loop stay in the per-point summary file only).
METRIC_KEYS = (
    "max_abs_final_error", "final_error", "rms_error", "settling_time", "stick_time",
    "stuck_at_end", "max_torque_rate", "torque_total_variation", "chattering_count",
    "control_effort", "event_counts", "regulator", "sliding", "final_q", "final_v", "duration",
)
POINT_COLUMNS = ("status", "message", "failed_at", "wall_time_s", "engine", "warnings")


def metrics_of(summary: Mapping[str, Any]) -> dict[str, Any]:
    """The :data:`METRIC_KEYS` of a summary, flattened to ``{column: scalar}``."""
    out: dict[str, Any] = {}
    for key in METRIC_KEYS:
        if key in summary:
            _flatten(key, to_jsonable(summary[key]), out)
    return out


def _flatten(name: str, value: Any, out: dict[str, Any]) -> None:
    if isinstance(value, Mapping):
        for key, item in value.items():
            _flatten(f"{name}.{key}", item, out)
    elif isinstance(value, list):
        for i, item in enumerate(value):
            _flatten(f"{name}[{i}]", item, out)
    else:
        out[name] = value


def row_of(record: Mapping[str, Any]) -> dict[str, Any]:
    """One flat table row from a point record (see :mod:`.store`)."""
    row: dict[str, Any] = {"index": record["index"]}
    row.update(record["values"])
    row.update({k: record.get(k) for k in POINT_COLUMNS})
    row["warnings"] = "; ".join(record.get("warnings") or ())
    row.update(record.get("metrics") or {})
    return row


def point_object(record: Mapping[str, Any]) -> dict[str, Any]:
    """A point in ``points.json`` and in memory: the record without its (long) summary
    (which stays in the point's own file)."""
    return {k: v for k, v in record.items() if k not in ("summary", "traceback")}


class StoredRows(Sequence):
    """The rows of a sweep that wrote a folder, read from its records when asked for:
    a finished sweep of any size holds only their grid indices and failed flags.

    Args:
        indices: grid indices of the rows, increasing, shape (n_rows,).
        failed: whether each row's point failed, shape (n_rows,).
        read: the row of a grid index (reads its record).
    """

    def __init__(self, indices: np.ndarray, failed: np.ndarray,
                 read: Callable[[int], dict[str, Any]]) -> None:
        self.indices, self._failed, self._read = indices, failed, read

    def __len__(self) -> int:
        return len(self.indices)

    def __getitem__(self, k):  # type: ignore[override]
        if isinstance(k, slice):
            return [self._read(int(i)) for i in self.indices[k]]
        return self._read(int(self.indices[k]))  # IndexError past the end, as a list

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return (self._read(int(i)) for i in self.indices)

    def failed(self) -> list[dict[str, Any]]:
        """The rows of the points that failed (only their records are read)."""
        return [self._read(int(i)) for i in self.indices[self._failed]]


@dataclass
class SweepResult:
    """The table of a sweep: one row (a flat ``dict``) per completed point, in grid order.

    Attributes:
        rows: the rows; columns as in the module docstring. A sweep with ``out`` gives
            a :class:`StoredRows` (a sequence that reads each row from its record when
            it is asked for, so that the result of a sweep of any size is small).
        columns: every column name, in table order.
        keys: the grid's keys (the value columns).
        n_points: points in the grid (``len(rows)`` once the sweep is complete).
        engine: the engines that ran points in this call (``batch``, ``process``,
            ``dask``; comma-separated if a batch chunk fell back to ``process``; ``""``
            if every point was already in ``out``). Each row's ``engine`` says its own.
        note: how it ran and why (e.g. why the batch path did not apply).
        out: the output folder, if the sweep wrote one.
        joint_names: the robot's joints, the meaning of ``[i]`` in column names.
        wall_time_s: wall time of this call [s].
        skipped: points found in ``out`` and not run again.
    """

    rows: Sequence[dict[str, Any]]
    columns: list[str]
    keys: tuple[str, ...]
    n_points: int
    engine: str = ""
    note: str = ""
    out: Path | None = None
    joint_names: tuple[str, ...] = ()
    wall_time_s: float = 0.0
    skipped: int = 0

    def __len__(self) -> int:
        return len(self.rows)

    def __iter__(self):
        return iter(self.rows)

    @property
    def failed(self) -> list[dict[str, Any]]:
        """The rows of the points that failed."""
        if isinstance(self.rows, StoredRows):
            return self.rows.failed()
        return [row for row in self.rows if row["status"] != "ok"]

    @property
    def complete(self) -> bool:
        return len(self.rows) == self.n_points

    def column(self, name: str) -> list[Any]:
        """One column as a list (``None`` where a row has no value)."""
        if name not in self.columns:
            from ..exceptions import UnknownNameError

            raise UnknownNameError("sweep column", name, self.columns)
        return [row.get(name) for row in self.rows]


def columns_of(rows: Iterable[Mapping[str, Any]], keys: Sequence[str]) -> list[str]:
    """``index``, the grid keys, the point columns, then every metric in first-seen order."""
    cols = ["index", *keys, *POINT_COLUMNS]
    seen = set(cols)
    for row in rows:
        for name in row:
            if name not in seen:
                seen.add(name)
                cols.append(name)
    return cols


def csv_text(rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> str:
    """The rows as CSV (header first); lists as JSON text, ``None`` as an empty cell."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow(cells(row, columns))
    return buf.getvalue()


def cells(row: Mapping[str, Any], columns: Sequence[str]) -> list[Any]:
    """One CSV row: the row's values in ``columns`` order (see :func:`csv_text`)."""
    return [_cell(row.get(name)) for name in columns]


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    return value
