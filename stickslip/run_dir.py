"""Reading back a run folder written by :func:`stickslip.runner.run_to_dir`.

A run folder may come from elsewhere (mailed, downloaded), so nothing in it is trusted:
every file is checked before use and a damaged one raises
:class:`~stickslip.exceptions.RunNotFoundError` naming it. The arrays of
``trajectory.npz`` are sized from their headers before any is loaded (a few MB of
compressed zeros could otherwise ask for gigabytes), and refused above ``max_bytes``.

The robot is rebuilt as the run had it: from the absolute file path recorded in
``summary.json`` (the copy ``scenario.toml`` keeps relative paths relative to the
original file, which may be elsewhere), parsed as MJCF if the scenario said ``[robot]
mjcf``, with the locked joints and the fixed base ``summary.json`` records, and checked
to have the run's joints. If that file has gone and the scenario named its robot by name
(``[robot] name``), the name is looked up again, as a name only: never as a path.

The package folders ``summary.json`` records are used only if they lie inside the run
folder, the robot's own folder or example-robot-data's, or are given again
(``package_dirs``, ``--package-dir``); any other is refused with a warning naming it,
so that a received folder cannot make the viewer read files from elsewhere.
"""

from __future__ import annotations

import json
import os
import warnings
import zipfile
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .exceptions import MeshWarning, RunNotFoundError, StickslipError, URDFNotFoundError, clip
from .results import Trajectory
from .results.io import tomllib
from .results.trajectory import ARRAYS


def _clip(text: str) -> str:
    return clip(text, 160)  # long values in this module's messages

if TYPE_CHECKING:  # pragma: no cover - the robot (Pinocchio) loads only when asked for
    from .robot import Robot

#: the largest trajectory.npz (its arrays once loaded) that read_run accepts [bytes]
MAX_TRAJECTORY_BYTES = 1 << 28  # 256 MiB; raise with read_run(..., max_bytes=...)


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


def read_run(directory: str | os.PathLike, *, package_dirs: Sequence[str | os.PathLike] = (),
             max_bytes: int = MAX_TRAJECTORY_BYTES) -> RunRecord:
    """Read ``DIR/summary.json``, ``DIR/trajectory.npz`` and ``DIR/scenario.toml``.

    Args:
        directory: the run folder.
        package_dirs: more package folders for the robot's meshes, searched first.
        max_bytes: the largest trajectory (all arrays, loaded) accepted [bytes].

    Raises:
        RunNotFoundError: the folder or one of its files is missing, unreadable or damaged.
        URDFNotFoundError: the robot's URDF has gone and no robot name can replace it.
    """
    path = Path(directory)
    summary, traj = read_results(path, max_bytes=max_bytes)
    scenario = _scenario_tables(path / "scenario.toml")
    robot = _robot(summary, scenario, path, path / "summary.json", package_dirs)
    if package_dirs:
        from .robot.catalog import with_package_dirs

        robot.source = with_package_dirs(robot.source, package_dirs)
    names = summary["robot"].get("joint_names") if isinstance(summary.get("robot"), dict) \
        else None
    where = f"the robot {robot.name} ({robot.source.urdf if robot.source else '?'})"
    if robot.nv != traj.nv:
        raise RunNotFoundError(f"{path}: the trajectory has nv = {traj.nv} but {where} has "
                               f"nv = {robot.nv}")
    if isinstance(names, list) and names and names != list(robot.joint_names):
        raise RunNotFoundError(f"{path}: the run's joints {_clip(str(names))} are not those "
                               f"of {where}: {_clip(str(list(robot.joint_names)))}")
    return RunRecord(path, robot, traj, summary, run_title(path, scenario))


def read_results(directory: str | os.PathLike, trajectory: str = "trajectory.npz", *,
                 max_bytes: int = MAX_TRAJECTORY_BYTES) -> tuple[dict[str, Any], Trajectory]:
    """``DIR/summary.json`` and ``DIR/<trajectory>``, checked (no robot is loaded).

    Raises:
        RunNotFoundError: the folder or one of its files is missing, unreadable or damaged.
    """
    path = Path(directory)
    summary, traj_file = read_summary(path), path / trajectory
    if not _exists(traj_file):
        raise RunNotFoundError(f"{path}: no {_clip(trajectory)}")
    return summary, load_trajectory(traj_file, max_bytes)


def read_summary(directory: str | os.PathLike) -> dict[str, Any]:
    """``DIR/summary.json`` of a finished run (or of a paper case's folder), a JSON object.

    Raises:
        RunNotFoundError: the folder or its summary is missing, unreadable or not an object.
    """
    path = Path(directory)
    file = path / "summary.json"
    if not _exists(path, dir=True):
        raise RunNotFoundError(f"run folder not found: {_clip(str(path))}")
    if not _exists(file):
        raise RunNotFoundError(f"{path}: no summary.json, so not a finished run folder "
                               "(written by `stickslip run SCENARIO --out DIR`)")
    try:
        summary = json.loads(file.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError) as exc:
        raise RunNotFoundError(f"{file}: cannot read: {_clip(str(exc))}") from None
    if not isinstance(summary, dict):
        raise RunNotFoundError(f"{file}: not a JSON object (got {type(summary).__name__})")
    return summary


