"""Where the robot is: its visuals' bounding box over a motion, and a camera that frames it.

The box holds every corner of every visual's bounding box (meshes as read, shapes from
their dimensions, scaled and placed) and every joint, frame and centre of mass, over
the configurations shown (forward kinematics at each). The camera looks at the centre
of the points from :data:`VIEW_DIRECTION`, far enough for the smallest sphere about
that centre holding them all to fit MeshCat's 75-degree view, with a margin.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

#: the most configurations of an animation that are sampled for the box
MAX_POSES = 32
#: from the centre towards the camera (world frame): in front, to the side, above
VIEW_DIRECTION = np.array([1.0, -1.6, 0.8])
#: MeshCat's camera: vertical field of view [deg] (three.js PerspectiveCamera(75, ...))
FIELD_OF_VIEW = 75.0
#: the sphere is framed with this much room around it (1 = touching the frame)
MARGIN = 1.1
#: the smallest radius framed [m], so that a robot of one point still gets a view
MIN_RADIUS = 0.1


@dataclass(frozen=True)
class Framing:
    """What the camera frames.

    Attributes:
        bounds: world bounding box (min, max) [m], shape (2, 3).
        center: the camera's target [m], shape (3,): the centre of ``bounds``.
        radius: largest distance of a point from ``center`` [m] (>= :data:`MIN_RADIUS`).
    """

    bounds: np.ndarray
    center: np.ndarray
    radius: float

    def camera_offset(self) -> np.ndarray:
        """Camera position relative to :attr:`center` [m], shape (3,), world frame.

        At ``MARGIN * radius / sin(fov / 2)`` the sphere fits the vertical field of view
        (and the horizontal one of any window wider than tall).
        """
        distance = MARGIN * self.radius / np.sin(np.radians(FIELD_OF_VIEW) / 2)
        return VIEW_DIRECTION / np.linalg.norm(VIEW_DIRECTION) * distance


def key_points(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """World positions (P, 3) [m] of every joint, frame and centre of mass at ``q``."""
    pin.framesForwardKinematics(model, data, q)
    points = [m.translation for m in data.oMi] + [m.translation for m in data.oMf]
    points += [data.oMi[j].act(model.inertias[j].lever) for j in range(1, model.njoints)]
    return np.array(points)


def shape_bounds(geometry: object) -> np.ndarray | None:
    """Local bounding box (2, 3) [m] of a Coal primitive (box, capsule, cone, cylinder,
    ellipsoid, sphere); None for anything else."""
    import coal

    if isinstance(geometry, coal.Box):
        half = np.asarray(geometry.halfSide, dtype=float)
    elif isinstance(geometry, coal.Capsule):
        r = float(geometry.radius)
        half = np.array([r, r, geometry.halfLength + r])
    elif isinstance(geometry, (coal.Cylinder, coal.Cone)):
        half = np.array([geometry.radius, geometry.radius, geometry.halfLength])
    elif isinstance(geometry, coal.Sphere):
        half = np.full(3, float(geometry.radius))
    elif isinstance(geometry, coal.Ellipsoid):
        half = np.asarray(geometry.radii, dtype=float)
    else:
        return None
    return np.stack([-half, half])


def corners(bounds: np.ndarray) -> np.ndarray:
    """The 8 corners (8, 3) of a bounding box given as (min, max), shape (2, 3)."""
    lo, hi = bounds
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])


def robot_points(model: pin.Model, visual_model: pin.GeometryModel,
                 mesh_bounds: Mapping[str, np.ndarray],
                 configurations: Iterable[np.ndarray]) -> np.ndarray:
    """World points (P, 3) [m] the robot reaches at ``configurations``.

    Args:
        model: the kinematic model.
        visual_model: its visuals.
        mesh_bounds: local bounding box (2, 3) of each mesh visual, by geometry name
            (meshes not in it count by their placement only).
        configurations: the poses to cover, each shape (nq,); at most
            :data:`MAX_POSES` of them, evenly spaced, are used.
    """
    qs = list(configurations)
    if len(qs) > MAX_POSES:
        qs = [qs[int(k)] for k in np.linspace(0, len(qs) - 1, MAX_POSES)]
    local = []
    for geom in visual_model.geometryObjects:
        box = mesh_bounds.get(geom.name)
        box = shape_bounds(geom.geometry) if box is None else box
        box = np.zeros((2, 3)) if box is None else box * np.asarray(geom.meshScale, dtype=float)
        local.append((geom.parentJoint, geom.placement, corners(np.sort(box, axis=0))))
    data = model.createData()
    points = []
    for q in qs:
        points.append(key_points(model, data, q))
        for joint, placement, pts in local:
            world = data.oMi[joint] * placement
            points.append(pts @ world.rotation.T + world.translation)
    return np.concatenate(points)


def framing(points: np.ndarray) -> Framing:
    """The box of ``points`` (P, 3) [m], its centre, and the radius about it."""
    points = np.asarray(points, dtype=float)
    bounds = np.stack([points.min(axis=0), points.max(axis=0)])
    center = bounds.mean(axis=0)
    radius = float(np.max(np.linalg.norm(points - center, axis=1)))
    return Framing(bounds, center, max(MIN_RADIUS, radius))
