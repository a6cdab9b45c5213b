"""Simple shapes for links that a URDF gives no ``<visual>``: drawn from the kinematics.

A body with no visual geometry gets a cylinder from its joint to each child joint (and
to each fixed frame hanging off it, such as a tool flange; a last link with neither, to
its centre of mass) and a sphere at its centre of mass, sized by its mass. So a URDF
with no visuals at all, such as a bare two-link arm with point masses, still draws as
links and masses.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

LINK_COLORS = ((0.25, 0.45, 0.80, 1.0), (0.90, 0.55, 0.15, 1.0), (0.35, 0.65, 0.35, 1.0),
               (0.60, 0.40, 0.70, 1.0))
MASS_COLOR = (0.15, 0.15, 0.20, 1.0)


def add_link_shapes(model: pin.Model, visual_model: pin.GeometryModel,
                    size: float) -> list[str]:
    """Add shapes to ``visual_model`` for every moving body that has none; return their names.

    The base gets a small box only when the URDF has no visuals at all.

    Args:
        model: the kinematic model.
        visual_model: its visual geometry (modified in place).
        size: the robot's reach [m]; link radii and sphere sizes scale with it.
    """
    import coal

    drawn = {g.parentJoint for g in visual_model.geometryObjects}
    if drawn:
        drawn.add(0)  # the base is drawn from the URDF, or is bare on purpose
    radius = 0.02 * size
    added: list[str] = []
    for jid in range(model.njoints):
        if jid in drawn:
            continue
        color = np.array(LINK_COLORS[(jid - 1) % len(LINK_COLORS)] if jid else MASS_COLOR)
        name = f"{model.names[jid]}_shape"
        for k, end in enumerate(_segment_ends(model, jid)):
            length = float(np.linalg.norm(end))
            if length < 1e-6:
                continue
            placement = pin.SE3(_rotation_z_to(end / length), end / 2.0)
            _add(visual_model, f"{name}_link{k}", jid, placement,
                 coal.Cylinder(radius, length), color)
            added.append(f"{name}_link{k}")
        inertia = model.inertias[jid]
        if jid and inertia.mass > 0:
            r = radius * 2.0 * max(0.5, min(2.0, float(inertia.mass) ** (1.0 / 3.0)))
            _add(visual_model, f"{name}_mass", jid, pin.SE3(np.eye(3), inertia.lever.copy()),
                 coal.Sphere(r), np.array(MASS_COLOR))
            added.append(f"{name}_mass")
        elif not jid:
            _add(visual_model, f"{name}_base", 0, pin.SE3.Identity(),
                 coal.Box(4 * radius, 4 * radius, 4 * radius), np.array(MASS_COLOR))
            added.append(f"{name}_base")
    return added


def _segment_ends(model: pin.Model, jid: int) -> list[np.ndarray]:
    """Where the links of body ``jid`` end, in its joint frame [m]."""
    ends = [model.jointPlacements[c].translation.copy()
            for c in range(1, model.njoints) if model.parents[c] == jid]
    ends += [f.placement.translation.copy() for f in model.frames
             if f.parentJoint == jid and f.type == pin.FrameType.FIXED_JOINT]
    if not ends and jid:  # a last link: draw it out to its centre of mass
        ends.append(model.inertias[jid].lever.copy())
    return ends


def _rotation_z_to(direction: np.ndarray) -> np.ndarray:
    """A rotation taking the z axis (a cylinder's axis in Coal) onto ``direction``."""
    return pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]),
                                         direction).toRotationMatrix()


def _add(visual_model: pin.GeometryModel, name: str, jid: int, placement: pin.SE3,
         shape: object, color: np.ndarray) -> None:
    obj = pin.GeometryObject(name, jid, placement, shape)
    obj.meshColor = color
    visual_model.addGeometryObject(obj)