def run_title(path: Path, scenario: dict[str, Any] | None = None) -> str:
    """The run's scenario ``title`` (from ``scenario.toml``), else the folder's name."""
    tables = _scenario_tables(path / "scenario.toml") if scenario is None else scenario
    title = tables.get("title")
    return title if isinstance(title, str) else path.name


def load_trajectory(file: Path, max_bytes: int = MAX_TRAJECTORY_BYTES) -> Trajectory:
    """``Trajectory.load(file)``, its size and shapes checked first.

    Raises:
        RunNotFoundError: not a trajectory file, too large, or its arrays disagree.
    """
    size = npz_bytes(file)
    if size > max_bytes:
        raise RunNotFoundError(f"{file}: its arrays would take {size / 2**20:.0f} MiB once "
                               f"loaded, more than the limit of {max_bytes / 2**20:.0f} MiB "
                               "(read_run(..., max_bytes=...) raises it)")
    try:
        traj = Trajectory.load(file)
    except (OSError, ValueError, KeyError, TypeError, AttributeError, EOFError,
            zipfile.BadZipFile, zlib.error, RecursionError) as exc:
        raise RunNotFoundError(f"{file}: cannot read: {type(exc).__name__}: "
                               f"{_clip(str(exc))}") from None
    _check_trajectory(traj, file)
    return traj


def npz_bytes(file: Path) -> int:
    """Bytes the arrays of the ``.npz`` ``file`` take once loaded, read from their headers.

    Raises:
        RunNotFoundError: not a zip of ``.npy`` arrays, or an array of objects.
    """
    total = 0
    try:
        with zipfile.ZipFile(file) as archive:
            for info in archive.infolist():
                with archive.open(info) as member:
                    shape, dtype = _npy_header(member)
                if dtype.hasobject:
                    raise RunNotFoundError(f"{file}: array {info.filename} holds Python objects")
                total += int(np.prod(shape, dtype=object)) * dtype.itemsize
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise RunNotFoundError(f"{file}: not a trajectory file: {type(exc).__name__}: "
                               f"{_clip(str(exc))}") from None
    return total


def _npy_header(member: Any) -> tuple[tuple[int, ...], np.dtype]:
    """(shape, dtype) from the header of a ``.npy`` stream (NumPy's own reader)."""
    version = np.lib.format.read_magic(member)
    if version == (1, 0):
        shape, _, dtype = np.lib.format.read_array_header_1_0(member)
    elif version == (2, 0):
        shape, _, dtype = np.lib.format.read_array_header_2_0(member)
    else:
        raise ValueError(f"unsupported .npy format version {version}")
    return shape, dtype


def _check_trajectory(traj: Trajectory, file: Path) -> None:
    """Shapes and times of a loaded trajectory, as :class:`Trajectory` documents them."""
    t = traj.t
    if t.ndim != 1 or not (np.issubdtype(t.dtype, np.floating)
                           or np.issubdtype(t.dtype, np.integer)):
        raise RunNotFoundError(f"{file}: 't' must be a 1-D array of times, got shape "
                               f"{t.shape} of {t.dtype}")
    if len(t) == 0:
        raise RunNotFoundError(f"{file}: the trajectory has no samples")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise RunNotFoundError(f"{file}: the times 't' must be finite and non-decreasing")
    for name in ARRAYS[1:]:
        a = getattr(traj, name)
        if a.ndim != 2 or a.shape[0] != len(t) or a.shape[1] < 1:
            raise RunNotFoundError(f"{file}: '{name}' must have shape (len(t), nv) = "
                                   f"({len(t)}, nv), got {a.shape}")
        if a.shape != traj.q.shape:
            raise RunNotFoundError(f"{file}: '{name}' has shape {a.shape}, 'q' {traj.q.shape}")
        if not (np.issubdtype(a.dtype, np.number) or a.dtype == bool):
            raise RunNotFoundError(f"{file}: '{name}' must be numbers, got {a.dtype}")


def _scenario_tables(file: Path) -> dict[str, Any]:
    """``scenario.toml``'s tables ({} if there is none).

    Raises:
        RunNotFoundError: it exists but is not UTF-8 TOML.
    """
    if not _exists(file):
        return {}
    try:
        data = tomllib.loads(file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError) as exc:
        raise RunNotFoundError(f"{file}: cannot read: {_clip(str(exc))}") from None
    return data


