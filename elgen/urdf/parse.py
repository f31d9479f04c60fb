"""URDF reading: robot description XML into a tree of plain dataclasses (no dynamics here).

Parsed with defusedxml (no entity expansion, no external references, nothing evaluated). Every
error is a ``UrdfError`` naming the element (``link 'x'``, ``joint 'y'``) and what was expected.
Conventions (URDF specification, wiki.ros.org/urdf/XML): ``rpy`` is roll-pitch-yaw about the
fixed x, y, z axes, R = Rz(yaw) Ry(pitch) Rx(roll); the child link frame of a joint is the joint
frame; a missing ``<origin>`` is the identity, a missing ``<axis>`` is (1, 0, 0).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from defusedxml import DefusedXmlException
from defusedxml.ElementTree import parse as safe_parse

JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
XACRO_NS = "http://www.ros.org/wiki/xacro"


class UrdfError(ValueError):
    """Malformed or unsupported URDF. ``element`` names the offending link or joint (or None);
    ``argument`` is "base" or "tip" when that choice, not the file, is at fault; ``path`` the file."""

    def __init__(self, message: str, element: str | None = None, argument: str | None = None,
                 path: Path | None = None):
        self.reason, self.element, self.argument, self.path = message, element, argument, path
        super().__init__(message)

    def __str__(self) -> str:
        where = [f"URDF '{self.path}'"] if self.path is not None else []
        return ": ".join(where + ([self.element] if self.element else []) + [self.reason])


@dataclass(frozen=True)
class Inertial:
    mass: float
    xyz: np.ndarray        # centre of mass in the link frame
    rpy: np.ndarray        # orientation of the inertia frame in the link frame
    inertia: np.ndarray    # 3 x 3 about the centre of mass, in the inertia frame


@dataclass(frozen=True)
class Link:
    name: str
    inertial: Inertial | None   # None: massless (URDF: <inertial> is optional)


@dataclass(frozen=True)
class Joint:
    name: str
    type: str
    parent: str
    child: str
    xyz: np.ndarray        # origin of the child frame in the parent frame
    rpy: np.ndarray
    axis: np.ndarray       # unit vector in the joint (child) frame
    lower: float | None = None
    upper: float | None = None
    velocity: float | None = None
    mimic: str | None = None


@dataclass(frozen=True)
class Robot:
    name: str
    path: Path
    links: dict            # name -> Link, in file order
    joints: dict           # name -> Joint, in file order

    def parent_joint(self, link: str) -> Joint | None:
        return self._parents.get(link)

    def child_joints(self, link: str) -> list[Joint]:
        return self._children.get(link, [])

    def __post_init__(self):
        parents, children = {}, {}
        for j in self.joints.values():
            if j.child in parents:
                raise UrdfError(f"is the child of two joints, '{parents[j.child].name}' and '{j.name}': a URDF "
                                "describes a tree (closed kinematic loops are not supported)", f"link '{j.child}'")
            parents[j.child] = j
            children.setdefault(j.parent, []).append(j)
        object.__setattr__(self, "_parents", parents)
        object.__setattr__(self, "_children", children)

    @property
    def roots(self) -> list[str]:
        return [n for n in self.links if n not in self._parents]


def rpy_matrix(rpy) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (URDF fixed-axis roll-pitch-yaw)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


# ---------------------------------------------------------------------------------------------
def _floats(el: ET.Element, attr: str, n: int, where: str, default=None) -> np.ndarray | None:
    text = el.get(attr)
    if text is None:
        if default is None:
            raise UrdfError(f"<{el.tag}> needs the attribute {attr}=\"...\" ({n} numbers)", where)
        return np.array(default, dtype=float)
    parts = text.split()
    try:
        vals = [float(v) for v in parts]
    except ValueError:
        raise UrdfError(f"<{el.tag} {attr}=\"{text}\">: expected {n} numbers separated by spaces", where) from None
    if len(vals) != n:
        raise UrdfError(f"<{el.tag} {attr}=\"{text}\">: expected {n} numbers, got {len(vals)}", where)
    if not all(math.isfinite(v) for v in vals):
        raise UrdfError(f"<{el.tag} {attr}=\"{text}\">: expected finite numbers", where)
    return np.array(vals, dtype=float)


def _scalar(el: ET.Element, attr: str, where: str, required: bool = True) -> float | None:
    if el.get(attr) is None and not required:
        return None
    return float(_floats(el, attr, 1, where)[0])


def _origin(el: ET.Element, where: str) -> tuple[np.ndarray, np.ndarray]:
    o = el.find("origin")
    if o is None:
        return np.zeros(3), np.zeros(3)
    return _floats(o, "xyz", 3, where, (0, 0, 0)), _floats(o, "rpy", 3, where, (0, 0, 0))


def _inertial(el: ET.Element, where: str) -> Inertial | None:
    inr = el.find("inertial")
    if inr is None:
        return None
    m_el, i_el = inr.find("mass"), inr.find("inertia")
    if m_el is None:
        raise UrdfError("<inertial> has no <mass value=\"...\"/>", where)
    if i_el is None:
        raise UrdfError("<inertial> has no <inertia ixx=\"...\" ixy=\"...\" ixz=\"...\" iyy=\"...\" iyz=\"...\" "
                        "izz=\"...\"/> (missing inertia)", where)
    mass = _scalar(m_el, "value", where)
    if mass < 0:
        raise UrdfError(f"negative mass {mass:g}", where)
    c = {k: _scalar(i_el, k, where) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    inertia = np.array([[c["ixx"], c["ixy"], c["ixz"]], [c["ixy"], c["iyy"], c["iyz"]],
                        [c["ixz"], c["iyz"], c["izz"]]])
    lam = np.linalg.eigvalsh(inertia)
    if lam[0] < -1e-12 * max(1.0, abs(lam[-1])):
        raise UrdfError(f"the inertia tensor is not positive semidefinite (eigenvalues {np.round(lam, 9).tolist()})",
                        where)
    xyz, rpy = _origin(inr, where)
    return Inertial(mass=mass, xyz=xyz, rpy=rpy, inertia=inertia)


def _joint(el: ET.Element, links: dict) -> Joint:
    name = el.get("name")
    if not name:
        raise UrdfError("a <joint> has no name attribute")
    where = f"joint '{name}'"
    jtype = el.get("type")
    if jtype not in JOINT_TYPES:
        raise UrdfError(f"unknown joint type {jtype!r} (URDF joint types: {', '.join(JOINT_TYPES)})", where)
    ends = {}
    for tag in ("parent", "child"):
        e = el.find(tag)
        if e is None or not e.get("link"):
            raise UrdfError(f"needs <{tag} link=\"...\"/>", where)
        if e.get("link") not in links:
            raise UrdfError(f"<{tag} link=\"{e.get('link')}\"/> names a link that is not defined", where)
        ends[tag] = e.get("link")
    if ends["parent"] == ends["child"]:
        raise UrdfError(f"parent and child are the same link '{ends['parent']}' (a loop)", where)
    xyz, rpy = _origin(el, where)
    axis = np.array([1.0, 0.0, 0.0])
    ax = el.find("axis")
    if ax is not None:
        axis = _floats(ax, "xyz", 3, where, (1, 0, 0))
    if jtype in ("revolute", "continuous", "prismatic"):
        norm = np.linalg.norm(axis)
        if norm < 1e-12:
            raise UrdfError("<axis xyz=\"0 0 0\"> is not a direction", where)
        axis = axis / norm
    lower = upper = velocity = None
    lim = el.find("limit")
    if lim is not None:
        lower, upper = _scalar(lim, "lower", where, False), _scalar(lim, "upper", where, False)
        velocity = _scalar(lim, "velocity", where, False)
    mimic = el.find("mimic")
    return Joint(name=name, type=jtype, parent=ends["parent"], child=ends["child"], xyz=xyz, rpy=rpy, axis=axis,
                 lower=lower, upper=upper, velocity=velocity,
                 mimic=None if mimic is None else (mimic.get("joint") or "?"))


def parse_urdf(path: str | Path) -> Robot:
    """Read a URDF file. Raises UrdfError for a missing file, bad XML or a malformed element."""
    path = Path(path)
    try:
        return _parse(path)
    except UrdfError as exc:
        exc.path = path
        raise


def _parse(path: Path) -> Robot:
    if not path.is_file():
        raise UrdfError("the file does not exist" if not path.exists() else "this is not a file")
    try:
        root = safe_parse(str(path)).getroot()
    except ET.ParseError as exc:
        raise UrdfError(f"not well-formed XML: {exc}") from None
    except DefusedXmlException as exc:
        raise UrdfError(f"forbidden XML construct ({type(exc).__name__}: entity declarations and external "
                        "references are not read)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UrdfError(f"cannot read the file: {exc}") from None
    if root.tag.startswith("{" + XACRO_NS + "}") or any(str(t.tag).startswith("{" + XACRO_NS) for t in root.iter()):
        raise UrdfError("this is a xacro file: expand it first (xacro robot.urdf.xacro > robot.urdf)")
    if root.tag != "robot":
        raise UrdfError(f"the root element is <{root.tag}>, expected <robot>")
    links: dict = {}
    for el in root.findall("link"):
        name = el.get("name")
        if not name:
            raise UrdfError("a <link> has no name attribute")
        if name in links:
            raise UrdfError("is defined twice", f"link '{name}'")
        links[name] = Link(name=name, inertial=_inertial(el, f"link '{name}'"))
    if not links:
        raise UrdfError("the file defines no <link>")
    joints: dict = {}
    for el in root.findall("joint"):
        j = _joint(el, links)
        if j.name in joints:
            raise UrdfError("is defined twice", f"joint '{j.name}'")
        joints[j.name] = j
    return Robot(name=root.get("name") or path.stem, path=path, links=links, joints=joints)
