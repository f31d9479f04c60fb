"""The serial chain between two links of a URDF tree, as moving bodies with standard inertial parameters.

A *body* is everything rigidly attached to the child link of one revolute/prismatic joint of the
chain: links reached through fixed joints are merged into it, and so are branches off the chain
(their moving joints locked at position 0, as Pinocchio's ``buildReducedModel`` does). Fixed
joints on the chain between two moving joints are folded into the next joint's origin.

Each body carries the standard parameters in its own frame (the child link's frame, which is the
joint frame), ordered as Pinocchio's ``Inertia.toDynamicParameters``:
    π = [m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz],  I = I_C + m (cᵀc 1 − c cᵀ)
(inertia about the frame origin, parallel-axis theorem), so that M, C, g are linear in π.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .parse import Robot, UrdfError, rpy_matrix

PARAMS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
MOVING = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class Body:
    joint: str              # the moving joint whose child this body is
    kind: str               # "revolute" (also URDF continuous) | "prismatic"
    continuous: bool
    link: str               # the joint's child link: the body frame
    R0: np.ndarray          # fixed rotation, previous body (or base) frame -> joint frame at q = 0
    p0: np.ndarray          # fixed translation, in the previous body (or base) frame
    axis: np.ndarray        # unit axis in the joint frame
    params: np.ndarray      # (10,) standard parameters π in the body frame
    links: tuple            # links merged into this body (its own link first)
    locked: tuple           # off-chain moving joints locked at 0 inside this body
    lower: float | None
    upper: float | None
    velocity: float | None


@dataclass(frozen=True)
class SerialChain:
    robot: str
    base: str
    tip: str
    bodies: tuple

    @property
    def dof(self) -> int:
        return len(self.bodies)

    @property
    def joints(self) -> tuple:
        return tuple(b.joint for b in self.bodies)

    @property
    def params(self) -> np.ndarray:
        """All bodies' π stacked: (10 · dof,)."""
        return np.concatenate([b.params for b in self.bodies]) if self.bodies else np.zeros(0)


def _origin(j) -> tuple[np.ndarray, np.ndarray]:
    return rpy_matrix(j.rpy), np.asarray(j.xyz, float)


