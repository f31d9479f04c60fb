"""SymPy derivation of M, C, g from a spec's expressions (Section II-C).

M from ``inertia`` or as the Hessian of the kinetic energy in q̇; g from ``gravity`` or as ∂P/∂q;
C from the Christoffel symbols of the first kind, so Ṁ − 2C is skew-symmetric by construction (P4).
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.simplify.fu import TR8

from ..spec.expr import to_sympy
from ..spec.schema import AgentSpec


@dataclass(frozen=True)
class Derived:
    q: list
    dq: list
    params: list
    M: sp.Matrix
    C: sp.Matrix
    g: sp.Matrix


def symbols_for(spec: AgentSpec) -> tuple[list, list, list, dict]:
    q = [sp.Symbol(c, real=True) for c in spec.coordinates]
    dq = [sp.Symbol(v, real=True) for v in spec.velocities]
    params = [sp.Symbol(p, real=True) for p in spec.parameter_names]
    table = {s.name: s for s in q + dq + params}
    for name, node in spec.define:
        table[name] = to_sympy(node, table)
    return q, dq, params, table


def christoffel_C(M: sp.Matrix, q: list, dq: list) -> sp.Matrix:
    """C_kj = Σ_i c_ijk q̇_i with c_ijk = ½(∂M_kj/∂q_i + ∂M_ki/∂q_j − ∂M_ij/∂q_k)."""
    p = len(q)
    dM = [M.diff(qi) for qi in q]
    C = sp.zeros(p, p)
    for k in range(p):
        for j in range(p):
            C[k, j] = sum(sp.Rational(1, 2) * (dM[i][k, j] + dM[j][k, i] - dM[k][i, j]) * dq[i] for i in range(p))
    return C


def _tidy(e: sp.Expr) -> sp.Expr:
    """Collapse the sin²+cos² patterns a Lagrangian written in Cartesian form produces: products of
    sines and cosines to sums (fu's TR8), then expand; kept only when it is shorter."""
    e = sp.expand(e)
    t = sp.expand(sp.Add(*[TR8(a) for a in sp.Add.make_args(e)]))
    return t if sp.count_ops(t) <= sp.count_ops(e) else e


def _is_zero(e: sp.Expr) -> bool:
    e = sp.expand(e)
    if e == 0:
        return True
    return sp.simplify(e) == 0


def derive(spec: AgentSpec, sources) -> Derived:
    q, dq, params, table = symbols_for(spec)
    p = len(q)
    key = spec.key
    if spec.inertia is not None:
        M = sp.Matrix([[to_sympy(e, table) for e in row] for row in spec.inertia])
        for i in range(p):
            for j in range(i + 1, p):
                if not _is_zero(M[i, j] - M[j, i]):
                    raise sources.error(f"{key}.inertia", f"M(q) must be symmetric, but M[{i}][{j}] = {M[i, j]} "
                                                          f"differs from M[{j}][{i}] = {M[j, i]}")
    else:
        T = to_sympy(spec.kinetic, table)
        M = sp.hessian(T, dq)
        if any(s in M.free_symbols for s in dq):
            raise sources.error(f"{key}.kinetic", "the kinetic energy must be quadratic in the velocities "
                                                  "(T = ½ q̇ᵀ M(q) q̇): its Hessian in q̇ depends on q̇")
        rest = T - (sp.Matrix(dq).T * M * sp.Matrix(dq))[0, 0] / 2
        if not _is_zero(rest):
            raise sources.error(f"{key}.kinetic", "the kinetic energy must be a pure quadratic form "
                                                  f"½ q̇ᵀ M(q) q̇; left over: {sp.simplify(rest)}")
    if spec.inertia is not None and any(s in M.free_symbols for s in dq):
        raise sources.error(f"{key}.inertia", "M(q) must not depend on the velocities (through a define)")
    if spec.gravity is not None:
        g = sp.Matrix([to_sympy(e, table) for e in spec.gravity])
        which = "gravity"
    elif spec.potential is not None:
        P = to_sympy(spec.potential, table)
        g = sp.Matrix([P.diff(qi) for qi in q])
        which = "potential"
    else:
        g = sp.zeros(p, 1)
    if any(s in g.free_symbols for s in dq):
        raise sources.error(f"{key}.{which}", "g(q) must not depend on the velocities (through a define)")
    if spec.kinetic is not None:
        M = M.applyfunc(_tidy)
    C = christoffel_C(M, q, dq)
    return Derived(q=q, dq=dq, params=params, M=M, C=C, g=g)


def mdot(M: sp.Matrix, q: list, dq: list) -> sp.Matrix:
    """Ṁ = Σ_k ∂M/∂q_k q̇_k."""
    out = sp.zeros(*M.shape)
    for qk, dqk in zip(q, dq):
        out += M.diff(qk) * dqk
    return out

