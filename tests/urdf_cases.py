"""URDF test material: a 'zoo' robot exercising every feature of the chain extraction, URDF text
builders for malformed cases, and Pinocchio helpers (the independent reference)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from elgen.spec import spec_from_dict

# Every feature at once: a tilted fixed mount before the base (gravity must follow the base frame,
# not the world), unaligned revolute and prismatic axes, a fixed joint with mass in the middle of the
# chain, a continuous joint, an axis along -z, an off-chain fixed sensor and an off-chain revolute
# finger (locked at 0), a tool with mass after the tip, inertias with rotated inertial frames.
ZOO = """<?xml version="1.0"?>
<robot name="zoo">
  <link name="world"/>
  <joint name="mount" type="fixed">
    <parent link="world"/><child link="base_link"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.3 -0.2 0.5"/>
  </joint>
  <link name="base_link">
    <inertial><mass value="5"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base_link"/><child link="l1"/>
    <origin xyz="0 0 0.2" rpy="0.1 0.2 0.3"/>
    <axis xyz="0.3 -0.5 0.8"/>
    <limit lower="-2.5" upper="2.5" velocity="2" effort="50"/>
  </joint>
  <link name="l1">
    <inertial>
      <origin xyz="0.05 0.02 0.15" rpy="0.4 -0.3 1.1"/>
      <mass value="2.5"/>
      <inertia ixx="0.031" ixy="0.002" ixz="-0.001" iyy="0.027" iyz="0.003" izz="0.012"/>
    </inertial>
  </link>
  <joint name="sensor_mount" type="fixed">
    <parent link="l1"/><child link="sensor"/>
    <origin xyz="0.02 0.08 0.1" rpy="0 0.5 0"/>
  </joint>
  <link name="sensor">
    <inertial>
      <origin xyz="0.01 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.00015"/>
    </inertial>
  </link>
  <joint name="j2" type="prismatic">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0.1" rpy="-0.4 0.1 0"/>
    <axis xyz="0 0.6 0.8"/>
    <limit lower="-0.2" upper="0.4" velocity="0.5" effort="100"/>
  </joint>
  <link name="l2">
    <inertial>
      <origin xyz="0 0.1 -0.05" rpy="0.2 0 -0.3"/>
      <mass value="1.8"/>
      <inertia ixx="0.02" ixy="-0.001" ixz="0.0005" iyy="0.015" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="bracket" type="fixed">
    <parent link="l2"/><child link="l2b"/>
    <origin xyz="0.1 0.05 0" rpy="0 0.7 0.2"/>
  </joint>
  <link name="l2b">
    <inertial>
      <origin xyz="0.03 -0.02 0.04" rpy="0.1 0.2 0.3"/>
      <mass value="0.8"/>
      <inertia ixx="0.004" ixy="0.0002" ixz="0" iyy="0.003" iyz="-0.0001" izz="0.002"/>
    </inertial>
  </link>
  <joint name="j3" type="continuous">
    <parent link="l2b"/><child link="l3"/>
    <origin xyz="0 0 0.25" rpy="0.5 0 0.1"/>
    <axis xyz="1 0 0"/>
  </joint>
  <link name="l3">
    <inertial>
      <origin xyz="0.12 0.01 0" rpy="0 0 0"/>
      <mass value="1.1"/>
      <inertia ixx="0.002" ixy="0" ixz="0.0003" iyy="0.009" iyz="0" izz="0.008"/>
    </inertial>
  </link>
  <joint name="finger" type="revolute">
    <parent link="l3"/><child link="f1"/>
    <origin xyz="0.2 0.03 0" rpy="0 0 0.4"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" velocity="1" effort="5"/>
  </joint>
  <link name="f1">
    <inertial>
      <origin xyz="0.02 0 0.01" rpy="0.3 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0004"/>
    </inertial>
  </link>
  <joint name="j4" type="revolute">
    <parent link="l3"/><child link="l4"/>
    <origin xyz="0.25 0 0.02" rpy="0 -0.6 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-3" upper="3" velocity="3" effort="20"/>
  </joint>
  <link name="l4">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <joint name="tool_mount" type="fixed">
    <parent link="l4"/><child link="tool"/>
    <origin xyz="0 0.02 0.1" rpy="1.0 0 0"/>
  </joint>
  <link name="tool">
    <inertial>
      <origin xyz="0 0 0.03" rpy="0 0.2 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0006" ixy="0" ixz="0" iyy="0.0007" iyz="0" izz="0.0003"/>
    </inertial>
  </link>
