"""A :class:`~stickslip.results.trajectory.Trajectory` as a MeshCat animation (play, scrub, loop).

Frames are taken at a fixed rate in simulated time: joint positions are interpolated
linearly between samples, stuck flags are those of the last sample at or before the
frame. Each body gets a position and a quaternion track; each stuck marker a boolean
``visible`` track. Every track ends on the last frame, so that all of them loop together.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import ParameterError
from ..results import Trajectory
from .scene import RobotScene


@dataclass(frozen=True)
class Frames:
    """Samples of a run at the frames of an animation.

    Attributes:
        t: frame times [s], shape (F,).
        q: joint positions, shape (F, nq).
        stuck: stuck flags, shape (F, nv).
    """

    t: np.ndarray
    q: np.ndarray
    stuck: np.ndarray

    def __len__(self) -> int:
        return self.t.shape[0]


def frames_of(traj: Trajectory, fps: float) -> Frames:
    """Resample ``traj`` at ``fps`` frames per simulated second (its last sample included)."""
    fps = check_fps(fps)
    if len(traj) == 0:
        raise ParameterError("the trajectory has no samples to show")
    t0, t1 = float(traj.t[0]), float(traj.t[-1])
    t = t0 + np.arange(check_frames(t1 - t0, fps) - 1) / fps
    if t1 - t[-1] > 1e-9:
        t = np.append(t, t1)
    q = np.column_stack([np.interp(t, traj.t, traj.q[:, j]) for j in range(traj.nv)])
    idx = np.clip(np.searchsorted(traj.t, t + 1e-12, side="right") - 1, 0, len(traj) - 1)
    return Frames(t, q, traj.stuck[idx].astype(bool))


#: the most frames an animation may have: 20 minutes at 30 fps (each frame costs about
#: 1 kB per body while the animation is built)
MAX_FRAMES = 36_000


def check_frames(duration: float, fps: float, limit: int = MAX_FRAMES) -> int:
    """How many frames ``duration`` [s] at ``fps`` takes (plus the last sample), if allowed.

    Raises:
        ParameterError: more than ``limit``, naming ``--fps`` and the count.
    """
    count = float(np.floor(max(float(duration), 0.0) * fps + 1e-9)) + 2
    if not count <= limit:
        raise ParameterError(f"--fps {fps:g} over {duration:g} s of simulated time makes "
                             f"{count:.3g} animation frames, more than the limit of {limit}; "
                             "lower --fps (at most "
                             f"{max(limit - 2, 1) / max(duration, 1e-300):.3g})")
    return int(count)


def check_fps(fps: float) -> float:
    fps = float(fps)
    if not np.isfinite(fps) or fps <= 0:
        raise ParameterError(f"fps must be a positive number of frames per second, got {fps!r}")
    return fps


def build_animation(scene: RobotScene, frames: Frames, vis: Any, fps: float) -> Any:
    """The frames as a ``meshcat.animation.Animation`` on the nodes of ``scene``.

    Args:
        scene: the robot's scene (already loaded into ``vis``).
        frames: what to show; frame ``k`` plays at ``(t_k - t_0)`` seconds.
        vis: the ``meshcat.Visualizer`` holding the scene (for its paths).
        fps: the frame rate the clips are declared with.
    """
    from meshcat.animation import Animation, AnimationClip, AnimationTrack

    fps = check_fps(fps)
    keys = ((frames.t - frames.t[0]) * fps).tolist()  # MeshCat keys are frame numbers
    animation = Animation(default_framerate=fps)
    poses = [scene.body_transforms(q) for q in frames.q]
    for b, path in enumerate(scene.body_paths):
        position = [poses[k][b][:3, 3].tolist() for k in range(len(frames))]
        quaternion = [pin.Quaternion(poses[k][b][:3, :3]).coeffs().tolist()
                      for k in range(len(frames))]  # x, y, z, w as three.js wants
        animation.clips[vis[path].path] = AnimationClip(tracks={
            "position": AnimationTrack("position", "vector3", list(keys), position),
            "quaternion": AnimationTrack("quaternion", "quaternion", list(keys), quaternion),
        }, fps=fps)
    if scene.markers:
        for j, path in enumerate(scene.marker_paths):
            k_on = _changes(frames.stuck[:, j])
            if k_on[-1] != len(frames) - 1:
                k_on.append(len(frames) - 1)
            times = [keys[k] for k in k_on]
            values = [bool(frames.stuck[k, j]) for k in k_on]
            animation.clips[vis[path].path] = AnimationClip(tracks={
                "visible": AnimationTrack("visible", "boolean", times, values)}, fps=fps)
    return animation


def _changes(flags: np.ndarray) -> list[int]:
    """Frame 0 and every frame whose flag differs from the previous one."""
    return [0] + (np.flatnonzero(flags[1:] != flags[:-1]) + 1).tolist()


def send_animation(vis: Any, animation: Any, *, play: bool = True, loop: bool = True) -> None:
    """Hand ``animation`` to the viewer (looping forever if ``loop``)."""
    from meshcat.commands import SetAnimation

    vis.window.send(SetAnimation(animation, play=play,
                                 repetitions=float("inf") if loop else 1))
