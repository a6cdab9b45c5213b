"""Mesh files as MeshCat objects, reading nothing outside the robot's folders.

Pinocchio's MeshCat visualizer embeds a Collada file's texture images (its
``<library_images><init_from>``) from wherever they point, absolute paths and ``..``
included, so a hostile ``.dae`` could carry any file of the machine into an exported
page. :func:`collada_mesh` builds the same object (Pinocchio's ``DaeMeshGeometry``, so
its materials and scale are applied as before) with each image confined by the robot's
:class:`~stickslip.robot.packages.PackageResolver`: an image outside the robot's folders,
missing or unreadable, is replaced by a one-pixel grey image, with a
:class:`~stickslip.exceptions.MeshWarning` naming it.
"""

from __future__ import annotations

import base64
import functools
import mimetypes
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import MeshWarning
from ..robot.packages import MeshLookupError, PackageResolver, file_uri_path

COLLADA_NS = "{http://www.collada.org/2005/11/COLLADASchema}"
#: a 1x1 grey PNG, drawn in place of a texture that may not be read
GREY_PIXEL = ("data:image/png;base64,iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAAAAAA6fptVAAAACklEQVR4"
              "nGNYAAAAogCh3I2xzAAAAABJRU5ErkJggg==")


def collada_mesh(path: str | Path, resolver: PackageResolver) -> Any:
    """A Collada mesh as Pinocchio's ``DaeMeshGeometry``, its textures confined.

    Args:
        path: the ``.dae`` file (already confined by ``resolver``).
        resolver: the robot's file resolver.

    Raises:
        MeshLookupError: the file is not a readable Collada document.
    """
    import meshcat.geometry as mg
    from pinocchio.visualize.meshcat_visualizer import DaeMeshGeometry

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
        root = ET.parse(path).getroot()
    except (OSError, UnicodeDecodeError, ET.ParseError) as exc:
        raise MeshLookupError(str(path), f"cannot be read as a Collada file: {exc}") from None
    obj = DaeMeshGeometry.__new__(DaeMeshGeometry)
    mg.ReferenceSceneElement.__init__(obj)
    obj.path, obj.material = None, None
    obj.intrinsic_transform = mg.tf.identity_matrix()
    obj.dae_raw = text
    obj.img_resources = {}
    images = root.find(f"{COLLADA_NS}library_images")
    for element in [] if images is None else images.iter():
        if not element.tag.endswith("init_from") or not (element.text or "").strip():
            continue
        name = element.text.strip()
        uri = _texture_uri(name, path, resolver)
        for key in {name, str(Path(name))}:
            obj.img_resources[key] = uri
    return obj


def _texture_uri(name: str, dae: Path, resolver: PackageResolver) -> str:
    """``name`` (an ``<init_from>`` of ``dae``) as a data URI, or the grey pixel."""
    local = file_uri_path(name)
    candidate = Path(local) if Path(local).is_absolute() else dae.parent / local
    try:
        found = resolver.confined(candidate, name)
        if not found.is_file():
            raise MeshLookupError(name, f"not found (looked for {found})")
        data = found.read_bytes()
    except MeshLookupError as exc:
        warnings.warn(f"{dae}: texture {exc}; drawn grey", MeshWarning, stacklevel=3)
        return GREY_PIXEL
    except OSError as exc:
        warnings.warn(f"{dae}: texture '{name}' cannot be read ({exc.strerror or exc}); drawn "
                      "grey", MeshWarning, stacklevel=3)
        return GREY_PIXEL
    mime = mimetypes.guess_type(found.name)[0] or "image/png"
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def triangle_mesh(path: str | Path, resolver: PackageResolver) -> Any:
    """A mesh file (STL, OBJ, PLY, GLB, ... any trimesh reads) as one indexed triangle mesh.

    Every mesh but Collada goes this way, so that the page receives the one geometry
    type it always accepts (positions, normals, indices): MeshCat's own OBJ loader
    throws on an OBJ whose groups differ in texture coordinates (the bullet3 Panda), and
    its STL loader on a damaged file. Texture coordinates and the file's materials are
    dropped; the URDF's colour is what MeshCat draws such a mesh with anyway. The files
    a mesh refers to (materials, glTF buffers) are read through ``resolver``: only from
    inside the robot's folders.

    Raises:
        MeshLookupError: trimesh cannot read it as triangles.
    """
    import trimesh

    try:
        loaded: Any = _trimesh_load(path, resolver)
        mesh = trimesh.Trimesh(np.asarray(loaded.vertices, dtype=float),
                               np.asarray(loaded.faces, dtype=np.int64), process=True)
        vertices = np.asarray(mesh.vertices, dtype=np.float32)
        faces = np.asarray(mesh.faces, dtype=np.uint32)
        normals = np.asarray(mesh.vertex_normals, dtype=np.float32)
    except Exception as exc:  # trimesh raises many kinds on files it cannot parse
        raise MeshLookupError(str(path), f"cannot be read as a mesh: {type(exc).__name__}: "
                                         f"{str(exc)[:200]}") from None
    if len(faces) == 0 or not np.all(np.isfinite(vertices)):
        raise MeshLookupError(str(path), "holds no finite triangles")
    return _mesh_class()(vertices, faces, normals)