</robot>
"""
ZOO_BASE, ZOO_TIP, ZOO_LOCKED = "base_link", "l4", ("finger",)


def link(name: str, mass: float = 1.0, xyz: str = "0 0 0.1", inertia: bool = True) -> str:
    body = '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>' if inertia else ""
    return (f'<link name="{name}"><inertial><origin xyz="{xyz}"/><mass value="{mass}"/>{body}'
            f'</inertial></link>')


def joint(name: str, parent: str, child: str, jtype: str = "revolute", xyz: str = "0 0 0.3",
          axis: str = "0 1 0") -> str:
    lim = '<limit lower="-3" upper="3" velocity="2" effort="10"/>' if jtype in ("revolute", "prismatic") else ""
    return (f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}"/><axis xyz="{axis}"/>{lim}</joint>')


def robot(*elements: str, name: str = "r") -> str:
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n  ' + "\n  ".join(elements) + "\n</robot>\n"


def three_link(**replace) -> str:
    """A valid 3-joint arm base -> l1 -> l2 -> l3; ``replace`` swaps named elements."""
    parts = {"base": '<link name="base"/>', "l1": link("l1"), "l2": link("l2"), "l3": link("l3"),
             "j1": joint("j1", "base", "l1", axis="0 0 1"), "j2": joint("j2", "l1", "l2"),
             "j3": joint("j3", "l2", "l3")}
    parts.update(replace)
    return robot(*[v for v in parts.values() if v])


LEADER_ONLY = {"laplacian": [[0, 0], [-1, 1]]}


def urdf_spec(path: Path, **agent):
    """A minimal in-memory spec (one follower) around a URDF agent."""
    return spec_from_dict({"agent": {"urdf": str(path), **agent}, "network": LEADER_ONLY})


# ---------------------------------------------------------------------------------------------
# Pinocchio (the reference)
def pinocchio_model(path: Path, gravity: float, base: str | None = None, locked=(), armature=None):
    """Pinocchio model of the URDF with ``locked`` joints fixed at 0 and gravity g0 along -z of the
    frame of link ``base`` (Pinocchio's gravity is expressed in the world = URDF root frame)."""
    import pinocchio as pin
    model = pin.buildModelFromUrdf(str(path))
    if locked:
        ids = [model.getJointId(n) for n in locked]
        model = pin.buildReducedModel(model, ids, pin.neutral(model))
    if armature is not None:
        model.armature = np.asarray(armature, float)   # crba adds it to the diagonal of M
    R = np.eye(3)
    if base is not None and model.existFrame(base):
        data = model.createData()
        pin.framesForwardKinematics(model, data, pin.neutral(model))
        R = data.oMf[model.getFrameId(base)].rotation
    model.gravity.linear = R @ np.array([0.0, 0.0, -gravity])
    return model


def pin_q(model, q: np.ndarray) -> np.ndarray:
    """Pinocchio configuration of joint angles q (a continuous joint is stored as cos, sin)."""
    out = []
    for j in range(1, model.njoints):
        jm = model.joints[j]
        val = q[jm.idx_v]
        out.extend([np.cos(val), np.sin(val)] if jm.nq == 2 else [val])
    return np.array(out)


def pin_params(model) -> np.ndarray:
    return np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])


def rel(a, b) -> float:
    """max |a - b| relative to max |b|."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = np.abs(b).max()
    return float(np.abs(a - b).max() / (scale if scale > 0 else 1.0))
