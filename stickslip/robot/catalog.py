"""Where robots come from: URDF paths, the project's ``robots/`` folder, example-robot-data.

A robot spec is resolved in this order: an existing file path; a file stem in the
``robots/`` folder shipped with the package (``cai_song_2link``); a robot name of
example-robot-data (``ur5``, ``panda``, ``talos_arm``, ...), whose URDF is located
through its loader classes without building the model twice.
"""

from __future__ import annotations

import importlib.resources
import os
from dataclasses import dataclass, field
from pathlib import Path

from ..exceptions import UnknownNameError, URDFNotFoundError


@dataclass(frozen=True)
class RobotSource:
    """A located URDF file.

    Attributes:
        name: short name (file stem or example-robot-data name).
        urdf: absolute path of the URDF file.
        package_dirs: folders that ``package://`` mesh paths resolve against.
        origin: ``"path"``, ``"robots"`` or ``"example-robot-data"``.
    """

    name: str
    urdf: Path
    package_dirs: tuple[Path, ...] = field(default=())
    origin: str = "path"


def robots_dir() -> Path:
    """The folder holding the URDFs that ship with stickslip."""
    try:
        path = Path(str(importlib.resources.files("stickslip.robots")))
        if path.is_dir():
            return path
    except ModuleNotFoundError:
        pass
    return Path(__file__).resolve().parent.parent / "robots"


def shipped_robots() -> list[str]:
    """File stems of the URDFs in ``robots/``."""
    return sorted(p.stem for p in robots_dir().glob("*.urdf"))


def erd_robots() -> list[str]:
    """Robot names of example-robot-data's loaders that have a URDF file (empty if it is
    not installed); robots described only in SDF (``cassie``) are left out."""
    try:
        from example_robot_data.robots_loader import ROBOTS
    except ImportError:
        return []
    return sorted(name for name, loader in ROBOTS.items() if loader.urdf_filename)


def locate(spec: str | os.PathLike, base_dir: Path | None = None) -> RobotSource:
    """Resolve a robot spec (path, ``robots/`` stem, or example-robot-data name)."""
    try:
        return _locate(os.fspath(spec), base_dir)
    except OSError as exc:  # e.g. a name longer than the file system allows
        if isinstance(exc, URDFNotFoundError):
            raise
        text = os.fspath(spec)
        shown = text if len(text) <= 60 else f"{text[:40]}...({len(text)} characters)"
        raise URDFNotFoundError(f"robot {shown!r}: cannot be looked up as a file: "
                                f"{exc.strerror or exc}") from None


def _locate(text: str, base_dir: Path | None) -> RobotSource:
    path = Path(text).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    if path.is_file():
        return RobotSource(path.stem, path.resolve(), (path.resolve().parent,), "path")
    if path.is_dir():
        raise URDFNotFoundError(f"URDF path is a folder, not a file: {path}")
    if text.endswith(".urdf") or os.sep in text or "/" in text:
        raise URDFNotFoundError(f"URDF file not found: {path}")
    shipped = robots_dir() / f"{text}.urdf"
    if shipped.is_file():
        return RobotSource(text, shipped, (shipped.parent,), "robots")
    source = _locate_erd(text)
    if source is not None:
        return source
    raise UnknownNameError("robot", text, shipped_robots() + erd_robots())


def _locate_erd(name: str) -> RobotSource | None:
    try:
        from example_robot_data.robots_loader import ROBOTS, getModelPath
    except ImportError:
        return None
    loader = ROBOTS.get(name)
    if loader is None or not loader.urdf_filename:
        return None
    root = Path(getModelPath(loader.path))
    urdf = root / loader.path / loader.urdf_subpath / loader.urdf_filename
    if not urdf.is_file():
        return None
    # Meshes are "package://example-robot-data/robots/...": resolve from share/.
    return RobotSource(name, urdf.resolve(), (root.parent.parent.resolve(),),
                       "example-robot-data")