def _standard(link, R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """π of one link whose frame sits at (R, p) in the body frame."""
    inr = link.inertial
    if inr is None:
        return np.zeros(10)
    m = inr.mass
    c = p + R @ inr.xyz
    Ri = R @ rpy_matrix(inr.rpy)
    Ic = Ri @ inr.inertia @ Ri.T
    Io = Ic + m * (c @ c * np.eye(3) - np.outer(c, c))   # parallel-axis theorem
    return np.array([m, *(m * c), Io[0, 0], Io[0, 1], Io[1, 1], Io[0, 2], Io[1, 2], Io[2, 2]])


def _require_link(robot: Robot, role: str, name: str) -> None:
    if name not in robot.links:
        names = list(robot.links)
        close = ", ".join(names[:12]) + (", ..." if len(names) > 12 else "")
        raise UrdfError(f"the {role} link '{name}' is not defined in the URDF (links: {close})", argument=role)


def chain_path(robot: Robot, base: str, tip: str) -> list:
    """Joints from base down to tip. Errors name the link or joint that breaks the chain."""
    _require_link(robot, "base", base)
    _require_link(robot, "tip", tip)
    if base == tip:
        raise UrdfError(f"base and tip are the same link '{base}': there are no joints between them", argument="tip")
    path, seen, link = [], [tip], tip
    while link != base:
        j = robot.parent_joint(link)
        if j is None:
            up = " -> ".join(seen)
            raise UrdfError(f"the tip link '{tip}' is not below the base link '{base}' (going up from the tip: "
                            f"{up}, which is a root)", argument="tip")
        path.append(j)
        link = j.parent
        if link in seen:
            raise UrdfError(f"the joints form a loop through link '{link}': " + " -> ".join(seen + [link]),
                            f"joint '{j.name}'")
        seen.append(link)
    return path[::-1]


def extract_chain(robot: Robot, base: str | None = None, tip: str | None = None) -> SerialChain:
    """The serial chain from ``base`` (default: the root link) to ``tip`` (default: the end of the only
    chain of moving joints below base)."""
    try:
        return _extract(robot, base, tip)
    except UrdfError as exc:
        exc.path = robot.path
        raise


def _extract(robot: Robot, base: str | None, tip: str | None) -> SerialChain:
    if base is None:
        roots = robot.roots
        if len(roots) != 1:
            what = "no link is a root: the joints form a loop" if not roots else f"several roots {roots}"
            raise UrdfError(f"cannot choose the base link ({what}); give 'base'", argument="base")
        base = roots[0]
    _require_link(robot, "base", base)
    if tip is None:
        tip = _default_tip(robot, base)
    path = chain_path(robot, base, tip)
    moving = [j for j in path if j.type in MOVING]
    for j in path:
        if j.type in ("floating", "planar"):
            raise UrdfError(f"type '{j.type}' on the chain {base} -> {tip} is not supported (revolute, continuous, "
                            "prismatic and fixed are)", f"joint '{j.name}'")
        if j.mimic is not None and j.type in MOVING:
            raise UrdfError(f"mimics joint '{j.mimic}': coupled (mimic) joints are not supported", f"joint '{j.name}'")
    if not moving:
        raise UrdfError(f"no revolute, continuous or prismatic joint between '{base}' and '{tip}' (only fixed "
                        "joints)", argument="tip")
    moving_names = {j.name for j in moving}

    visited = {base}
    bodies = []
    R_acc, p_acc = np.eye(3), np.zeros(3)   # previous body frame -> current point of the path
    for j in path:
        R, p = _origin(j)
        R_j, p_j = R_acc @ R, p_acc + R_acc @ p
        if j.type == "fixed":
            R_acc, p_acc = R_j, p_j
            continue
        R_acc, p_acc = np.eye(3), np.zeros(3)
        params, links, locked = _rigid_subtree(robot, j, moving_names, visited)
        bodies.append(Body(joint=j.name, kind="prismatic" if j.type == "prismatic" else "revolute",
                           continuous=j.type == "continuous", link=j.child, R0=R_j, p0=p_j, axis=j.axis,
                           params=params, links=tuple(links), locked=tuple(locked),
                           lower=j.lower, upper=j.upper, velocity=j.velocity))
    return SerialChain(robot=robot.name, base=base, tip=tip, bodies=tuple(bodies))


def _rigid_subtree(robot: Robot, joint, moving_names: set, visited: set):
    """Standard parameters of the links rigidly attached to ``joint``'s child (stopping at the next moving
    joint of the chain)."""
    total = np.zeros(10)
    links, locked = [], []
    stack = [(joint.child, np.eye(3), np.zeros(3), joint)]
    while stack:
        name, R, p, via = stack.pop()
        if name in visited:
            raise UrdfError(f"closes a loop: link '{name}' is reached twice", f"joint '{via.name}'")
        visited.add(name)
        links.append(name)
        total += _standard(robot.links[name], R, p)
        for c in reversed(robot.child_joints(name)):
            if c.name in moving_names:
                continue   # the next body of the chain
            if c.type in ("floating", "planar"):
                raise UrdfError(f"type '{c.type}' below the chain cannot be locked (only revolute, continuous, "
                                "prismatic and fixed joints are supported)", f"joint '{c.name}'")
            if c.type in MOVING:
                locked.append(c.name)
            Rc, pc = _origin(c)
            stack.append((c.child, R @ Rc, p + R @ pc, c))
    return total, links, locked


def _default_tip(robot: Robot, base: str) -> str:
    """The child of the last moving joint below base, when the moving joints form a single chain."""
    tip, link, seen = None, base, {base}
    while True:
        frontier, moving = [link], []
        while frontier:   # rigid neighbourhood of `link`: follow fixed joints, collect moving ones
            name = frontier.pop()
            for c in robot.child_joints(name):
                if c.child in seen:
                    raise UrdfError(f"closes a loop: link '{c.child}' is reached twice", f"joint '{c.name}'")
                seen.add(c.child)
                if c.type in MOVING:
                    moving.append(c)
                else:
                    frontier.append(c.child)
        if not moving:
            break
        if len(moving) > 1:
            names = ", ".join(f"'{c.name}'" for c in moving)
            raise UrdfError(f"the tree below '{link}' branches into moving joints {names}: give 'tip' "
                            "(the last link of the chain)", argument="tip")
        tip = link = moving[0].child
    if tip is None:
        raise UrdfError(f"no revolute, continuous or prismatic joint below the base link '{base}'", argument="base")
    return tip
