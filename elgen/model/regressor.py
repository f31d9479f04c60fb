"""Linear parametrisation M x + C y + g = Y(q, q̇, x, y) Θ (property P6).

``split_linear`` writes h = M x + C y + g as W(states) φ(params), with φ the distinct parameter
monomials. Θ is then either declared (``declared_regressor``: Y solves Y B = W where Θ = B φ) or
derived as a base-parameter set (``base_parameters``: drop the columns of W that are linearly
dependent over random states and fold their monomials into the kept ones).
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Callable

import casadi as ca
import numpy as np
import sympy as sp

from ..spec.expr import sympy_to_casadi


class NotLinearInParameters(ValueError):
    def __init__(self, term, factor):
        self.term, self.factor = term, factor
        super().__init__(f"the term {term} is not linear in the parameters: the factor {factor} mixes "
                         "parameters with coordinates or velocities")


def _split_term(term: sp.Expr, pset: set) -> tuple[sp.Expr, sp.Expr]:
    state, par = sp.Integer(1), sp.Integer(1)
    for f in sp.Mul.make_args(term):
        fs = f.free_symbols
        if fs and fs <= pset:
            par *= f
        elif fs & pset:
            raise NotLinearInParameters(term, f)
        else:
            state *= f
    return state, par


def split_linear(h: sp.Matrix, params: list) -> tuple[sp.Matrix, list]:
    """h = W φ: W is (len(h) x m) over states, φ the m distinct parameter monomials (first-seen order)."""
    pset = set(params)
    phi: list = []
    index: dict = {}
    entries: list[dict] = []
    for e in h:
        row: dict = {}
        for term in sp.Add.make_args(sp.expand(e)):
            if term == 0:
                continue
            state, par = _split_term(term, pset)
            if par not in index:
                index[par] = len(phi)
                phi.append(par)
            j = index[par]
            row[j] = row.get(j, 0) + state
        entries.append(row)
    W = sp.zeros(len(h), len(phi))
    for k, row in enumerate(entries):
        for j, v in row.items():
            W[k, j] = v
    return W, phi


def _rationalise(c: float) -> sp.Expr:
    fr = Fraction(c).limit_denominator(10 ** 6)
    if abs(float(fr) - c) <= 1e-9 * max(1.0, abs(c)):
        return sp.Rational(fr.numerator, fr.denominator)
    return sp.Float(c)


def numeric_sampler(W: sp.Matrix, state_syms: list) -> Callable[[np.ndarray], np.ndarray]:
    """Evaluate the symbolic W at a batch of states (rows of ``Z``, ordered as ``state_syms``) via CasADi."""
    z = ca.SX.sym("z", len(state_syms))
    table = {s: z[i] for i, s in enumerate(state_syms)}
    Wc = ca.SX(W.shape[0], W.shape[1])
    for i in range(W.shape[0]):
        for j in range(W.shape[1]):
            if W[i, j] != 0:
                Wc[i, j] = sympy_to_casadi(W[i, j], table)
    f = ca.Function("W", [z], [ca.vec(Wc)])

    def sample(Z: np.ndarray) -> np.ndarray:
        out = np.array(f.map(Z.shape[0])(Z.T), dtype=float)      # (p*m, N), column-major per sample
        return out.T.reshape(Z.shape[0], W.shape[1], W.shape[0]).transpose(0, 2, 1)   # (N, p, m)

    return sample


@dataclass(frozen=True)
class BaseParameters:
    Y: sp.Matrix            # p x r, states only
    theta: list             # r expressions in the parameters
    kept: list              # indices into φ of the kept columns
    folded: dict            # dependent column index -> {kept index: coefficient}


def base_parameters(W: sp.Matrix, phi: list, sample: Callable[[np.ndarray], np.ndarray],
                    states: np.ndarray, tol: float = 1e-9) -> BaseParameters:
    """Greedy independent-column selection of W over sampled ``states``; Θ_j = φ_j + Σ_k c_kj φ_k."""
    A = sample(states).reshape(-1, W.shape[1])   # stack all samples' rows
    norms = np.linalg.norm(A, axis=0)
    norms[norms == 0] = 1.0
    An = A / norms
    kept: list[int] = []
    for j in range(An.shape[1]):
        trial = An[:, kept + [j]]
        s = np.linalg.svd(trial, compute_uv=False)
        if s[-1] > tol * max(1.0, s[0]) * np.sqrt(An.shape[0]):
            kept.append(j)
    folded: dict = {}
    theta = [phi[j] for j in kept]
    for k in range(An.shape[1]):
        if k in kept:
            continue
        c, *_ = np.linalg.lstsq(A[:, kept], A[:, k], rcond=None)
        resid = np.linalg.norm(A[:, kept] @ c - A[:, k]) / max(1.0, np.linalg.norm(A[:, k]))
        if resid > 1e-7:
            raise RuntimeError(f"column {k} ({phi[k]}) is neither independent nor a combination (residual {resid:g})")
        coeffs = {}
        for idx, ck in zip(kept, c):
            if abs(ck) > 1e-12:
                cr = _rationalise(float(ck))
                coeffs[idx] = cr
                pos = kept.index(idx)
                theta[pos] = theta[pos] + cr * phi[k]
        folded[k] = coeffs
    Y = W[:, kept]
    return BaseParameters(Y=Y, theta=[sp.factor(t) if t.is_Add else t for t in theta], kept=kept, folded=folded)


class DeclaredThetaError(ValueError):
    pass


def declared_regressor(W: sp.Matrix, phi: list, theta: list, params: list,
                       state_syms: list | None = None, states: np.ndarray | None = None) -> sp.Matrix:
    """Y with Y Θ = W φ for a declared Θ = B φ' (φ' ⊇ φ). Raises DeclaredThetaError when impossible."""
    monos = list(phi)
    index = {m: i for i, m in enumerate(monos)}
    rows = []
    for i, th in enumerate(theta):
        row: dict = {}
        for term in sp.Add.make_args(sp.expand(th)):
            if term == 0:
                continue
            coeff, mono = sp.Integer(1), sp.Integer(1)
            for f in sp.Mul.make_args(term):
                if f.is_Number:
                    coeff *= f
                else:
                    mono *= f
            if mono not in index:
                index[mono] = len(monos)
                monos.append(mono)
            row[index[mono]] = row.get(index[mono], 0) + coeff
        rows.append(row)
    m = len(monos)
    B = sp.zeros(len(theta), m)
    for i, row in enumerate(rows):
        for j, v in row.items():
            B[i, j] = v
    if B.rank() < len(theta):
        raise DeclaredThetaError("the declared theta entries are linearly dependent (as functions of the "
                                 "parameters); remove the redundant ones")
    Wx = W.row_join(sp.zeros(W.shape[0], m - W.shape[1]))
    Y = (Wx * B.T * (B * B.T).inv()).applyfunc(sp.expand)
    R = (Wx - Y * B).applyfunc(sp.expand)
    bad_cols = [j for j in range(m) if any(R[i, j] != 0 for i in range(R.shape[0]))]
    if bad_cols and state_syms is not None and states is not None and not (R.free_symbols - set(state_syms)):
        # exact cancellation may need identities SymPy's expand does not apply: decide numerically
        if np.max(np.abs(numeric_sampler(R, state_syms)(states))) < 1e-10:
            bad_cols = []
    if bad_cols:
        which = ", ".join(str(monos[j]) for j in bad_cols[:5])
        raise DeclaredThetaError("M x + C y + g cannot be written as Y Θ with the declared theta: the terms "
                                 f"with parameter factor(s) {which} are not captured by any combination of theta")
    return Y

