"""Build an AgentModel from an expression-defined AgentSpec (SymPy derivation, CasADi result), or from a
URDF agent (elgen.model.urdf_model)."""
from __future__ import annotations

import casadi as ca
import numpy as np
import sympy as sp

from ..spec.expr import sympy_to_casadi
from ..spec.schema import AgentSpec
from ..spec.urdf_agent import UrdfAgentSpec
from .agent import AgentModel, SymbolicModel
from .lagrange import derive
from .regressor import (DeclaredThetaError, NotLinearInParameters, base_parameters, declared_regressor,
                        numeric_sampler, split_linear)
from .urdf_model import build_urdf_agent

SEED = 20260101


def sample_states(range_q: np.ndarray, n_samples: int, p: int, rng: np.random.Generator) -> np.ndarray:
    """Rows [q, dq, x, y]: q uniform in the operating range, the rest standard normal."""
    q = rng.uniform(range_q[:, 0], range_q[:, 1], size=(n_samples, p))
    rest = rng.standard_normal((n_samples, 3 * p))
    return np.hstack([q, rest])


def to_sx(mat: sp.Matrix, table: dict, cache: dict) -> ca.SX:
    out = ca.SX(mat.shape[0], mat.shape[1])
    for i in range(mat.shape[0]):
        for j in range(mat.shape[1]):
            if mat[i, j] != 0:
                out[i, j] = sympy_to_casadi(mat[i, j], table, cache)
    return out


def build_agent(spec: AgentSpec | UrdfAgentSpec, sources) -> AgentModel:
    if isinstance(spec, UrdfAgentSpec):
        return build_urdf_agent(spec)
    d = derive(spec, sources)
    p = len(d.q)
    x = [sp.Dummy(f"x{i + 1}", real=True) for i in range(p)]
    y = [sp.Dummy(f"y{i + 1}", real=True) for i in range(p)]
    h = d.M * sp.Matrix(x) + d.C * sp.Matrix(y) + d.g   # property P6, left-hand side
    which = "kinetic" if spec.kinetic is not None else "inertia"
    try:
        W, phi = split_linear(h, d.params)
    except NotLinearInParameters as exc:
        raise sources.error(f"{spec.key}.{which}", str(exc)) from None

    state_syms = d.q + d.dq + x + y
    rng = np.random.default_rng(SEED)
    states = sample_states(spec.range_q, max(40, 3 * len(phi) + 10), p, rng)
    if spec.theta is not None:
        from ..spec.expr import to_sympy
        table = {s.name: s for s in d.params}
        theta_exprs = [to_sympy(node, table) for _, node in spec.theta]
        theta_names = [name for name, _ in spec.theta]
        try:
            Y = declared_regressor(W, phi, theta_exprs, d.params, state_syms, states)
        except DeclaredThetaError as exc:
            raise sources.error(f"{spec.key}.theta", str(exc)) from None
        source = "declared"
    else:
        if not phi:
            Y, theta_exprs = sp.zeros(p, 0), []
        else:
            base = base_parameters(W, phi, numeric_sampler(W, state_syms), states)
            Y, theta_exprs = base.Y, base.theta
        theta_names = [f"th{i + 1}" for i in range(len(theta_exprs))]
        source = "derived"

    q_sx, dq_sx = ca.SX.sym("q", p), ca.SX.sym("dq", p)
    x_sx, y_sx = ca.SX.sym("x", p), ca.SX.sym("y", p)
    p_sx = ca.SX.sym("p", len(d.params))
    table = {}
    for i in range(p):
        table[d.q[i]], table[d.dq[i]], table[x[i]], table[y[i]] = q_sx[i], dq_sx[i], x_sx[i], y_sx[i]
    for i, s in enumerate(d.params):
        table[s] = p_sx[i]
    cache: dict = {}
    M_sx, C_sx, g_sx = to_sx(d.M, table, cache), to_sx(d.C, table, cache), to_sx(d.g, table, cache)
    Y_sx = to_sx(Y, table, cache) if Y.shape[1] else ca.SX(p, 0)
    theta_sx = to_sx(sp.Matrix(theta_exprs), table, cache) if theta_exprs else ca.SX(0, 1)

    symbolic = SymbolicModel(q=d.q, dq=d.dq, x=x, y=y, params=d.params, M=d.M, C=d.C, g=d.g, Y=Y,
                             theta=sp.Matrix(theta_exprs) if theta_exprs else sp.zeros(0, 1))
    return AgentModel(name=spec.name, coordinates=spec.coordinates, param_names=spec.parameter_names,
                      param_table=spec.parameter_table, q=q_sx, dq=dq_sx, x=x_sx, y=y_sx, p=p_sx,
                      M=M_sx, C=C_sx, g=g_sx, Y=Y_sx, theta=theta_sx, theta_names=theta_names,
                      theta_text=[str(e) for e in theta_exprs], theta_source=source,
                      range_q=spec.range_q, range_dq=spec.range_dq, range_default=spec.range_default,
                      bounds_declared=spec.bounds, symbolic=symbolic, description=spec.description)
