"""The camera frames the robot: a tall or a wide arm is whole and fills the picture.

Headless Chromium draws the export of the UR5 held stretched straight up (1 m above its
base) and stretched out sideways; the pixels that differ from the same page with the
robot hidden are the robot's. The robot must lie inside the picture with room on every
side, be centred, and fill a good part of it. A camera aimed at the base (as before
the framing, :mod:`stickslip.visualization.framing`) shows the raised arm in the upper
half, its top at the edge.
"""

from __future__ import annotations

import numpy as np
import pytest
from _viewer_support import robot_pixels, screenshots, still, without_robot, write_page

from stickslip import Robot
from stickslip.visualization import record_playback

pytestmark = pytest.mark.browser

SIZE = (800, 600)
POSES = {  # UR5 joint positions [rad]
    "up": [0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0, 0.0],  # upper arm, forearm, wrist vertical
    "sideways": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],  # stretched along its x axis
}
ROOM = 0.04  # the least free space between the robot and each edge [fraction of the side]
CENTRED = 0.12  # the most the robot's box centre may be off the picture's [fraction]
FILLS = {"up": 0.6, "sideways": 0.45}  # the least fraction of the height (up) or width
# (sideways) the robot spans: measured 0.71 and 0.51 (the camera aimed at the base: 0.49, 0.40)


@pytest.fixture(scope="module")
def boxes(tmp_path_factory) -> dict[str, tuple[int, ...]]:
    """Bounding box (top, bottom, left, right) of the robot's pixels in each pose."""
    work = tmp_path_factory.mktemp("camera")
    ur5 = Robot.load("ur5")
    pages = {}
    for name, q in POSES.items():
        traj = still(ur5, q)
        pages[name] = write_page(work / name, record_playback(ur5, traj, markers=False))
        pages[f"{name}_hidden"] = write_page(work / f"{name}_hidden", without_robot(
            record_playback(ur5, traj, markers=False)))
    shots = screenshots(pages, SIZE)
    out = {}
    for name in POSES:
        count, box = robot_pixels(shots[name], shots[f"{name}_hidden"])
        assert count > 0.005 * SIZE[0] * SIZE[1], f"{name}: the robot is not drawn ({count} px)"
        out[name] = box
    return out


@pytest.mark.parametrize("pose", list(POSES))
def test_the_robot_is_whole_and_centred(boxes, pose):
    top, bottom, left, right = boxes[pose]
    w, h = SIZE
    assert top >= ROOM * h and bottom <= (1 - ROOM) * h, (
        f"{pose}: the robot spans rows {top}-{bottom} of {h}: cut off or at the edge")
    assert left >= ROOM * w and right <= (1 - ROOM) * w, (
        f"{pose}: the robot spans columns {left}-{right} of {w}: cut off or at the edge")
    assert abs((top + bottom) / 2 - h / 2) <= CENTRED * h, (
        f"{pose}: rows {top}-{bottom}: not centred in {h}")
    assert abs((left + right) / 2 - w / 2) <= CENTRED * w, (
        f"{pose}: columns {left}-{right}: not centred in {w}")


def test_the_robot_fills_the_picture(boxes):
    top, bottom, _, _ = boxes["up"]
    assert bottom - top >= FILLS["up"] * SIZE[1], f"raised arm: rows {top}-{bottom} of {SIZE[1]}"
    _, _, left, right = boxes["sideways"]
    assert right - left >= FILLS["sideways"] * SIZE[0], (
        f"stretched arm: columns {left}-{right} of {SIZE[0]}")
