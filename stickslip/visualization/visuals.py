"""A robot's URDF ``<visual>`` elements as a Pinocchio ``GeometryModel``, meshes unread.

yourdfpy parses the visuals (origin, box / cylinder / sphere / mesh, scale, material)
without loading any mesh, which takes milliseconds where Pinocchio's own URDF geometry
parser spends most of a second triangulating meshes for collision checking that a
viewer never does. Each visual is attached to the joint that carries its link, with
its placement in that joint's frame, exactly as ``pinocchio.buildGeomFromUrdf`` would
attach it; a mesh keeps only its resolved file path, which Pinocchio's MeshCat
visualizer reads when it draws it. ``package://`` paths resolve against the robot's
package folders (and the URDF's own folder).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import URDFError, ViewerError
from ..robot import Robot

DEFAULT_COLOR = (0.9, 0.9, 0.9, 1.0)  # Pinocchio's, for a visual without a material
DRAWN_BY_FILE = (".dae", ".obj", ".stl")  # what Pinocchio's MeshCat visualizer reads itself


def visual_model(robot: Robot) -> pin.GeometryModel:
    """The visuals of ``robot``'s URDF, attached to its joints.

    Raises:
        ViewerError: the robot has no URDF, or a mesh file cannot be found.
    """
    import yourdfpy

    source = robot.source
    if source is None:
        raise ViewerError(f"{robot.name}: no URDF file is known for this robot, so its visuals "
                          "cannot be read; load it with Robot.load or Robot.from_urdf")
    try:
        urdf = yourdfpy.URDF.load(str(source.urdf), load_meshes=False, build_scene_graph=False)
    except Exception as exc:  # yourdfpy raises several kinds on malformed files
        raise URDFError(f"{source.urdf}: cannot read its visuals: {exc}") from None
    materials = _materials(urdf.robot)
    search = [Path(p) for p in source.package_dirs] + [Path(source.urdf).parent]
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
            shape, mesh_path, scale = _shape(visual.geometry, search, source.urdf, link.name)
            if shape is None:
                continue
            rgba = _rgba(visual.material, materials)
            obj = pin.GeometryObject(f"{link.name}_{k}", frame.parentJoint, placement, shape)
            obj.meshPath = mesh_path
            obj.meshScale = scale
            obj.meshColor = np.array(rgba if rgba is not None else DEFAULT_COLOR)
            obj.overrideMaterial = rgba is not None
            geometry.addGeometryObject(obj)
    return geometry


def _shape(geom, search: list[Path], urdf: Path, link: str):
    """(Coal shape, mesh path, scale) of one URDF geometry; (None, "", 1) if it has none."""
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
        path = resolve_mesh(geom.mesh.filename, search)
        if path is None:
            raise ViewerError(f"{urdf}: link '{link}': mesh '{geom.mesh.filename}' not found in "
                              f"the package folders {[str(p) for p in search]}")
        scale = one if geom.mesh.scale is None else np.broadcast_to(
            np.asarray(geom.mesh.scale, dtype=float), (3,)).copy()
        if path.suffix.lower() in DRAWN_BY_FILE:
            return coal.BVHModelOBBRSS(), str(path), scale  # drawn from the file itself
        return _triangles(path), str(path), scale
    return None, "", one


def resolve_mesh(filename: str, search: list[Path]) -> Path | None:
    """A mesh file named in a URDF (``package://pkg/x.stl``, ``file://``, relative, absolute)."""
    if filename.startswith("package://"):
        rest = filename[len("package://"):]
        package, _, inner = rest.partition("/")
        for folder in search:
            for candidate in (folder / package / inner, folder / inner, folder / rest):
                if candidate.is_file():
                    return candidate.resolve()
        return None
    if filename.startswith("file://"):
        filename = filename[len("file://"):]
    path = Path(filename)
    if path.is_absolute():
        return path if path.is_file() else None
    for folder in search:
        if (folder / path).is_file():
            return (folder / path).resolve()
    return None


def _triangles(path: Path):
    """A mesh format Pinocchio's visualizer does not read (``.ply``, ``.glb``, ...), via trimesh."""
    import coal

    try:
        import trimesh
    except ImportError:
        from ..exceptions import OptionalDependencyError

        raise OptionalDependencyError("trimesh", "meshcat", f"drawing the mesh {path}") from None
    mesh: Any = trimesh.load(str(path), force="mesh")
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(mesh.faces), len(mesh.vertices))
    bvh.addVertices(np.asarray(mesh.vertices, dtype=float))
    bvh.addTriangles(np.asarray(mesh.faces, dtype=int))
    bvh.endModel()
    return bvh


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
