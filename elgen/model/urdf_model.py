"""AgentModel of a URDF serial chain: CasADi dynamics (rigid_body), numeric base parameters (base_params).

Parameters p are the standard inertial parameters π (10 per body, chain.PARAMS order; then one
armature per joint when the spec gives ``armature``), so M, C, g are linear in p; Y = the kept columns of Y_std and Θ = K π with the URDF's numbers as nominal values.
Gravity is a fixed number of the model: it enters Y, not Θ.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..spec.urdf_agent import UrdfAgentSpec
from .agent import AgentModel
from .base_params import reduce, theta_text
from .rigid_body import chain_dynamics

SEED = 20260108
# preferred order inside a body when choosing the kept columns: rotational inertia first, mass last,
# so masses and first moments of distal bodies fold into proximal inertias (Gautier-Khalil regrouping)
BODY_ORDER = (4, 5, 6, 7, 8, 9, 1, 2, 3, 0)


def sample_states(spec: UrdfAgentSpec, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 4p) rows [q, dq, x, y]: revolute q over a full turn (identifiability is structural, not a
    property of the operating range), prismatic q over the range; the rest standard normal."""
    p = spec.dof
    lo, hi = spec.range_q[:, 0].copy(), spec.range_q[:, 1].copy()
    for k, b in enumerate(spec.chain.bodies):
        if b.kind == "revolute":
            lo[k], hi[k] = -np.pi, np.pi
    q = rng.uniform(lo, hi, size=(n, p))
    return np.hstack([q, rng.standard_normal((n, 3 * p))])


def build_urdf_agent(spec: UrdfAgentSpec) -> AgentModel:
    armature = spec.armature is not None
    d = chain_dynamics(spec.chain, spec.gravity, armature)
    p = spec.dof
    n_pi = d.pi.numel()
    if ca.depends_on(d.Y_std, d.pi):
        raise RuntimeError("internal error: the standard regressor depends on the inertial parameters")
    f_std = ca.Function("Y_std", [ca.vertcat(d.q, d.dq, d.x, d.y)], [ca.vec(d.Y_std)])
    n_samples = max(40, 3 * n_pi // p + 20)
    Z = sample_states(spec, n_samples, np.random.default_rng(SEED))
    vals = np.array(f_std.map(n_samples)(Z.T), dtype=float)           # (p * n_pi, N), column-major per sample
    samples = vals.T.reshape(n_samples, n_pi, p).transpose(0, 2, 1)    # (N, p, n_pi)
    order = [i for k in range(p) for i in [10 * k + j for j in BODY_ORDER] + ([10 * p + k] if armature else [])]
    base = reduce(samples, order)
    kept = list(base.kept)
    Y = d.Y_std[:, kept] if kept else ca.SX(p, 0)
    theta = ca.mtimes(ca.sparsify(ca.DM(base.K)), d.pi) if kept else ca.SX(0, 1)
    return AgentModel(name=spec.name, coordinates=spec.coordinates, param_names=spec.parameter_names,
                      param_table=spec.parameter_table, q=d.q, dq=d.dq, x=d.x, y=d.y, p=d.pi, M=d.M, C=d.C, g=d.g,
                      Y=Y, theta=theta, theta_names=[f"th{i + 1}" for i in range(len(kept))],
                      theta_text=theta_text(base.K, spec.parameter_names), theta_source="derived",
                      range_q=spec.range_q, range_dq=spec.range_dq, range_default=spec.range_default,
                      bounds_declared=spec.bounds, symbolic=None, description=spec.description, bias=d.bias)
