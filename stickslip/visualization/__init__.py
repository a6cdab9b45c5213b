"""Watching runs in MeshCat: live streaming, browser playback, self-contained HTML.

Optional: needs ``pip install "stickslip[meshcat]"``; importing this package works
without it, and using it raises :class:`~stickslip.exceptions.OptionalDependencyError`
with that hint.

    from stickslip.visualization import MeshcatViewer, export_html

    with MeshcatViewer(fps=30, rate=1.0) as viewer:     # starts MeshCat on 127.0.0.1
        print(viewer.url)
        traj = scenario.run(observers=[viewer])          # streamed while it runs
        viewer.play(traj)                                # then an animation to scrub
    export_html(scenario.robot, traj, "run.html")       # one file, opens offline

The viewer only observes the simulation loop (``on_start``, ``on_sample``,
``on_end``); it is never part of a step.
"""

from .animation import Frames, build_animation, frames_of
from .connection import Connection, Recording, require_meshcat
from .html import HtmlExport, export_html, html_document, record_playback, write_html
from .scene import RobotScene
from .server import MeshcatServer
from .viewer import MeshcatViewer, ViewerWarning
from .visuals import visual_model

__all__ = [
    "Connection", "Frames", "HtmlExport", "MeshcatServer", "MeshcatViewer", "Recording",
    "RobotScene",
    "ViewerWarning", "build_animation", "export_html", "frames_of", "html_document",
    "record_playback", "require_meshcat", "visual_model", "write_html",
]
