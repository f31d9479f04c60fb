"""Lagrangian dynamics of a serial chain in CasADi SX: forward kinematics, T, P, then M, C, g and the
standard-parameter regressor.

Body-frame recursion (Featherstone, Rigid Body Dynamics Algorithms, ch. 3): for body k with joint
transform X = (R, p) from its parent frame,  ω_k = Rᵀ ω_{k−1} + a q̇_k (revolute),
v_k = Rᵀ (v_{k−1} + ω_{k−1} × p) + a q̇_k (prismatic). With the standard parameters π_k in the body
frame (see chain.py) the energies are linear in π:
    T_k = ½ m v·v + (m c)·(v × ω) + ½ ωᵀ I_o ω,      P_k = g0 e_zᵀ (m p_k + R_k (m c))
(gravity g0 along −z of the base frame). Then M = ∂²T/∂q̇², g = ∂P/∂q and C from the Christoffel
symbols, C = ½ (Ṁ + ∂(M q̇)/∂q − ∂(M q̇)/∂qᵀ), so Ṁ − 2C is skew-symmetric by construction (P4).

For simulation the bias C q̇ + g comes from the recursive Newton-Euler algorithm (Featherstone ch. 5,
q̈ = 0, base acceleration g0 e_z): O(n) operations instead of the O(n³) of C times q̇.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..urdf.chain import SerialChain

SNAP = 1e-14   # rotation entries this close to 0 or ±1 are rounding noise of rpy = ±π/2 etc.


def _snap(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    for v in (0.0, 1.0, -1.0):
        a[np.abs(a - v) < SNAP] = v
    return a


def _matrix(coeffs: list[tuple[np.ndarray, ca.SX | float]]) -> ca.SX:
    """Σ C_k s_k for numeric 3 x 3 matrices C_k and scalars s_k, skipping structural zeros."""
    out = ca.SX(3, 3)
    for i in range(3):
        for j in range(3):
            terms = [c[i, j] * s for c, s in coeffs if c[i, j] != 0.0]
            if terms:
                out[i, j] = sum(terms[1:], terms[0])
    return out


def rotation_terms(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(C_cos, C_sin, C_1) with R(θ) = C_cos cos θ + C_sin sin θ + C_1 (Rodrigues: 1 − a aᵀ, [a]×, a aᵀ),
    the exact float constants the model's graph holds."""
    a = _snap(axis)
    aa = np.outer(a, a)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return _snap(np.eye(3) - aa), K, _snap(aa)


def axis_rotation(axis: np.ndarray, angle: ca.SX) -> ca.SX:
    """Rodrigues: R = cos θ (1 − a aᵀ) + sin θ [a]× + a aᵀ."""
    Cc, Cs, C1 = rotation_terms(axis)
    return _matrix([(Cc, ca.cos(angle)), (Cs, ca.sin(angle)), (C1, 1.0)])


def joint_frame(b) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(R0, p0, axis) of a body as the model's graph holds them (R0 and the axis snapped, p0 as read)."""
    return _snap(b.R0), np.array(b.p0, dtype=float), _snap(b.axis)


def _dm(a: np.ndarray) -> ca.DM:
    return ca.DM(_snap(a))


@dataclass(frozen=True)
class ChainDynamics:
    q: ca.SX
    dq: ca.SX
    x: ca.SX
    y: ca.SX
    pi: ca.SX        # standard parameters, 10 per body (then one armature per joint, if any)
    T: ca.SX
    P: ca.SX
    M: ca.SX
    C: ca.SX
    g: ca.SX
    Y_std: ca.SX     # ∂(M x + C y + g)/∂π: states only
    bias: ca.SX      # C(q, q̇) q̇ + g(q) by Newton-Euler (same function, far fewer operations)