@functools.cache
def _mesh_class() -> Any:
    import meshcat.geometry as mg

    class MeshWithNormals(mg.TriangularMeshGeometry):
        """MeshCat's indexed triangle mesh, with per-vertex normals for shading."""

        def __init__(self, vertices, faces, normals) -> None:
            super().__init__(vertices, faces)
            self.normals = normals

        def lower(self, object_data):
            data = super().lower(object_data)
            data["data"]["attributes"]["normal"] = mg.pack_numpy_array(self.normals.T)
            return data

    return MeshWithNormals


def mesh_bounds(obj: Any, path: str | Path, resolver: PackageResolver) -> np.ndarray | None:
    """Local bounding box (2, 3) [m] of a mesh object made here; None if unknown.

    A Collada file's is read by trimesh (if it can: it is only for framing the camera).
    """
    vertices = getattr(obj, "vertices", None)
    if vertices is None:
        try:
            vertices = _trimesh_load(path, resolver).vertices
        except Exception:  # noqa: BLE001 (no bounds is fine: the camera uses the joints)
            return None
    vertices = np.asarray(vertices, dtype=float)
    if vertices.ndim != 2 or len(vertices) == 0 or not np.all(np.isfinite(vertices)):
        return None
    return np.stack([vertices.min(axis=0), vertices.max(axis=0)])


def _trimesh_load(path: str | Path, resolver: PackageResolver) -> Any:
    """``trimesh.load`` of one file, reading what it refers to through ``resolver``."""
    import trimesh

    path = Path(path)
    with open(path, "rb") as fh:
        return trimesh.load(fh, file_type=path.suffix.lstrip(".").lower(), force="mesh",
                            resolver=_confined_resolver(path.parent, resolver))


def _confined_resolver(folder: Path, confine: PackageResolver) -> Any:
    """A trimesh resolver that reads only files inside the robot's folders."""
    import trimesh.resolvers

    class Confined(trimesh.resolvers.Resolver):
        def __init__(self, folder: Path) -> None:
            self.folder = folder

        def get(self, name: str) -> bytes:
            try:
                return confine.confined(self.folder / name.strip(), name).read_bytes()
            except MeshLookupError as exc:
                warnings.warn(f"{self.folder}: a mesh refers to {exc}; not read", MeshWarning,
                              stacklevel=2)
                raise FileNotFoundError(name) from None

        def keys(self):
            return iter(())

        def namespaced(self, namespace: str) -> Any:
            return Confined(self.folder / namespace)

        def write(self, name: str, data: Any) -> None:
            raise PermissionError(f"{name}: the viewer writes no mesh file")

    return Confined(folder)


def placeholder_object(size: float) -> tuple[Any, Any]:
    """(geometry, material) of a placeholder cube of side ``size`` [m], magenta."""
    import meshcat.geometry as mg

    return mg.Box([size, size, size]), mg.MeshPhongMaterial(color=0xFF00FF)

