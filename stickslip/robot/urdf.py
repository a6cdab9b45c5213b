"""Reading a URDF file: checked, prepared for Pinocchio, built with urdfdom's own message.

:func:`prepared_urdf` parses the XML and checks what a fixed-base arm needs before
Pinocchio sees it, naming the element at fault: unique link and joint names, each
joint's type and its ``<parent>``/``<child>`` links, finite numbers in ``<origin>``,
``<axis>`` (non-zero), ``<limit>``, ``<dynamics>`` (friction and damping >= 0) and
``<inertial>`` (mass >= 0, a positive semi-definite inertia). Continuous joints become
unbounded revolute ones, so that ``q`` is always an angle and ``nq == nv``. A xacro file
is refused with the command that expands it, an MJCF file with the key that loads it;
XML prefixes used without a declaration (``gazebo:``) are declared, with a warning.
``<mimic>`` couplings are returned, for :func:`~.joints.reduce_model` to apply.

:func:`build_model` runs ``pinocchio.buildModelFromXML``. urdfdom reports the reason of
a failure on the process's stderr (file descriptor 2), not in the exception, and it
sometimes prints an error and builds a wrong model anyway (an unparsable ``<mass>``
becomes a mass of 0); both are caught here and turned into :class:`URDFError`
carrying urdfdom's words.

yourdfpy is not used for the checks: its ``validate()`` accepts a joint whose parent
link does not exist and negative masses, and its parse errors do not name the element.
"""

from __future__ import annotations

import math
import os
import re
import sys
import tempfile
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import StickslipWarning, URDFError, URDFNotFoundError, clip
from .joints import Mimic


def _clip(text: str) -> str:
    return clip(text, 240)  # long values in this module's messages

ONE_DOF = ("revolute", "continuous", "prismatic")
JOINT_TYPES = ONE_DOF + ("fixed", "floating", "planar")
MAX_LENGTH = 1e6  # [m] largest |x|, |y|, |z| of an origin or axis
XACRO_NS = "{http://www.ros.org/wiki/xacro}"


@dataclass(frozen=True)
class PreparedURDF:
    """A checked URDF, ready for Pinocchio.

    Attributes:
        xml: the file's XML with continuous joints made revolute (and, with
            ``fixed_base``, a floating root joint made fixed).
        continuous: names of the joints that were continuous (no position limits).
        mimics: the ``<mimic>`` couplings, applied after the model is built.
        floating: the name of a ``floating`` joint the file has, else None.
    """

    xml: str
    continuous: frozenset[str]
    mimics: tuple[Mimic, ...]
    floating: str | None


def prepared_urdf(path: Path, fixed_base: bool = False) -> PreparedURDF:
    """Read and check a URDF; return its XML with continuous joints made revolute.

    Args:
        path: the URDF file.
        fixed_base: a ``floating`` joint becomes ``fixed`` (the scenario's
            ``fixed_base = true``); without it, a floating joint is an error.
    """
    if path.is_dir():
        raise URDFNotFoundError(f"URDF path is a folder, not a file: {path}")
    if not path.is_file():
        raise URDFNotFoundError(f"URDF file not found: {path}")
    if path.name.lower().endswith(".xacro"):
        raise URDFError(xacro_message(path))
    try:
        text = path.read_text(encoding="utf-8-sig", errors="replace")
    except OSError as exc:
        raise URDFError(f"{path}: cannot read: {exc.strerror or exc}") from None
    root = _parse(text, path)
    if root.tag == "mujoco":
        raise URDFError(f"{path} is an MJCF (MuJoCo) file, not a URDF: load it with "
                        f"[robot] mjcf = \"{path.name}\"")
    if root.tag != "robot":
        raise URDFError(f"{path}: the root element is <{root.tag}>, a URDF needs <robot>")
    if any(e.tag.startswith(XACRO_NS) or any(k.startswith(XACRO_NS) for k in e.attrib)
           for e in root.iter()):
        raise URDFError(xacro_message(path))
    floating = next((j.get("name") for j in root.findall("joint")
                     if j.get("type") == "floating"), None)
    if floating is not None and not fixed_base:
        raise URDFError(f"{path}: joint '{floating}' is a floating joint: a floating-base "
                        f"robot; stickslip simulates fixed-base arms. Set [robot] fixed_base "
                        f"= true to nail it to the world on purpose")
    continuous = set()
    for joint in root.findall("joint"):
        if joint.get("type") == "floating":
            joint.set("type", "fixed")
        if joint.get("type") == "continuous":
            continuous.add(joint.get("name"))
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = ET.SubElement(joint, "limit", effort="1e6", velocity="1e6")
            limit.set("lower", "-1e6")
            limit.set("upper", "1e6")
    _check(root, path)
    return PreparedURDF(ET.tostring(root, encoding="unicode"), frozenset(continuous),
                        _mimics(root, path), floating)


