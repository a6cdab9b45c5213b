"""MJCF robots in a real browser: headless Chromium draws them posed, where their URDFs are.

The UR5, the Panda and the two-link arm, written to MJCF by MuJoCo's own compiler
(:mod:`_mjcf_support`: the UR5's and the Panda's collision meshes, the two-link arm's
box, cylinders and spheres), and an arm of a box, a capsule, a cylinder and a sphere.
Each export must log no script error and draw the robot (the pixels that differ from
the same page with the robot hidden); posed as its URDF's export is, its pixels must
cover about the same part of the picture (an unposed robot, or a blob at the base,
would not).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from _mjcf_support import mjcf_by_mujoco, primitives_by_mujoco
from _viewer_support import (
    CONSOLE_ERROR,
    robot_pixels,
    screenshots,
    shot_and_console,
    still,
    without_robot,
    write_page,
)

from stickslip import Robot
from stickslip.exceptions import StickslipWarning
from stickslip.visualization import record_playback

pytestmark = pytest.mark.browser

SIZE = (800, 600)
POSES = {  # joint positions [rad, m], away from zero
    "ur5": [0.5, -1.2, 1.0, -0.8, 0.6, 0.0],
    "panda": [0.3, -0.5, 0.0, -2.0, 0.0, 1.5, 0.8, 0.02],
    "cai_song_2link": [0.6, 0.9],
}
MIN_FRACTION = 0.004  # of the picture covered by the robot's pixels
BOX_TOLERANCE = 0.08  # each edge of the MJCF's pixel box, from the URDF's [fraction of side]


@pytest.fixture(scope="module")
def shots(tmp_path_factory) -> dict:
    work = tmp_path_factory.mktemp("mjcf")
    pages = {}
    robots = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StickslipWarning)  # the Panda's mimic finger
        for name in POSES:
            robots[name] = (Robot.from_mjcf(mjcf_by_mujoco(name, work / name)),
                            Robot.load(name))
        robots["primitives"] = (Robot.from_mjcf(primitives_by_mujoco(work / "primitives")),
                                None)
    for name, (mjcf, urdf) in robots.items():
        traj = still(mjcf, POSES.get(name, [0.5, -0.8]))
        for kind, robot in (("mjcf", mjcf), ("urdf", urdf)):
            if robot is None:
                continue
            pages[f"{name}_{kind}"] = write_page(work / f"{name}_{kind}",
                                                 record_playback(robot, traj, markers=False))
            pages[f"{name}_{kind}_hidden"] = write_page(
                work / f"{name}_{kind}_hidden",
                without_robot(record_playback(robot, traj, markers=False)))
    consoles = {}
    for name in robots:  # the MJCF pages once more, for their console
        consoles[name] = shot_and_console(pages[f"{name}_mjcf"], SIZE)[1]
    return {"images": screenshots(pages, SIZE), "consoles": consoles}


def _box(shots: dict, page: str) -> tuple[int, ...]:
    count, box = robot_pixels(shots["images"][page], shots["images"][f"{page}_hidden"])
    assert count >= MIN_FRACTION * SIZE[0] * SIZE[1], (
        f"{page}: only {count} pixels differ from the page without the robot: not drawn")
    top, bottom, left, right = box
    assert bottom - top >= 0.1 * SIZE[1] or right - left >= 0.1 * SIZE[0], (
        f"{page}: the robot's pixels span only rows {top}-{bottom}, columns {left}-{right}")
    return box


@pytest.mark.parametrize("name", [*POSES, "primitives"])
def test_the_mjcf_page_logs_no_error_and_draws_the_robot(shots, name):
    errors = [m for m in shots["consoles"][name] if CONSOLE_ERROR.search(m)]
    assert not errors, errors
    _box(shots, f"{name}_mjcf")


@pytest.mark.parametrize("name", list(POSES))
def test_the_mjcf_robot_is_posed_where_its_urdf_is(shots, name):
    mjcf, urdf = _box(shots, f"{name}_mjcf"), _box(shots, f"{name}_urdf")
    h, w = SIZE[1], SIZE[0]
    scale = np.array([h, h, w, w])
    off = np.abs(np.array(mjcf) - np.array(urdf)) / scale
    assert off.max() <= BOX_TOLERANCE, (
        f"{name}: the MJCF's robot spans rows {mjcf[0]}-{mjcf[1]}, columns {mjcf[2]}-{mjcf[3]}; "
        f"the URDF's rows {urdf[0]}-{urdf[1]}, columns {urdf[2]}-{urdf[3]}")
