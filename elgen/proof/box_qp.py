"""Proven upper bounds of a quadratic's maximum over a box, many at once:

    Q* = max_{|s_k| <= σ_k}  a·s + ½ sᵀ W s.

Two bounds, the smaller kept:

* separable: Σ_k max_{|s| <= σ_k} (a_k s + ½ W_kk s²) + Σ_{k<l} |W_kl| σ_k σ_l (each one-dimensional maximum is
  exact: an interior maximum a²/(−2W_kk) when W_kk < 0 and |a_k| < −W_kk σ_k, else the end |a_k| σ_k + ½ W_kk σ_k²);
* Lagrangian: for μ >= 0 with A = diag(μ) − W positive definite, ½ sᵀ diag(μ) s <= ½ Σ μ_k σ_k² on the box, so
  Q* <= ½ Σ μ_k σ_k² + max_s (a·s − ½ sᵀ A s) (μ moved by the rounding of diag(μ) − W). The unconstrained maximum is bounded without trusting a
  solve: for any x and y = s − x, a·s − ½ sᵀAs = a·x − ½ xᵀAx + g·y − ½ yᵀAy with g = a − Ax, and
  g·y − ½ yᵀAy <= ‖g‖²/(2m) for m <= λ_min(A). m is proven by Gershgorin on QᵀAQ (Q the float
  eigenvectors of A) divided by 1 + ‖QᵀQ − I‖. This one sees the correlations the separable one loses
  (a ridge −(s_1 − s_2)² has separable bound 2σ_1σ_2, Lagrangian bound 0 with μ = 0).

Rounding: every float expression is a sum of at most N products of the inputs; its error is bounded
a priori by γ_N (the sum of the magnitudes), γ_N = 1.01 N u, and added.
"""
from __future__ import annotations

import numpy as np

U = 2.0 ** -53
TINY = 1e-300


def _gamma(n: int) -> float:
    return 1.01 * n * U


def one_dimensional(a: np.ndarray, w: np.ndarray, sig: np.ndarray) -> np.ndarray:
    """max_{|s| <= σ} a s + ½ w s², elementwise (exact up to rounding, which is added)."""
    inner = (w < 0) & (np.abs(a) < -w * sig)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        v = np.where(inner, a * a / np.where(inner, -2 * w, 1.0), np.abs(a) * sig + 0.5 * w * sig * sig)
        mag = np.abs(a) * sig + 0.5 * np.abs(w) * sig * sig + np.where(inner, a * a / np.where(inner, -2 * w, 1.0), 0)
    return v + _gamma(8) * mag + TINY


def separable(a: np.ndarray, W: np.ndarray, sig: np.ndarray) -> np.ndarray:
    """(b x nz, b x nz x nz, b x nz) -> b: the separable bound."""
    nz = a.shape[1]
    d = np.arange(nz)
    one = one_dimensional(a, W[:, d, d], sig).sum(axis=1)
    off = np.abs(W) * sig[:, :, None] * sig[:, None, :]
    off[:, d, d] = 0.0
    cross = 0.5 * off.sum(axis=(1, 2))
    return (one + cross) * (1 + _gamma(nz * nz + 4))


SHIFTS = ((0.0, 0.0), (1.0, 1e-3), (1.0, 3e-2), (1.0, 0.3))   # μ = f·max(λ_max(W), 0) + t·max|W_kl|