def xacro_message(path: Path) -> str:
    """The refusal of a xacro file, with the command that expands it."""
    out = path.name[:-len(".xacro")] if path.name.lower().endswith(".xacro") else path.stem
    out = out if out.lower().endswith(".urdf") else out + ".urdf"
    return (f"{path} is a xacro file (a URDF template with macros), not a URDF: expand it "
            f"first with `xacro {path.name} > {out}` (pip install xacro, or ROS's xacro) and "
            f"load {out}")


def _parse(text: str, path: Path) -> ET.Element:
    """The XML root; prefixes used without a declaration (``gazebo:``) are declared."""
    try:
        return ET.fromstring(text)
    except ET.ParseError as exc:
        if "xacro:" in text:
            raise URDFError(xacro_message(path)) from None
        if "unbound prefix" not in str(exc):
            raise URDFError(f"{path}: not valid XML: {exc}") from None
    declared = set(re.findall(r"xmlns:([\w.-]+)\s*=", text))
    used = set(re.findall(r"</?([A-Za-z_][\w.-]*):[\w.-]+", text))
    used |= set(re.findall(r"\s([A-Za-z_][\w.-]*):[\w.-]+\s*=", text)) - {"xmlns", "xml"}
    missing = sorted(used - declared)
    declarations = "".join(f' xmlns:{p}="urn:stickslip:undeclared:{p}"' for p in missing)
    fixed = re.sub(r"<robot\b", "<robot" + declarations, text, count=1)
    try:
        root = ET.fromstring(fixed)
    except ET.ParseError as exc:
        raise URDFError(f"{path}: not valid XML: {exc}") from None
    warnings.warn(f"{path}: XML prefix(es) {', '.join(p + ':' for p in missing)} used without "
                  "a namespace declaration; declared them to read the file (URDF parsers "
                  "ignore such elements)", StickslipWarning, stacklevel=4)
    return root


def _mimics(root: ET.Element, path: Path) -> tuple[Mimic, ...]:
    out = []
    names = {j.get("name"): j.get("type") for j in root.findall("joint")}
    for joint in root.findall("joint"):
        element = joint.find("mimic")
        if element is None or joint.get("type") == "fixed":  # a fixed joint follows nothing
            continue
        where = f"{path}: joint '{joint.get('name')}'"
        leader = element.get("joint")
        if leader not in names:
            raise URDFError(f"{where}: <mimic joint=\"{leader}\"> names no joint of the file")
        if names[leader] == "fixed":
            raise URDFError(f"{where} mimics the fixed joint '{leader}'; make it fixed too, or "
                            "lock it with [robot] lock")
        values = _numbers(element, ("multiplier", "offset"), where)
        out.append(Mimic(joint.get("name"), leader, values.get("multiplier", 1.0),
                         values.get("offset", 0.0)))
    return tuple(out)


def build_model(xml: str, path: Path) -> pin.Model:
    """``pinocchio.buildModelFromXML`` with urdfdom's stderr report turned into the error."""
    model, error, report = None, None, ""
    try:
        with _captured_stderr() as read:
            try:
                model = pin.buildModelFromXML(xml)
            except Exception as exc:  # Pinocchio raises ValueError or RuntimeError
                error = exc
            report = read()
    except OSError:  # no file descriptor 2 to redirect: build without capturing
        model = pin.buildModelFromXML(xml)
    said = "; ".join(line.split("Error:", 1)[1].strip() for line in report.splitlines()
                     if line.lstrip().startswith("Error:"))
    if error is not None or said:
        reason = said or str(error).strip().replace("\n", " ")
        raise URDFError(f"{path}: Pinocchio could not build a model: {_clip(reason)}")
    return model


# ------------------------------------------------------------------ checks
def _check(root: ET.Element, path: Path) -> None:
    links = _names(root, "link", path)
    _names(root, "joint", path)
    for link in root.findall("link"):
        _check_inertial(link, path)
    for joint in root.findall("joint"):
        where = f"{path}: joint '{joint.get('name')}'"
        kind = joint.get("type")
        if kind not in JOINT_TYPES:
            raise URDFError(f"{where} has type {kind!r}; a URDF joint is one of "
                            f"{', '.join(JOINT_TYPES)}")
        if kind not in ONE_DOF + ("fixed",):
            raise URDFError(f"{where} has type '{kind}'; stickslip simulates fixed-base arms "
                            "with revolute, continuous or prismatic joints")
        for tag in ("parent", "child"):
            element = joint.find(tag)
            name = None if element is None else element.get("link")
            if not name:
                raise URDFError(f"{where} has no <{tag} link=\"...\"/>")
            if name not in links:
                raise URDFError(f"{where}: its {tag} link '{name}' is not defined in the file")
        _vector(joint.find("origin"), ("xyz", "rpy"), where)
        if kind != "fixed":
            axis = _vector(joint.find("axis"), ("xyz",), where).get("xyz")
            if axis is not None and not np.any(axis):
                raise URDFError(f"{where}: <axis xyz=\"0 0 0\"> has no direction")
        _numbers(joint.find("limit"), ("lower", "upper", "effort", "velocity"), where)
        dynamics = _numbers(joint.find("dynamics"), ("friction", "damping"), where)
        for name, value in dynamics.items():
            if value < 0:
                raise URDFError(f"{where}: <dynamics {name}=\"{value:g}\"> must be >= 0")
    _check_tree(root, path)


