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
import mimetypes
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from ..exceptions import MeshWarning
from ..robot.packages import MeshLookupError, PackageResolver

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
    local = name[len("file://"):] if name.startswith("file://") else name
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


def placeholder_object(size: float) -> tuple[Any, Any]:
    """(geometry, material) of a placeholder cube of side ``size`` [m], magenta."""
    import meshcat.geometry as mg

    return mg.Box([size, size, size]), mg.MeshPhongMaterial(color=0xFF00FF)