def _robot(summary: dict, scenario: dict, path: Path, summary_file: Path,
           given: Sequence[str | os.PathLike] = ()) -> Robot:
    """The run's robot (see the module docstring); ``given``: the caller's package folders."""
    from .robot import Robot
    from .robot.catalog import RobotSource, locate_name

    info = summary.get("robot") or {}
    if not isinstance(info, dict):
        raise RunNotFoundError(f"{summary_file}: 'robot' must be an object, got {info!r:.60}")
    urdf, dirs, name = info.get("urdf"), info.get("package_dirs") or [], info.get("name")
    if urdf is not None and not isinstance(urdf, str):
        raise RunNotFoundError(f"{summary_file}: robot.urdf must be a path, got {urdf!r:.60}")
    if not isinstance(dirs, list) or not all(isinstance(d, str) for d in dirs):
        raise RunNotFoundError(f"{summary_file}: robot.package_dirs must be a list of paths, "
                               f"got {dirs!r:.60}")
    if name is not None and not isinstance(name, str):
        raise RunNotFoundError(f"{summary_file}: robot.name must be a string, got {name!r:.60}")
    options = _build_options(info, summary_file)
    table = scenario.get("robot") if isinstance(scenario.get("robot"), dict) else {}
    if urdf and _exists(Path(urdf)):
        file = Path(urdf).resolve()
        trusted = _trusted_dirs(dirs, file, path, given, summary_file)
        if "mjcf" in table or _is_mjcf(file):  # the run parsed it as MJCF
            robot = Robot.from_mjcf(file, name=name or file.stem, **options)
            robot.source = replace(robot.source, package_dirs=trusted)
            return robot
        source = RobotSource(name or file.stem, file, trusted, "path")
        return Robot.from_urdf(file, name=source.name, source=source, **options)
    by_name = table.get("name")
    if isinstance(by_name, str):  # a name when the run was made: looked up as a name only
        try:
            source = locate_name(by_name)
        except StickslipError:
            pass
        else:
            return Robot.from_urdf(source.urdf, name=source.name, source=source, **options)
    raise URDFNotFoundError(f"{path}: the run's URDF {_clip(str(urdf))!r} (summary.json "
                            "robot.urdf) no longer exists and the scenario names no robot "
                            "to load instead")


def _build_options(info: dict, summary_file: Path) -> dict[str, Any]:
    """``fixed_base`` and ``lock`` as the run had them (``summary.json``'s robot)."""
    locked = info.get("locked_joints") or {}
    if not isinstance(locked, dict) or not all(
            isinstance(k, str) and isinstance(v, (int, float)) and not isinstance(v, bool)
            for k, v in locked.items()):
        raise RunNotFoundError(f"{summary_file}: robot.locked_joints must be a table of joint "
                               f"name -> position, got {locked!r:.60}")
    fixed = info.get("fixed_base")
    if fixed is not None and not isinstance(fixed, (str, bool)):
        raise RunNotFoundError(f"{summary_file}: robot.fixed_base must be a string or null, "
                               f"got {fixed!r:.60}")
    return {"lock": dict(locked) or None, "fixed_base": bool(fixed)}


def _trusted_dirs(dirs: Sequence[str], robot_file: Path, run: Path,
                  given: Sequence[str | os.PathLike], summary_file: Path) -> tuple[Path, ...]:
    """The recorded package folders ``view`` may read: given again by the caller, or
    inside the run folder, the robot's folder or example-robot-data's; a warning names
    the others. Folders that no longer exist are skipped."""
    from .robot.packages import inside, real

    again = {real(g) for g in given}
    roots = [real(run), real(robot_file).parent]
    kept, refused = [], []
    for d in dirs:
        folder = Path(d) if Path(d).is_absolute() else run / d
        if not _exists(folder, dir=True):
            continue
        folder = real(folder)
        if folder in again or any(inside(folder, r) for r in roots) or folder in _erd_dirs():
            kept.append(folder)
        else:
            refused.append(_clip(d))
    if refused:
        warnings.warn(f"{summary_file}: robot.package_dirs {', '.join(refused)} not used: "
                      f"outside the run folder, the robot's folder ({roots[1]}) and "
                      "example-robot-data, so a received run folder cannot make the viewer "
                      "read there; give a folder with --package-dir to use it",
                      MeshWarning, stacklevel=4)
    return tuple(kept)


def _erd_dirs() -> set[Path]:
    """example-robot-data's package folders, as its robots are given them (none if it is
    not installed)."""
    from .robot.catalog import erd_robots, locate_name
    from .robot.packages import real

    for name in erd_robots():
        try:
            source = locate_name(name)
        except StickslipError:
            continue
        if source.origin == "example-robot-data":
            return {real(d) for d in source.package_dirs}
    return set()


def _is_mjcf(path: Path) -> bool:
    """Whether ``path`` is an XML file whose root element is ``<mujoco>``."""
    import xml.etree.ElementTree as ET

    try:
        for _, element in ET.iterparse(path, events=("start",)):
            return element.tag == "mujoco"
    except (ET.ParseError, OSError):
        pass
    return False


def _exists(path: Path, dir: bool = False) -> bool:
    """``path.is_dir()`` or ``path.is_file()``, False for a name the system refuses."""
    try:
        return path.is_dir() if dir else path.is_file()
    except (OSError, ValueError):  # a name too long, a NUL byte
        return False