def _check_tree(root: ET.Element, path: Path) -> None:
    """Each link is the child of one joint at most, and no chain of joints loops back."""
    parent_of: dict[str, tuple[str, str]] = {}  # child link -> (joint, parent link)
    for joint in root.findall("joint"):
        child, parent = joint.find("child").get("link"), joint.find("parent").get("link")
        if child in parent_of:
            raise URDFError(f"{path}: link '{child}' is the child of two joints, "
                            f"'{parent_of[child][0]}' and '{joint.get('name')}' (a closed "
                            "kinematic loop; a URDF describes a tree)")
        parent_of[child] = (joint.get("name"), parent)
    for start in parent_of:
        seen, link = [start], start
        while link in parent_of:
            link = parent_of[link][1]
            if link in seen:
                loop = " -> ".join(seen[seen.index(link):] + [link])
                raise URDFError(f"{path}: the joints form a loop through the links {loop} "
                                "(a URDF describes a tree)")
            seen.append(link)


def _names(root: ET.Element, tag: str, path: Path) -> set[str]:
    seen: set[str] = set()
    for element in root.findall(tag):
        name = element.get("name")
        if not name:
            raise URDFError(f"{path}: a <{tag}> has no name")
        if name in seen:
            raise URDFError(f"{path}: two <{tag}> elements are named '{name}'")
        seen.add(name)
    return seen


def _check_inertial(link: ET.Element, path: Path) -> None:
    inertial = link.find("inertial")
    if inertial is None:
        return
    where = f"{path}: link '{link.get('name')}'"
    _vector(inertial.find("origin"), ("xyz", "rpy"), where)
    mass = inertial.find("mass")
    if mass is None:
        raise URDFError(f"{where}: <inertial> has no <mass value=\"...\"/>")
    value = _numbers(mass, ("value",), where, required=True)["value"]
    if value < 0:
        raise URDFError(f"{where}: <mass value=\"{value:g}\"> must be >= 0")
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    element = inertial.find("inertia")
    if element is None:
        raise URDFError(f"{where}: <inertial> has no <inertia {' '.join(keys)}/>")
    i = _numbers(element, keys, where, required=True)
    matrix = np.array([[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]],
                       [i["ixz"], i["iyz"], i["izz"]]])
    lowest = float(np.linalg.eigvalsh(matrix)[0])
    if lowest < -1e-9 * (1.0 + float(np.abs(matrix).max())):
        raise URDFError(f"{where}: the <inertia> matrix is not positive semi-definite "
                        f"(smallest eigenvalue {lowest:.3g} kg·m²)")


def _numbers(element: ET.Element | None, attributes: tuple[str, ...], where: str,
             required: bool = False) -> dict[str, float]:
    """The attributes of ``element`` that are present, as finite floats."""
    if element is None:
        return {}
    out = {}
    for name in attributes:
        text = element.get(name)
        if text is None:
            if required:
                raise URDFError(f"{where}: <{element.tag}> has no '{name}' attribute")
            continue
        try:
            value = float(text)
        except ValueError:
            raise URDFError(f"{where}: <{element.tag} {name}=\"{text}\"> is not a number") \
                from None
        if not math.isfinite(value):
            raise URDFError(f"{where}: <{element.tag} {name}=\"{text}\"> must be finite")
        out[name] = value
    return out


def _vector(element: ET.Element | None, attributes: tuple[str, ...],
            where: str) -> dict[str, np.ndarray]:
    """Three finite numbers in each of the attributes of ``element`` that are present."""
    if element is None:
        return {}
    out = {}
    for name in attributes:
        text = element.get(name)
        if text is None:
            continue
        try:
            values = [float(x) for x in text.split()]
        except ValueError:
            values = []
        if len(values) != 3 or not all(math.isfinite(x) for x in values):
            raise URDFError(f"{where}: <{element.tag} {name}=\"{text}\"> must be three finite "
                            "numbers")
        if name == "xyz" and max(abs(x) for x in values) > MAX_LENGTH:
            raise URDFError(f"{where}: <{element.tag} xyz=\"{text}\"> is beyond "
                            f"{MAX_LENGTH:g} m (lengths this large overflow the dynamics)")
        out[name] = np.array(values)
    return out




class _captured_stderr:
    """Redirect file descriptor 2 (C++ output included) to a temporary file."""

    def __enter__(self):
        sys.stderr.flush()
        self._tmp = tempfile.TemporaryFile()
        self._saved = os.dup(2)
        os.dup2(self._tmp.fileno(), 2)
        return self._read

    def _read(self) -> str:
        self._tmp.flush()
        self._tmp.seek(0)
        return self._tmp.read().decode("utf-8", errors="replace")

    def __exit__(self, *exc) -> None:
        os.dup2(self._saved, 2)
        os.close(self._saved)
        self._tmp.close()
