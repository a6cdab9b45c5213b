"""One self-contained HTML file: MeshCat's viewer script, the meshes and the animation.

The scene is recorded command by command (no server is started) and replayed by the
page in the same order, from base64 strings embedded in it; the file needs no network
and no other file, so it can be mailed or opened offline.
"""

from __future__ import annotations

import base64
import html
import json
import os
from dataclasses import dataclass
from pathlib import Path

from ..exceptions import OutputError
from ..results import Trajectory
from ..results.io import write_text
from ..robot import Robot
from .animation import build_animation, frames_of, send_animation
from .connection import Recording, require_meshcat
from .scene import RobotScene

_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>html, body {{ margin: 0; height: 100%; overflow: hidden; }}
#stickslip-viewer {{ width: 100vw; height: 100vh; }}</style>
</head>
<body>
<div id="stickslip-viewer"></div>
<script>
{viewer_js}
</script>
<script>
(function () {{
  var viewer = new MeshCat.Viewer(document.getElementById("stickslip-viewer"));
  var commands = {commands};
  commands.forEach(function (text) {{
    var raw = atob(text), bytes = new Uint8Array(raw.length);
    for (var i = 0; i < raw.length; i++) {{ bytes[i] = raw.charCodeAt(i); }}
    viewer.handle_command_bytearray(bytes);
  }});
  window.stickslipViewer = viewer;
}})();
</script>
</body>
</html>
"""


def record_playback(robot: Robot, traj: Trajectory, *, fps: float = 30.0, markers: bool = True,
                    loop: bool = True) -> Recording:
    """The commands that draw ``robot`` and animate ``traj``, recorded in order."""
    meshcat = require_meshcat("exporting a run to HTML")
    recording = Recording()
    vis = meshcat.Visualizer(window=recording)
    frames = frames_of(traj, fps)
    scene = RobotScene(robot, markers=markers)
    scene.load(vis, frames.q[0])
    scene.set_camera(vis, frames.q[0], frames.q)  # the whole motion in view
    send_animation(vis, build_animation(scene, frames, vis, fps), loop=loop)
    recording.scene = scene
    return recording


def html_document(recording: Recording, title: str = "stickslip") -> str:
    """A complete HTML page that replays ``recording`` in MeshCat's viewer."""
    meshcat = require_meshcat("exporting a run to HTML")
    script = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    viewer_js = script.read_text(encoding="utf-8").replace("</script", "<\\/script")
    commands = json.dumps([base64.b64encode(m).decode("ascii") for m in recording.messages])
    return _PAGE.format(title=html.escape(title), viewer_js=viewer_js, commands=commands)


@dataclass(frozen=True)
class HtmlExport:
    """A page written by :func:`write_html`.

    Attributes:
        path: the file.
        size: its size [bytes].
        links: bodies of the robot's model.
        links_with_meshes: bodies with at least one mesh drawn from its file.
        placeholders: visuals drawn as cubes because their file could not be.
    """

    path: Path
    size: int
    links: int
    links_with_meshes: int
    placeholders: int

    def describe(self) -> str:
        """``"12.3 MB, 7 of 8 links drawn from meshes"`` (and the placeholders, if any)."""
        text = (f"{self.size / 1e6:.1f} MB, {self.links_with_meshes} of {self.links} links "
                "drawn from meshes")
        return text + (f", {self.placeholders} placeholder(s)" if self.placeholders else "")


def export_html(robot: Robot, traj: Trajectory, path: str | os.PathLike, *, fps: float = 30.0,
                markers: bool = True, loop: bool = True, title: str | None = None) -> Path:
    """Write ``traj`` of ``robot`` as one self-contained HTML file; return its path.

    The same as :func:`write_html` (which also says what was drawn), for the path only.
    """
    return write_html(robot, traj, path, fps=fps, markers=markers, loop=loop, title=title).path


def write_html(robot: Robot, traj: Trajectory, path: str | os.PathLike, *, fps: float = 30.0,
               markers: bool = True, loop: bool = True, title: str | None = None) -> HtmlExport:
    """Write ``traj`` of ``robot`` as one self-contained HTML file.

    Args:
        robot: the robot that ran (its URDF and mesh folders are read).
        traj: the run.
        path: the file to write (atomically, with the permissions the umask gives).
        fps: animation frames per simulated second.
        markers: mark joints while they are stuck.
        loop: replay forever rather than once.
        title: the page's title (default: the robot's name).

    Raises:
        OutputError: ``path`` cannot be written (checked before the page is built).
    """
    path = check_output(path)
    recording = record_playback(robot, traj, fps=fps, markers=markers, loop=loop)
    page = html_document(recording, title or f"stickslip: {robot.name}")
    try:  # with the permissions the umask gives, like every other output
        write_text(path, page)
        size = path.stat().st_size
    except OSError as exc:
        raise OutputError(f"cannot write the page {path}: {exc.strerror or exc}") from None
    return HtmlExport(path, size, **recording.scene.drawn())


def check_output(path: str | os.PathLike) -> Path:
    """``path`` as a file the page can be written to (checked before any work).

    Raises:
        OutputError: it is a folder, or its folder cannot be made or written.
    """
    path = Path(path)
    try:
        if str(path) == "" or path.is_dir():
            raise OutputError(f"--html {str(path)!r} is a folder, not a file to write")
        folder = path.parent
        for parent in [folder, *folder.parents]:
            if parent.exists():
                if not parent.is_dir():
                    raise OutputError(f"cannot write the page {path}: {parent} is a file, "
                                      "not a folder")
                if not os.access(parent, os.W_OK | os.X_OK):
                    raise OutputError(f"cannot write the page {path}: no permission to write "
                                      f"in {parent}")
                break
    except OutputError:
        raise
    except OSError as exc:
        raise OutputError(f"cannot write the page {path}: {exc.strerror or exc}") from None
    return path
