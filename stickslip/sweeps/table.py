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
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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


@dataclass
class SweepResult:
    """The table of a sweep: one row (a flat ``dict``) per completed point, in grid order.

    Attributes:
        rows: the rows; columns as in the module docstring.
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

    rows: list[dict[str, Any]]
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
        writer.writerow([_cell(row.get(name)) for name in columns])
    return buf.getvalue()


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    return value
