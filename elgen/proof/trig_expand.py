"""The exact expansion of a trigonometric series about a box centre, in s = sin δ and e = 1 − cos δ.

On a box with centre c and half-widths r write q = c + δ, |δ_k| <= r_k, and per coordinate

    s_k = sin δ_k ∈ [−σ_k, σ_k],   e_k = 1 − cos δ_k ∈ [0, ε_k]     (σ_k >= sin min(r_k, π/2), ε_k >= 1 − cos min(r_k, π)).

For an integer m, cos mδ = T_m(cos δ) and sin mδ = sin δ·U_{|m|−1}(cos δ) (Chebyshev polynomials of the first
and second kind), so

    e^{imδ} = T_|m|(1 − e) + i sgn(m) s U_{|m|−1}(1 − e) = Σ_{o <= 2|m|} φ_o(m) mon_o,   mon_o = s^(o mod 2) e^⌊o/2⌋

exactly, with integer φ (real for even orders, imaginary for odd ones). A term w e^{iα·(c+δ)} is then the
finite sum Σ_κ w e^{iα·c} Π_k φ_{κ_k}(α_k) mon_κ over multi-indices κ (κ_k the order in coordinate k), and a
real series h = Re Σ_t w_t e^{iα_t·q} is, on the box, the polynomial Σ_κ C_κ mon_κ(s, e) with

    C_κ = Re Σ_t w_t e^{iα_t·c} φ_κ(α_t)        (the cancellations between terms are kept: they are exact).

The orders 0, 1, 2 are the value, gradient and Hessian at the centre (s ≈ δ, e ≈ δ²/2); the higher ones are
what a Taylor remainder would bound term by term. Here every κ of total order |κ| <= K is formed exactly,
and the rest (the *tail*) is bounded term by term: with |mon_o| <= σ^(o mod 2) ε^⌊o/2⌋,

    |Σ_{|κ|>K} φ_κ(α) mon_κ| <= Π_k A(|α_k|) − Σ_{|κ|<=K} Π_k |φ_{κ_k}(α_k)| |mon_{κ_k}|,
    A(m) = Σ_o |φ_o(m)| |mon_o| = T_m(1 + ε) + σ U_{m−1}(1 + ε)

(the derivatives of T_m and U_{m−1} at 1 are all non-negative, so the coefficients of T_m(1 − e) and
U_{m−1}(1 − e) alternate in sign and their absolute sums are the polynomials at 1 + ε). The tail depends on a
term only through |α| and |w|, so it is summed per entry and pattern |α|.

Rounding: φ are exact integers (they are below 2^53 for the orders kept); the centres' e^{iα·c} come from
elgen.proof.trig_box's tables (arb, 128 bits, within ½ ulp). The coefficient sums are IEEE double arithmetic
whose error is bounded a priori (module docstring of elgen.proof.trig_box): per entry e and monomial κ,
Σ_t |φ_κ(α_t)| (u κ_e |w_t| + ce_t), κ_e = 2(8K' + 8 + T_e) for K' coordinates and T_e terms, ce_t the exact
error of the float coefficient. These radii are forms in the monomial magnitudes, computed once.
"""
from __future__ import annotations

import itertools
import math

import numpy as np
import scipy.sparse as sps

U = 2.0 ** -53
TINY = 1e-300


def _int_poly_mul(a: list[int], b: list[int]) -> list[int]:
    out = [0] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            out[i + j] += x * y
    return out


def chebyshev_in_e(m: int) -> tuple[list[int], list[int]]:
    """(τ, υ): T_m(1 − e) = Σ_j τ_j e^j and U_{m−1}(1 − e) = Σ_j υ_j e^j (υ = [] for m = 0), exact integers."""
    x = [1, -1]                                          # 1 − e
    T = [[1], x]
    Uc = [[1], _int_poly_mul([2], x)]
    for k in range(2, m + 1):
        T.append([a - b for a, b in itertools.zip_longest(_int_poly_mul([2], _int_poly_mul(x, T[k - 1])), T[k - 2],
                                                            fillvalue=0)])
    for k in range(2, m):
        Uc.append([a - b for a, b in itertools.zip_longest(_int_poly_mul([2], _int_poly_mul(x, Uc[k - 1])), Uc[k - 2],
                                                             fillvalue=0)])
    return T[m], (Uc[m - 1] if m >= 1 else [])


def order_table(D: int) -> np.ndarray:
    """ψ[|m|, o] for 0 <= |m| <= D, 0 <= o <= 2D (0 beyond o = 2|m|): φ_o(m) = ψ[|m|, o] for even o (τ_j, o = 2j),
    i·sgn(m)·ψ[|m|, o] for odd o (υ_j, o = 2j + 1); the signs alternate with j."""
    tab = np.zeros((D + 1, 2 * D + 1))
    for m in range(D + 1):
        tau, ups = chebyshev_in_e(m)
        for j, v in enumerate(tau):
            tab[m, 2 * j] = v
        for j, v in enumerate(ups):
            tab[m, 2 * j + 1] = v
    return tab


