"""``sweep``: run a scenario over a grid of values and tabulate each point's metrics."""

from __future__ import annotations

import json
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..exceptions import StickslipError, SweepError
from ..results.io import to_jsonable
from .engine import make_engine
from .grid import Axis, Grid
from .point import PointTask, ScenarioSpec
from ..progress import Progress
from .store import SweepStore, table_of
from .table import SweepResult


def sweep(scenario: Any, grid: Grid | Mapping[str, Sequence[Any]] | Sequence[Axis] | None = None,
          *, zip: Mapping[str, Sequence[Any]] | None = None,  # noqa: A002
          out: str | os.PathLike | None = None, engine: str = "auto",
          workers: int | None = None, chunk: int | None = None, threads: int = 1,
          scheduler: str | None = None, processes: bool = True, progress: bool = False,
          retry_failed: bool = False, bar: str = "auto") -> SweepResult:
    """Run ``scenario`` at every point of a grid; one row of metrics per point.

    Args:
        scenario: a :class:`~stickslip.scenario.Scenario` or the path of a scenario file.
        grid: ``{key: values}`` (the cartesian product of one axis per key, the last key
            varying fastest), a list of :class:`~.grid.Axis`, or a :class:`~.grid.Grid`;
            keys are dotted scenario keys (``"controller.alpha"``).
        zip: ``{key: values}`` that change together (equal lengths): one more axis.
        out: output folder (see :mod:`.store`); a folder this sweep already wrote is
            resumed, skipping its completed points. None: keep the results in memory.
        engine: ``"auto"`` (``batch`` where it applies, else ``process``), ``"batch"``,
            ``"process"`` or ``"dask"`` (see :mod:`.engine`).
        workers: worker processes (``process``, ``batch``) or LocalCluster workers
            (``dask``); default: the cores available.
        chunk: ``batch``: points per ``run_batch`` call at most (default: by memory,
            <= 64, and no more than the points divided by the workers).
        threads: ``batch`` with one worker: Pinocchio threads of ``run_batch``.
        scheduler: ``dask``: a scheduler address; default a LocalCluster.
        processes: ``dask`` LocalCluster: process workers (True) or threads (False).
        progress: show a progress bar on stderr (tqdm if installed).
        retry_failed: run again the points a resumed folder recorded as failed.
        bar: ``"auto"``, ``"tqdm"`` or ``"plain"``.

    Returns:
        A :class:`~.table.SweepResult` (rows in grid order). A point whose run fails
        (diverges, raises) is a row with ``status = "failed"``; the sweep goes on.

    Raises:
        SweepError: the grid is malformed, a point's values are invalid (checked for every
            point before any runs; the message names the point and the key), or ``out``
            holds another sweep.
        KeyboardInterrupt: after saving every completed point (and the tables).
    """
    from ..scenario import Scenario

    started = time.perf_counter()
    if not isinstance(scenario, Scenario):
        scenario = Scenario.from_toml(scenario)
    grid = Grid.build(grid, zip)
    points = [to_jsonable(p) for p in grid.points()]
    validate(scenario, points)
    spec = ScenarioSpec.of(scenario)
    identity = {
        "scenario": spec.data, "scenario_file": spec.source, "axes": grid.describe(),
        "keys": list(grid.keys), "points": points,
        "joint_names": list(scenario.robot.joint_names),
    }
    store = SweepStore(out, identity) if out is not None else None
    records = store.open(retry_failed) if store is not None else {}
    skipped = len(records)
    tasks = [PointTask(i, p, spec) for i, p in enumerate(points) if i not in records]
    runner = make_engine(engine, scenario, grid.keys, points, workers=workers, chunk=chunk,
                         threads=threads, scheduler=scheduler,
                         processes=processes) if tasks else None
    bar_ = Progress(len(points), done=skipped, enabled=progress and bool(tasks), bar=bar)
    used: dict[str, None] = {}

    def emit(record: dict[str, Any]) -> None:
        if store is not None:
            store.add(record)
        records[int(record["index"])] = record
        used[record["engine"]] = None
        bar_.update(failed=record.get("status") != "ok")

    note = runner.note if runner else f"nothing to run: all {len(points)} points were in {out}"
    try:
        if runner is not None:
            runner.run(tasks, emit)
            note = runner.note
    finally:
        bar_.close()
        if store is not None:
            store.write_tables({"engine": ",".join(used), "note": note})
    rows, columns = table_of(records, list(grid.keys))
    return SweepResult(rows, columns, grid.keys, len(points), engine=",".join(used),
                       note=note, out=Path(out) if out is not None else None,
                       joint_names=tuple(scenario.robot.joint_names),
                       wall_time_s=time.perf_counter() - started, skipped=skipped)


def validate(scenario: Any, points: Sequence[dict[str, Any]]) -> None:
    """Build every point's scenario; the first invalid one raises, naming it and the key."""
    for i, point in enumerate(points):
        try:
            scenario.with_values(point)
        except StickslipError as exc:
            text = ", ".join(f"{k}={json.dumps(v)}" for k, v in point.items())
            raise SweepError(f"grid point {i} ({text}): {' '.join(str(exc).split())}") \
                from None