def chain_dynamics(chain: SerialChain, gravity: float, armature: bool = False) -> ChainDynamics:
    """``armature``: append one parameter per joint, the reflected rotor inertia I_rotor N² (kg m², or
    kg for a prismatic joint), entering T as ½ a_k q̇_k² (rotor gyroscopic coupling neglected, as in
    Pinocchio's Model.armature and MuJoCo's joint armature): M gets + diag(a), C is unchanged."""
    n = chain.dof
    q, dq, x, y = (ca.SX.sym(s, n) for s in ("q", "dq", "x", "y"))
    pi = ca.SX.sym("p", 11 * n if armature else 10 * n)
    R_w, p_w = ca.SX.eye(3), ca.SX.zeros(3)      # world (= base) pose of the previous body
    w, v = ca.SX.zeros(3), ca.SX.zeros(3)        # its angular and linear velocity, in its own frame
    T = P = ca.SX(0)
    for k, b in enumerate(chain.bodies):
        a = ca.DM(_snap(b.axis))
        R, p = _joint_transform(b, q[k])
        Rt = R.T
        w_new = ca.mtimes(Rt, w)
        v_new = ca.mtimes(Rt, v + ca.cross(w, p))
        if b.kind == "revolute":
            w_new = w_new + a * dq[k]
        else:
            v_new = v_new + a * dq[k]
        p_w = p_w + ca.mtimes(R_w, p)
        R_w = ca.mtimes(R_w, R)
        w, v = w_new, v_new
        m, mc, I = _params(pi[10 * k:10 * k + 10])
        T += 0.5 * m * ca.dot(v, v) + ca.dot(mc, ca.cross(v, w)) + 0.5 * ca.dot(w, ca.mtimes(I, w))
        if gravity != 0.0:
            P += gravity * (m * p_w[2] + ca.dot(R_w[2, :].T, mc))
    if armature:
        T += 0.5 * ca.dot(pi[10 * n:], dq * dq)
    M = ca.hessian(T, dq)[0]                                   # M = ∂²T/∂q̇²
    g = ca.gradient(P, q) if gravity != 0.0 else ca.SX.zeros(n)   # g = ∂P/∂q
    J = ca.jacobian(ca.mtimes(M, dq), q)
    C = 0.5 * (ca.jtimes(M, q, dq) + J - J.T)                 # Christoffel symbols of the first kind
    h = ca.mtimes(M, x) + ca.mtimes(C, y) + g                  # P6 left-hand side
    Y_std = ca.jacobian(h, pi)
    bias = newton_euler_bias(chain, gravity, q, dq, pi)
    return ChainDynamics(q=q, dq=dq, x=x, y=y, pi=pi, T=T, P=P, M=M, C=C, g=g, Y_std=Y_std, bias=bias)


def _joint_transform(b, qk: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(R, p): pose of body b's frame in its parent's frame at joint position qk."""
    if b.kind == "revolute":
        return ca.mtimes(_dm(b.R0), axis_rotation(b.axis, qk)), ca.SX(ca.DM(b.p0))
    return ca.SX(_dm(b.R0)), ca.DM(b.p0) + ca.mtimes(_dm(b.R0), ca.DM(_snap(b.axis))) * qk


def newton_euler_bias(chain: SerialChain, gravity: float, q: ca.SX, dq: ca.SX, pi: ca.SX) -> ca.SX:
    """C(q, q̇) q̇ + g(q): inverse dynamics at q̈ = 0 with the base accelerating at g0 e_z (gravity's
    pull along −z). Body frames; forces about each frame's origin with m c and I_o of chain.py.
    Armature adds only a q̈ to the torques, so it does not enter."""
    w, dw, dv = ca.SX.zeros(3), ca.SX.zeros(3), ca.SX(ca.DM([0.0, 0.0, gravity]))
    frames = []
    for k, b in enumerate(chain.bodies):
        a = ca.DM(_snap(b.axis))
        R, p = _joint_transform(b, q[k])
        Rt = R.T
        dv_new = ca.mtimes(Rt, dv + ca.cross(dw, p) + ca.cross(w, ca.cross(w, p)))   # origin acceleration
        w_new, dw_new = ca.mtimes(Rt, w), ca.mtimes(Rt, dw)
        if b.kind == "revolute":
            dw_new = dw_new + ca.cross(w_new, a * dq[k])
            w_new = w_new + a * dq[k]
        else:
            dv_new = dv_new + 2 * ca.cross(w_new, a * dq[k])                          # Coriolis of the slide
        w, dw, dv = w_new, dw_new, dv_new
        m, mc, I = _params(pi[10 * k:10 * k + 10])
        f = m * dv + ca.cross(dw, mc) + ca.cross(w, ca.cross(w, mc))                 # Newton about the origin
        n = ca.mtimes(I, dw) + ca.cross(w, ca.mtimes(I, w)) + ca.cross(mc, dv)        # Euler about the origin
        frames.append((R, p, a, b.kind, f, n))
    tau = [None] * len(frames)
    f_out, n_out = ca.SX.zeros(3), ca.SX.zeros(3)          # force and moment from the child, parent frame
    for k in reversed(range(len(frames))):
        R, p, a, kind, f, n = frames[k]
        f, n = f + f_out, n + n_out
        tau[k] = ca.dot(a, n if kind == "revolute" else f)
        f_out = ca.mtimes(R, f)
        n_out = ca.mtimes(R, n) + ca.cross(p, f_out)
    return ca.vertcat(*tau)


def _params(p: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """[m, mc_x, mc_y, mc_z, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] -> m, m c, I_o."""
    I = ca.vertcat(ca.horzcat(p[4], p[5], p[7]), ca.horzcat(p[5], p[6], p[8]), ca.horzcat(p[7], p[8], p[9]))
    return p[0], p[1:4], I
