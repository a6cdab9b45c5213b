"""A robot's URDF ``<visual>`` elements as a Pinocchio ``GeometryModel``, meshes unread
(an MJCF file's geoms: :mod:`.mjcf_visuals`).

yourdfpy parses the visuals (origin, box / cylinder / sphere / mesh, scale, material)
without loading any mesh, which takes milliseconds where Pinocchio's own URDF geometry
parser spends most of a second triangulating meshes for collision checking that a
viewer never does. Each visual is attached to the joint that carries its link, with
its placement in that joint's frame, exactly as ``pinocchio.buildGeomFromUrdf`` would
attach it; a mesh keeps only its resolved file path, which Pinocchio's MeshCat
viewer reads when it draws it (:mod:`.meshes`). File names resolve, and are confined, as
:mod:`stickslip.robot.packages` says; a mesh that cannot be used is drawn as a
placeholder cube, with a warning naming it.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np
import pinocchio as pin

from ..exceptions import MeshWarning, URDFError, ViewerError
from ..robot import Robot
from ..robot.packages import MeshLookupError, PackageResolver

DEFAULT_COLOR = (0.9, 0.9, 0.9, 1.0)  # Pinocchio's, for a visual without a material


PLACEHOLDER_COLOR = (1.0, 0.0, 1.0, 1.0)  # magenta: a visual whose file could not be drawn
PLACEHOLDER_SUFFIX = "_placeholder"  # ends the name of such a visual


def visual_model(robot: Robot, *, resolver: PackageResolver | None = None,
                 placeholder_size: float = 0.05) -> pin.GeometryModel:
    """The visuals of ``robot``'s URDF (or the geoms of its MJCF file), attached to its joints.

    A mesh that cannot be used (not found, outside the robot's folders, unreadable) is
    replaced by a magenta cube of side ``placeholder_size`` [m] at its place, with a
    :class:`~stickslip.exceptions.MeshWarning` naming the file and the reason.

    Args:
        robot: the robot (its ``source`` names the URDF and package folders).
        resolver: the file resolver (default: one for ``robot.source``); it keeps the
            package folders it finds, which bound what else may be read (textures).
        placeholder_size: side of a placeholder cube [m].

    Raises:
        ViewerError: the robot has no URDF.
        URDFError: the URDF's visuals cannot be parsed.
    """
    import yourdfpy

    source = robot.source
    if source is None:
        raise ViewerError(f"{robot.name}: no URDF or MJCF file is known for this robot, so its "
                          "visuals cannot be read; load it with Robot.load, Robot.from_urdf "
                          "or Robot.from_mjcf")
    resolver = resolver or resolver_of(robot)
    if source.origin == "mjcf":
        from .mjcf_visuals import mjcf_visual_model

        return mjcf_visual_model(robot, resolver, functools.partial(placeholder_geometry,
                                                                    size=placeholder_size))
    try:
        urdf = yourdfpy.URDF.load(str(source.urdf), load_meshes=False, build_scene_graph=False)
    except Exception as exc:  # yourdfpy raises several kinds on malformed files
        raise URDFError(f"{source.urdf}: cannot read its visuals: {exc}") from None
    materials = _materials(urdf.robot)
    model = robot.model
    geometry = pin.GeometryModel()
    for link in urdf.robot.links:
        if not link.visuals:
            continue
        if not model.existFrame(link.name, pin.FrameType.BODY):
            continue  # a link Pinocchio did not keep (none in a fixed-base arm)
        frame = model.frames[model.getFrameId(link.name, pin.FrameType.BODY)]
        for k, visual in enumerate(link.visuals):
            origin = visual.origin if visual.origin is not None else np.eye(4)
            placement = frame.placement * pin.SE3(origin[:3, :3].copy(), origin[:3, 3].copy())
            rgba = _rgba(visual.material, materials)
            try:
                shape, mesh_path, scale = _shape(visual.geometry, resolver)
            except MeshLookupError as exc:
                warnings.warn(f"{source.urdf}: link '{link.name}': mesh {exc}; drawn as a "
                              "placeholder cube", MeshWarning, stacklevel=2)
                shape, mesh_path, scale = _placeholder(placeholder_size)
                rgba = PLACEHOLDER_COLOR
            if shape is None:
                continue
            name = f"{link.name}_{k}" + (PLACEHOLDER_SUFFIX if rgba is PLACEHOLDER_COLOR else "")
            obj = pin.GeometryObject(name, frame.parentJoint, placement, shape)
            obj.parentFrame = model.getFrameId(link.name, pin.FrameType.BODY)
            obj.meshPath = mesh_path
            obj.meshScale = scale
            obj.meshColor = np.array(rgba if rgba is not None else DEFAULT_COLOR)
            obj.overrideMaterial = rgba is not None
            geometry.addGeometryObject(obj)
    return geometry


def resolver_of(robot: Robot) -> PackageResolver:
    """The file resolver of ``robot``'s URDF and package folders (:mod:`..robot.packages`)."""
    source = robot.source
    if source is None:
        raise ViewerError(f"{robot.name}: no URDF file is known for this robot")
    return PackageResolver(source.urdf, source.package_dirs)


def placeholder_geometry(name: str, joint: int, placement: pin.SE3,
                         size: float) -> pin.GeometryObject:
    """A magenta cube of side ``size`` [m] named ``name`` + :data:`PLACEHOLDER_SUFFIX`."""
    shape, mesh_path, scale = _placeholder(size)
    obj = pin.GeometryObject(name + PLACEHOLDER_SUFFIX, joint, placement, shape)
    obj.meshPath, obj.meshScale = mesh_path, scale
    obj.meshColor, obj.overrideMaterial = np.array(PLACEHOLDER_COLOR), True
    return obj


def _placeholder(size: float):
    import coal

    return coal.Box(size, size, size), "BOX", np.ones(3)


def _shape(geom, resolver: PackageResolver):
    """(Coal shape, mesh path, scale) of one URDF geometry; (None, "", 1) if it has none.

    Raises:
        MeshLookupError: a mesh file that cannot be used.
    """
    import coal

    one = np.ones(3)
    if geom is None:
        return None, "", one
    if geom.box is not None:
        return coal.Box(*np.asarray(geom.box.size, dtype=float)), "BOX", one
    if geom.cylinder is not None:
        return coal.Cylinder(geom.cylinder.radius, geom.cylinder.length), "CYLINDER", one
    if geom.sphere is not None:
        return coal.Sphere(geom.sphere.radius), "SPHERE", one
    if geom.mesh is not None:
        path = resolver.resolve(str(geom.mesh.filename))
        scale = one if geom.mesh.scale is None else np.broadcast_to(
            np.asarray(geom.mesh.scale, dtype=float), (3,)).copy()
        return coal.BVHModelOBBRSS(), str(path), scale  # read when drawn (.meshes)
    return None, "", one


def _materials(robot) -> dict:
    """Named materials: the robot-level ones, then each name's first definition in a link.

    A later ``<material name=...>`` reusing a name gets the first one's colour, as in
    urdfdom (so as in Pinocchio).
    """
    materials = {m.name: m for m in robot.materials if m.name and m.color is not None}
    for link in robot.links:
        for visual in link.visuals:
            m = visual.material
            if m is not None and m.name and m.color is not None:
                materials.setdefault(m.name, m)
    return materials


def _rgba(material, materials: dict) -> tuple[float, ...] | None:
    """A visual's colour: that of the named material if there is one, else its own."""
    if material is None:
        return None
    if material.name in materials:
        material = materials[material.name]
    if material.color is None:
        return None
    return tuple(float(c) for c in material.color.rgba)