def lagrangian_shifts(a: np.ndarray, W: np.ndarray, sig: np.ndarray, shifts=SHIFTS) -> np.ndarray:
    """The Lagrangian bound for scalar multipliers μ I >= 0, μ = f·max(λ_max(W), 0) + t·max|W| for (f, t) in
    ``shifts``, the best kept; +inf where μ I − W is not proven positive definite. One eigendecomposition of W
    serves every shift: with Q its float eigenvectors, QᵀAQ = μ QᵀQ − QᵀWQ, and x = Q diag(1/(μ − w_i)) Qᵀ a."""
    b, nz = a.shape
    out = np.full(b, np.inf)
    if nz == 0:
        return np.zeros(b)
    fin = np.all(np.isfinite(W), axis=(1, 2)) & np.all(np.isfinite(a), axis=1)
    if not fin.any():
        return out
    idx = np.nonzero(fin)[0]
    W_, a_, s_ = W[fin], a[fin], sig[fin]
    ev, Q = np.linalg.eigh(W_)
    Qt = np.swapaxes(Q, 1, 2)
    aQ = np.abs(Q)
    aQt = np.swapaxes(aQ, 1, 2)
    QtQ = Qt @ Q
    QtWQ = Qt @ W_ @ Q
    eQ = 2 * _gamma(nz + 2) * (aQt @ np.abs(W_) @ aQ)
    eI = _gamma(nz + 2) * (aQt @ aQ)
    F = QtQ - np.eye(nz)
    epsQ = np.sqrt((F * F).sum(axis=(1, 2))) * (1 + 8 * U) + 4 * nz * (nz + 2) * U
    d = np.arange(nz)
    Qa = (Qt @ a_[:, :, None])[:, :, 0]
    s2 = (s_ * s_).sum(axis=1)
    absW = np.abs(W_)
    best = np.full(len(idx), np.inf)
    scale = absW.max(axis=(1, 2)) + TINY
    for f, t in shifts:
        mu = f * np.maximum(ev[:, -1], 0.0) + t * scale
        # A = μI − W (the rounding of its diagonal moves μ by at most u|A_kk|: counted in the box term)
        A = -W_.copy()
        A[:, d, d] += mu[:, None]
        Bq = mu[:, None, None] * QtQ - QtWQ
        errB = mu[:, None, None] * eI + eQ + _gamma(4) * (mu[:, None, None] * np.abs(QtQ) + np.abs(QtWQ))
        off = np.abs(Bq)
        off[:, d, d] = 0.0
        gers = Bq[:, d, d] - off.sum(axis=2) - errB.sum(axis=2)
        mB = (gers - _gamma(2 * nz + 4) * (np.abs(Bq[:, d, d]) + off.sum(axis=2) + errB.sum(axis=2))).min(axis=1)
        m = mB / (1 + epsQ)
        ok = (mB > 0) & (epsQ < 0.5)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            den = mu[:, None] - ev
            x = (Q @ (Qa / np.where(den > 0, den, np.inf))[:, :, None])[:, :, 0]
            Ax = (A @ x[:, :, None])[:, :, 0]
            gx = a_ - Ax
            eg = _gamma(nz + 2) * ((np.abs(A) @ np.abs(x)[:, :, None])[:, :, 0] + np.abs(a_))
            gn = np.sqrt(((np.abs(gx) + eg) ** 2).sum(axis=1)) * (1 + _gamma(nz + 4))
            core = (a_ * x).sum(axis=1) - 0.5 * (x * Ax).sum(axis=1)
            ecore = _gamma(2 * nz + 4) * ((np.abs(a_) * np.abs(x)).sum(axis=1)
                                          + (np.abs(x) * (np.abs(A) @ np.abs(x)[:, :, None])[:, :, 0]).sum(axis=1))
            box = 0.5 * (np.maximum(mu[:, None] + U * np.abs(A[:, d, d]), 0.0) * s_ * s_).sum(axis=1)
            val = box + core + ecore + gn * gn / (2 * m)
            val = val + _gamma(nz + 8) * (np.abs(core) + box + ecore + gn * gn / (2 * m)) + TINY
        best = np.minimum(best, np.where(ok & np.isfinite(val), val, np.inf))
    del absW, s2
    out[idx] = best
    return out


def maximum_bound(a: np.ndarray, W: np.ndarray, sig: np.ndarray, refine: np.ndarray | None = None) -> np.ndarray:
    """Proven upper bound of max over |s_k| <= σ_k of a·s + ½ sᵀWs (W symmetric), per row: the separable bound,
    improved by the Lagrangian one on the rows ``refine`` (a mask; all rows when None)."""
    b, nz = a.shape
    if nz == 0:
        return np.zeros(b)
    best = separable(a, W, sig)
    rows = np.arange(b) if refine is None else np.nonzero(refine)[0]
    if len(rows):
        best[rows] = np.minimum(best[rows], lagrangian_shifts(a[rows], W[rows], sig[rows]))
    return best
