"""Reading back a run folder written by :func:`stickslip.runner.run_to_dir`.

The robot is rebuilt from the absolute URDF path and package folders recorded in
``summary.json`` (the copy ``scenario.toml`` keeps relative paths relative to the
original file, which may be elsewhere); a robot given by name is looked up again if
that file has gone.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from typing import TYPE_CHECKING

from .exceptions import RunNotFoundError, StickslipError, URDFNotFoundError
from .results import Trajectory
from .results.io import tomllib

if TYPE_CHECKING:  # pragma: no cover
    from .robot import Robot


@dataclass
class RunRecord:
    """A finished run read back from its folder.

    Attributes:
        path: the folder.
        robot: the robot that ran (kinematics and visuals; gravity is not restored).
        trajectory: its trajectory.
        summary: ``summary.json``.
        title: the scenario's ``title``, else the folder's name.
    """

    path: Path
    robot: Robot
    trajectory: Trajectory
    summary: dict[str, Any]
    title: str


def read_run(directory: str | os.PathLike) -> RunRecord:
    """Read ``DIR/summary.json``, ``DIR/trajectory.npz`` and ``DIR/scenario.toml``.

    Raises:
        RunNotFoundError: the folder or one of its files is missing or unreadable.
    """
    path = Path(directory)
    summary, traj = read_results(path)
    scenario = _scenario_tables(path / "scenario.toml")
    robot = _robot(summary, scenario, path)
    if robot.nv != traj.nv:
        raise RunNotFoundError(f"{path}: the trajectory has nv = {traj.nv} but the robot "
                               f"{robot.name} ({robot.source.urdf if robot.source else '?'}) "
                               f"has nv = {robot.nv}")
    return RunRecord(path, robot, traj, summary, run_title(path, scenario))


def read_results(directory: str | os.PathLike,
                 trajectory: str = "trajectory.npz") -> tuple[dict[str, Any], Trajectory]:
    """``DIR/summary.json`` and ``DIR/<trajectory>`` (no robot is loaded).

    Raises:
        RunNotFoundError: the folder or one of its files is missing or unreadable.
    """
    path = Path(directory)
    summary, traj_file = read_summary(path), path / trajectory
    if not traj_file.is_file():
        raise RunNotFoundError(f"{path}: no {trajectory}")
    try:
        traj = Trajectory.load(traj_file)
    except (OSError, ValueError, KeyError) as exc:
        raise RunNotFoundError(f"{traj_file}: cannot read: {exc}") from None
    return summary, traj


def read_summary(directory: str | os.PathLike) -> dict[str, Any]:
    """``DIR/summary.json`` of a finished run (or of a paper case's folder).

    Raises:
        RunNotFoundError: the folder or its summary is missing or unreadable.
    """
    path = Path(directory)
    file = path / "summary.json"
    if not path.is_dir():
        raise RunNotFoundError(f"run folder not found: {path}")
    if not file.is_file():
        raise RunNotFoundError(f"{path}: no summary.json, so not a finished run folder "
                               "(written by `stickslip run SCENARIO --out DIR`)")
    try:
        return json.loads(file.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise RunNotFoundError(f"{file}: cannot read: {exc}") from None


def run_title(path: Path, scenario: dict[str, Any] | None = None) -> str:
    """The run's scenario ``title`` (from ``scenario.toml``), else the folder's name."""
    tables = _scenario_tables(path / "scenario.toml") if scenario is None else scenario
    title = tables.get("title")
    return title if isinstance(title, str) else path.name


def _scenario_tables(file: Path) -> dict[str, Any]:
    try:
        return tomllib.loads(file.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError):
        return {}


def _robot(summary: dict, scenario: dict, path: Path) -> Robot:
    from .robot import Robot
    from .robot.catalog import RobotSource

    info = summary.get("robot") or {}
    urdf = info.get("urdf")
    if urdf and Path(urdf).is_file():
        source = RobotSource(info.get("name") or Path(urdf).stem, Path(urdf),
                             tuple(Path(p) for p in info.get("package_dirs", [])), "path")
        return Robot.from_urdf(urdf, name=source.name, source=source)
    name = (scenario.get("robot") or {}).get("name")
    if isinstance(name, str):
        try:
            return Robot.load(name)
        except StickslipError:
            pass
    raise URDFNotFoundError(f"{path}: the run's URDF {urdf!r} (summary.json robot.urdf) no "
                            "longer exists and the scenario names no robot to load instead")