def monomials(max_order: np.ndarray, K: int) -> np.ndarray:
    """Every κ with κ_k <= max_order[k] and |κ| <= K, sorted by total order (then lexicographically): nm x nz."""
    nz = len(max_order)
    out = [k for k in itertools.product(*[range(min(int(o), K) + 1) for o in max_order]) if sum(k) <= K]
    out.sort(key=lambda k: (sum(k), k))
    return np.array(out, dtype=np.int64).reshape(len(out), nz)


def radii(r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(σ, ε) for half-widths r (any shape), rounded up: σ >= sin min(r, π/2), ε >= 1 − cos min(r, π)."""
    rr = np.minimum(r, math.pi / 2)
    sig = np.minimum(np.sin(rr) * (1 + 4 * U) + TINY, 1.0)
    re = np.minimum(r, math.pi)
    # 1 − cos x = 2 sin²(x/2): no cancellation; relative error a few u
    eps = np.minimum(2 * np.sin(0.5 * re) ** 2 * (1 + 8 * U) + TINY, 2.0)
    return sig, eps


def magnitudes(mons: np.ndarray, sig: np.ndarray, eps: np.ndarray) -> np.ndarray:
    """|mon_κ| bounds Π_k σ_k^(κ_k mod 2) ε_k^⌊κ_k/2⌋ for boxes (b x nz) -> b x nm (rounded up)."""
    odd = (mons % 2)[None]
    half = (mons // 2)[None]
    v = np.where(odd == 1, sig[:, None, :], 1.0) * eps[:, None, :] ** half
    out = np.prod(v, axis=2)
    return out * (1 + 2 * (mons.sum(axis=1)[None] + 2) * U)


class TermExpansion:
    """The expansion coefficients C_κ (|κ| <= K) of the entries of a set of real series, for many box centres.

    ``alpha`` (T x nz integer frequencies), ``w`` (T complex float coefficients: each entry is Re Σ w_t e^{iα_t·q}),
    ``ce`` (T, exact errors of the float coefficients), ``ent`` (T, entry of each term), ``ne`` entries.
    """

    def __init__(self, alpha: np.ndarray, w: np.ndarray, ce: np.ndarray, ent: np.ndarray, ne: int, K: int):
        T, nz = alpha.shape
        self.nz, self.ne, self.K, self.T = nz, ne, K, T
        D = int(np.abs(alpha).max()) if T else 0
        self.D = D
        self.psi = order_table(D)
        self.abspsi = np.abs(self.psi)
        max_order = 2 * np.abs(alpha).max(axis=0) if T else np.zeros(nz, dtype=np.int64)
        self.mons = monomials(max_order, K)
        self.nm = len(self.mons)
        self.order = self.mons.sum(axis=1)
        self.n_odd = (self.mons % 2).sum(axis=1)
        index = {tuple(k): i for i, k in enumerate(self.mons.tolist())}
        self.index = index
        absw = np.abs(w) * (1 + 2 * U)
        T_e = np.bincount(ent, minlength=ne)
        kappa = 2.0 * (8 * nz + 8 + T_e)
        err_t = absw * U * kappa[ent] + ce
        pats, inv = (np.unique(np.abs(alpha), axis=0, return_inverse=True) if T
                     else (np.zeros((0, nz), dtype=np.int64), np.zeros(0, dtype=np.int64)))
        inv = np.asarray(inv).ravel()
        self.pats = pats
        # tail weights per entry and pattern: Σ |w_t| + ce_t >= Σ |exact coefficient|
        Wp = np.zeros((ne, len(pats)))
        np.add.at(Wp, (ent, inv), absw + ce)
        self.Wpat = sps.csr_matrix(Wp)
        # the coefficient maps, built per pattern: the compatible monomials are those with κ_k <= 2|α_k|
        rows_r, cols_r, vals_r, rows_i, cols_i, vals_i = [], [], [], [], [], []
        errw = np.zeros((ne, self.nm))
        sign_even = np.where((self.n_odd // 2) % 2 == 0, 1.0, -1.0)      # Re(i^n z): n = 0: Re z, 2: −Re z
        sign_odd = np.where(self.n_odd % 4 == 1, -1.0, 1.0)             # n = 1: −Im z, 3: +Im z
        for p, pat in enumerate(pats):
            ok = np.all(self.mons <= 2 * pat[None, :], axis=1)
            mi = np.nonzero(ok)[0]
            ts = np.nonzero(inv == p)[0]
            if len(mi) == 0 or len(ts) == 0:
                continue
            a = alpha[ts]                                           # nt x nz
            ko = self.mons[mi]                                      # nmi x nz
            # Π_k ψ[|α_k|, κ_k] sgn(α_k)^(κ_k mod 2)
            psi = np.prod(self.psi[np.abs(a)[:, None, :], ko[None, :, :]], axis=2)      # nt x nmi
            sg = np.prod(np.where((ko[None] % 2) == 1, np.sign(a)[:, None, :], 1), axis=2)
            val = psi * sg
            mag = np.abs(psi)
            col = ent[ts][:, None] * self.nm + mi[None, :]
            even = (self.n_odd[mi] % 2 == 0)
            nzv = val != 0
            for sel, rows, cols, vals, sgn in ((even, rows_r, cols_r, vals_r, sign_even),
                                              (~even, rows_i, cols_i, vals_i, sign_odd)):
                m2 = nzv & sel[None, :]
                tt, kk = np.nonzero(m2)
                rows.append(ts[tt])
                cols.append(col[tt, kk])
                vals.append(val[tt, kk] * sgn[mi[kk]])
            np.add.at(errw, (np.repeat(ent[ts], len(mi)), np.tile(mi, len(ts))), (mag * err_t[ts][:, None]).ravel())
        shape = (T, ne * self.nm)

        def mat(rows, cols, vals):
            if not rows:
                return sps.csr_matrix(shape[::-1])
            return sps.csr_matrix((np.concatenate(vals), (np.concatenate(cols), np.concatenate(rows))),
                                  shape=shape[::-1])
        self.Pr = mat(rows_r, cols_r, vals_r)          # (ne·nm) x T, acts on Re(w e^{iα·c})
        self.Pi = mat(rows_i, cols_i, vals_i)          # (ne·nm) x T, acts on Im(w e^{iα·c})
        self.errw = errw
        self.nnz = self.Pr.nnz + self.Pi.nnz

    def coefficients(self, Z: np.ndarray) -> np.ndarray:
        """C (b x ne x nm) from Z = w e^{iα·c} (b x T)."""
        b = Z.shape[0]
        if self.T == 0:
            return np.zeros((b, self.ne, self.nm))
        Zr = np.ascontiguousarray(Z.real.T)
        Zi = np.ascontiguousarray(Z.imag.T)
        C = (self.Pr @ Zr) + (self.Pi @ Zi)                             # (ne·nm) x b
        return np.ascontiguousarray(C.T).reshape(b, self.ne, self.nm)

    def tail(self, sig: np.ndarray, eps: np.ndarray) -> np.ndarray:
        """b x ne: Σ_t |w_t| (1 + rounding) times the bound of its terms of order > K, per entry (rounded up)."""
        b = sig.shape[0]
        if self.T == 0 or len(self.pats) == 0:
            return np.zeros((b, self.ne))
        t = self.pattern_tails(sig, eps, self.K)
        return np.asarray(self.Wpat @ t.T).T * (1 + 2 * (len(self.pats) + 4) * U)

    def pattern_tails(self, sig: np.ndarray, eps: np.ndarray, K: int) -> np.ndarray:
        """b x npat: per pattern |α|, the bound of a unit term's expansion beyond order K (rounded up)."""
        b = sig.shape[0]
        D, nz = self.D, self.nz
        psi = self.abspsi
        o = np.arange(2 * D + 1)
        monc = np.where(o % 2 == 1, sig[:, :, None], 1.0) * eps[:, :, None] ** (o // 2)       # b x nz x (2D+1)
        x = 1.0 + eps                                                                           # b x nz
        # A(m) = T_m(1 + ε) + σ U_{m−1}(1 + ε), m = 0..D, by the three-term recurrences (positive terms)
        Tm = np.empty((b, nz, D + 1))
        Um = np.empty((b, nz, D + 1))                       # Um[..., m] = U_{m−1}(x) (0 for m = 0)
        Tm[..., 0] = 1.0
        Um[..., 0] = 0.0
        if D >= 1:
            Tm[..., 1] = x
            Um[..., 1] = 1.0
        for m in range(2, D + 1):
            Tm[..., m] = 2 * x * Tm[..., m - 1] - Tm[..., m - 2]
            Um[..., m] = 2 * x * Um[..., m - 1] - Um[..., m - 2]
        A = (Tm + sig[:, :, None] * Um) * (1 + 4 * (D + 2) * U)          # b x nz x (D+1)
        pats = self.pats                                                  # npat x nz
        total = np.ones((b, len(pats)))
        low = np.zeros((b, len(pats), K + 1))
        low[:, :, 0] = 1.0
        for k in range(nz):
            m = pats[:, k]
            total *= A[:, k, :][:, m]
            coef = psi[m][None, :, :] * monc[:, k, :][:, None, :]       # b x npat x (2D+1), zero beyond 2|m|
            new = np.zeros_like(low)
            for oo in range(min(2 * D, K) + 1):
                new[:, :, oo:] += low[:, :, :K + 1 - oo] * coef[:, :, oo:oo + 1]
            low = new
        t = total - low.sum(axis=2)
        return np.maximum(t, 0.0) + total * (8 * (nz + K + 2 * D + 4) * U)

    def error(self, mag: np.ndarray) -> np.ndarray:
        """b x ne: the rounding radius Σ_κ errw_{e,κ} |mon_κ| of the computed coefficients (rounded up)."""
        return (mag @ self.errw.T) * (1 + 2 * (self.nm + 4) * U)
