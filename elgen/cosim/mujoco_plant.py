"""MuJoCo as the plant: the spec's URDF followers as one MuJoCo model (one kinematic tree per follower).

The model is built with MuJoCo's model-editing API (``MjSpec``) from the serial chain elgen reads from
the URDF (elgen/urdf/chain.py), so it carries exactly the chain elgen's own model has: links above
``base`` are ground, fixed joints and off-chain branches are merged into their moving body, and each
follower gets its own standard inertial parameters and armature (``[agent] parameters`` may differ per
follower). Per body: joint frame (R0, p0) in the parent body, hinge (revolute, continuous) or slide
(prismatic) about its axis, mass m, centre of mass c = (m c)/m and the inertia about the centre of
mass I_C = I_O − m (cᵀc 1 − c cᵀ). Gravity g0 along −z of the base frame (the world frame here),
MuJoCo's RK4 integrator at the spec's step h, every constraint (contacts, joint limits) switched off:
the plant is the free Euler-Lagrange system M(q) q̈ + C q̇ + g = τ that the paper and elgen model.

MuJoCo refuses bodies with zero mass or inertia ("mass and inertia of moving bodies must be larger than
mjMINVAL"), which the paper's point-mass links have: such a body gets ``regularize`` kg m² added to
each principal inertia about its centre of mass (and, if massless, ``regularize`` kg of mass); the
change of M this causes is measured and reported (``inertia_regularization`` in the run summary).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import SpecError

DEFAULT_REGULARIZE = 1e-9      # kg m²; MuJoCo's mjMINVAL is 1e-15


def require_mujoco():
    try:
        import mujoco
    except ImportError:
        raise SpecError("--plant mujoco needs the mujoco package: pip install mujoco (or elgen[mujoco])") from None
    return mujoco


@dataclass
class MujocoPlant:
    model: object
    data: object
    n: int
    p: int
    regularized: list = field(default_factory=list)   # (follower, body, joint, what) of each regularised body
    xml: str = ""                                      # the MJCF text it was compiled from (plant.xml)

    @property
    def q(self) -> np.ndarray:
        return self.data.qpos.reshape(self.n, self.p)

    @property
    def dq(self) -> np.ndarray:
        return self.data.qvel.reshape(self.n, self.p)

    def mass_matrix(self, i: int) -> np.ndarray:
        """Follower i's (0-based) M(q) from MuJoCo at the current state (after mj_forward)."""
        import mujoco
        full = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, full)
        s = slice(i * self.p, (i + 1) * self.p)
        return full[s, s]


def _body_inertia(pi: np.ndarray, eps: float) -> tuple[float, np.ndarray, np.ndarray, list]:
    """(mass, centre of mass, I about the centre of mass) of the standard parameters π, regularised."""
    m, mc = float(pi[0]), np.asarray(pi[1:4], float)
    Ixx, Ixy, Iyy, Ixz, Iyz, Izz = (float(v) for v in pi[4:10])
    Io = np.array([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])
    notes = []
    if m <= 0.0:
        c = np.zeros(3)
        Ic = Io.copy()
        m = eps
        notes.append(f"mass 0 -> {eps:g} kg")
    else:
        c = mc / m
        Ic = Io - m * (c @ c * np.eye(3) - np.outer(c, c))      # parallel-axis theorem, back to the COM
    w = np.linalg.eigvalsh(0.5 * (Ic + Ic.T))
    if w.min() < eps:
        Ic = Ic + eps * np.eye(3)
        notes.append(f"inertia about the centre of mass + {eps:g} kg m² I (smallest principal value {w.min():.3g})")
    return m, c, Ic, notes


def _num(v) -> str:
    """A double as MJCF text that parses back to the same double (repr: shortest round-trip form)."""
    return repr(float(v))


def _nums(vs) -> str:
    return " ".join(_num(v) for v in np.asarray(vs, float).reshape(-1))


