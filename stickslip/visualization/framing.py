"""How far the robot extends: its visuals' bounding boxes, for the camera to frame them.

MeshCat's camera orbits the world origin (the robot's base). The scene's extent is the
largest distance from that origin of any corner of any visual's bounding box (meshes
as read, shapes from their dimensions, scaled and placed) or of any joint, frame or
centre of mass, over the configurations shown; the camera is put far enough for a
sphere of that radius to fit its view.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np
import pinocchio as pin

#: the most configurations of an animation that are sampled for its extent
MAX_POSES = 32


def key_points(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """World positions (P, 3) [m] of every joint, frame and centre of mass at ``q``."""
    pin.framesForwardKinematics(model, data, q)
    points = [m.translation for m in data.oMi] + [m.translation for m in data.oMf]
    points += [data.oMi[j].act(model.inertias[j].lever) for j in range(1, model.njoints)]
    return np.array(points)


def shape_bounds(geometry: object) -> np.ndarray | None:
    """Local bounding box (2, 3) [m] of a Coal box, cylinder or sphere; None otherwise."""
    import coal

    if isinstance(geometry, coal.Box):
        half = np.asarray(geometry.halfSide, dtype=float)
    elif isinstance(geometry, coal.Cylinder):
        half = np.array([geometry.radius, geometry.radius, geometry.halfLength])
    elif isinstance(geometry, coal.Sphere):
        half = np.full(3, float(geometry.radius))
    else:
        return None
    return np.stack([-half, half])


def corners(bounds: np.ndarray) -> np.ndarray:
    """The 8 corners (8, 3) of a bounding box given as (min, max), shape (2, 3)."""
    lo, hi = bounds
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])


def extent(model: pin.Model, visual_model: pin.GeometryModel,
           mesh_bounds: Mapping[str, np.ndarray], configurations: Iterable[np.ndarray]) -> float:
    """Largest distance [m] from the world origin of the robot at ``configurations``.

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
    far = 0.0
    for q in qs:
        points = list(key_points(model, data, q))
        for joint, placement, pts in local:
            world = data.oMi[joint] * placement
            points += list(pts @ world.rotation.T + world.translation)
        far = max(far, float(np.max(np.linalg.norm(np.array(points), axis=1))))
    return far
