"""Numeric base-parameter reduction of a standard-parameter regressor (property P6).

Given samples of Y_std(states) (each p x n, with M x + C y + g = Y_std π), keep a maximal set of
linearly independent columns, taken greedily in a preferred order, and express every column as a
combination of the kept ones: Y_std = Y_kept K, so Y_std π = Y_kept Θ with Θ = K π (the base
parameters; Gautier & Khalil, "Direct calculation of minimum set of inertial parameters of serial
robots", IEEE T-RA 1990, compute the same set by regrouping rules). Columns that vanish at every
sample (parameters with no effect on the dynamics) get a zero row in K.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

RANK_TOL = 1e-8      # relative residual of a column after projection: below it, the column is dependent
SNAP_TOL = 1e-11     # entries of K this close to an integer are that integer (0, ±1 from the folding)


@dataclass(frozen=True)
class BaseParameters:
    kept: tuple          # indices of the kept columns of Y_std, in the order of Θ
    K: np.ndarray        # (r, n): Θ = K π ; K[:, kept] = identity
    residual: float      # max relative residual of Y_std − Y_kept K over the samples


def reduce(samples: np.ndarray, order: Sequence[int] | None = None) -> BaseParameters:
    """``samples``: (N, p, n) values of Y_std. ``order``: preferred column order (default 0..n-1)."""
    N, p, n = samples.shape
    A = samples.reshape(N * p, n)
    order = list(range(n)) if order is None else list(order)
    if sorted(order) != list(range(n)):
        raise ValueError("order must be a permutation of the columns")
    norms = np.linalg.norm(A, axis=0)
    scale = norms.max() if n else 0.0
    basis: list[np.ndarray] = []
    kept: list[int] = []
    for j in order:
        if norms[j] <= 1e-14 * scale:
            continue
        r = A[:, j] / norms[j]
        for _ in range(2):                    # Gram-Schmidt, twice for orthogonality in floating point
            for b in basis:
                r = r - (b @ r) * b
        rn = np.linalg.norm(r)
        if rn > RANK_TOL:
            kept.append(j)
            basis.append(r / rn)
    if not kept:
        return BaseParameters(kept=(), K=np.zeros((0, n)), residual=0.0)
    Ak = A[:, kept]
    K, *_ = np.linalg.lstsq(Ak, A, rcond=None)
    near = np.round(K)
    K = np.where(np.abs(K - near) < SNAP_TOL, near, K)
    K[:, kept] = np.eye(len(kept))
    resid = np.linalg.norm(Ak @ K - A, axis=0) / np.maximum(norms, 1e-300)
    residual = float(resid[norms > 1e-14 * scale].max()) if np.any(norms > 1e-14 * scale) else 0.0
    sv = np.linalg.svd(A / np.where(norms > 1e-14 * scale, norms, 1.0), compute_uv=False)
    rank = int(np.sum(sv > RANK_TOL * sv[0]))
    if residual > 1e-7 or rank != len(kept):
        raise RuntimeError(f"base-parameter reduction is ill-conditioned: {len(kept)} columns kept, numeric rank "
                           f"{rank}, residual {residual:.2e}")
    return BaseParameters(kept=tuple(kept), K=K, residual=residual)


def theta_text(K: np.ndarray, names: Sequence[str], digits: int = 12) -> list[str]:
    """Each Θ_r = Σ_j K_rj π_j as readable text, e.g. 'Izz1 + 0.180625*m2'."""
    out = []
    for row in K:
        terms = []
        for c, nm in zip(row, names):
            if c == 0.0:
                continue
            mag = abs(c)
            body = nm if mag == 1.0 else f"{mag:.{digits}g}*{nm}"
            terms.append(("-" if c < 0 else "+", body))
        if not terms:
            out.append("0")
            continue
        text = ("-" if terms[0][0] == "-" else "") + terms[0][1]
        for sign, body in terms[1:]:
            text += f" {sign} {body}"
        out.append(text)
    return out