def plant_mjcf(spec, h: float, regularize: float = DEFAULT_REGULARIZE) -> tuple[str, list]:
    """The spec's followers as MJCF text (every number written so that it parses back exactly), and the
    regularisation notes. This text is the model that runs (``build_plant`` compiles it) and the run
    folder's plant.xml."""
    mujoco = require_mujoco()
    from xml.sax.saxutils import quoteattr
    from ..spec.urdf_agent import UrdfAgentSpec
    for g in spec.groups:
        if not isinstance(g.agent_spec, UrdfAgentSpec):
            raise SpecError("--plant mujoco runs agents given by a URDF; this spec's agent is written with expressions "
                            "(give [agent] urdf = \"...\", base, tip)", file=spec.path, key=g.key)
    gravities = {float(g.agent_spec.gravity) for g in spec.groups}
    if len(gravities) > 1:
        raise SpecError(f"MuJoCo has one gravity for the whole model; the follower groups have {sorted(gravities)}",
                        file=spec.path, key="followers")
    lines = [f"<mujoco model={quoteattr('elgen_' + spec.name)}>",
             "  <!-- written by elgen (elgen cosim --plant mujoco): one kinematic tree per follower, the serial chain",
             "       elgen reads from the URDF, each follower's own inertial parameters and armature; RK4 at the spec's",
             "       step, contacts and joint limits off. Open it with `python -m mujoco.viewer --mjcf plant.xml`. -->",
             '  <compiler angle="radian" autolimits="false"/>',
             f'  <option timestep="{_num(h)}" integrator="RK4" gravity="0 0 {_num(-gravities.pop())}">',
             '    <flag constraint="disable" contact="disable"/>', "  </option>", "  <worldbody>"]
    notes = []
    for i in range(spec.n):
        g = spec.groups[int(spec.group_of[i])]
        model, row = spec.follower_model(i)
        chain, names = g.agent_spec.chain, list(model.param_names)
        depth = 2
        for k, body in enumerate(chain.bodies):
            pi = row[10 * k:10 * (k + 1)]
            m, c, Ic, why = _body_inertia(pi, regularize)
            for w in why:
                notes.append({"follower": i + 1, "body": body.link, "joint": body.joint, "change": w})
            quat = np.zeros(4)
            mujoco.mju_mat2Quat(quat, np.ascontiguousarray(body.R0, float).reshape(-1))
            jt = "slide" if body.kind == "prismatic" else "hinge"
            arm_name = f"armature{k + 1}"
            armature = float(row[names.index(arm_name)]) if arm_name in names else 0.0
            ind = "  " * depth
            lines += [f"{ind}<body name={quoteattr(f'f{i + 1}_{body.link}')} pos=\"{_nums(body.p0)}\" "
                      f"quat=\"{_nums(quat)}\">",
                      f"{ind}  <inertial pos=\"{_nums(c)}\" mass=\"{_num(m)}\" fullinertia=\""
                      f"{_nums([Ic[0, 0], Ic[1, 1], Ic[2, 2], Ic[0, 1], Ic[0, 2], Ic[1, 2]])}\"/>",
                      f"{ind}  <joint name={quoteattr(f'f{i + 1}_{body.joint}')} type=\"{jt}\" axis=\"{_nums(body.axis)}\" "
                      f"limited=\"false\" damping=\"0\" armature=\"{_num(armature)}\" frictionloss=\"0\" stiffness=\"0\"/>"]
            depth += 1
        for d in range(depth - 1, 1, -1):
            lines.append("  " * d + "</body>")
    lines += ["  </worldbody>", "</mujoco>", ""]
    return "\n".join(lines), notes


def build_plant(spec, h: float, regularize: float = DEFAULT_REGULARIZE) -> MujocoPlant:
    """The spec's followers as one MuJoCo model with RK4 at step ``h``, compiled from :func:`plant_mjcf`'s text
    (``MujocoPlant.xml``)."""
    mujoco = require_mujoco()
    xml, notes = plant_mjcf(spec, h, regularize)
    n, p = spec.n, spec.dof
    try:
        model = mujoco.MjModel.from_xml_string(xml)
    except Exception as exc:   # MuJoCo's compiler error: bad input for this plant
        raise SpecError(f"MuJoCo cannot compile the plant: {exc}", file=spec.path, key="agent") from None
    data = mujoco.MjData(model)
    if model.nv != n * p:
        raise SpecError(f"the MuJoCo plant has {model.nv} degrees of freedom, expected {n} x {p}", key="agent")
    return MujocoPlant(model=model, data=data, n=n, p=p, regularized=notes, xml=xml)
