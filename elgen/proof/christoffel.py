"""k_C from the Christoffel structure of C: the tensor c_ijk of M's exact series, and a relaxation of the
tensor norm that is bounded on boxes without forming C's (large) series.

For the Christoffel form C(q, q̇)_ik = Σ_j c_ijk q̇_j, c_ijk = ½(∂_k M_ij + ∂_j M_ik − ∂_i M_jk) — checked
exactly against the agent's C (``is_christoffel``) before any of this is used — c is symmetric in (j, k), so
the bilinear form (d, w) ↦ C(q, d)w is symmetric and

    k_C(q) = max_{|u| = |d| = |w| = 1} Σ c_ijk u_i d_j w_k = max_{|u| = |w| = 1} Σ c_ijk u_i w_j w_k.

With z = u ⊗ w (index (i, j)) and y = w this is zᵀ B y for the p² x p matrix B_(ij),k = c_ijk, so k_C(q) <=
σ_max(B(q)), and σ_max(B)² = λ_max(BᵀB) = λ_max(Σ_i Γ_i²) (Γ_i = c_i··) is the unfolding Σ_j C_jᵀC_j of
elgen.proof.trig_forms — here as the p x p Gram matrix of B's local expansion, bounded on boxes by
elgen.proof.local_eig, without C's series or the products of its entries. (For every N with
N_(ij),k = −N_(ik),j also zᵀ N y = 0, so σ_max(B − N) bounds k_C too; optimised at a point such an N closes the
unfolding's gap almost entirely — to 0 on the Panda's largest values, to 4–6 % on the UR5e's — but its box
bounds are not yet better than the unfolding's inside the search; see docs/proofs.md.)

On a box, c's expansion (elgen.proof.trig_expand) comes from M's by the exact derivative of the basis,
d/dδ e^j = j s e^{j−1} and d/dδ (s e^j) = (1 + 2j) e^j − (1 + j) e^{j+1}, so M's coefficients up to order
K + 1 give c's up to order K exactly; c's tail is bounded term by term like any series' (its terms are
½ i α_k w_t e^{iα_t·q}), and M's dropped terms add ½ Σ |α_k| |w| per entry.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sps

from .local_eig import Layout, lambda_max_local, local_from
from .trig_box import TrigMatrix
from .trig_expand import TermExpansion, magnitudes, monomials, radii

U = 2.0 ** -53
TINY = 1e-300


def _gamma(n: int) -> float:
    return 1.01 * n * U


def c_entries(p: int) -> list[tuple[int, int, int]]:
    """The distinct entries (i, j, k), j <= k, of a tensor symmetric in its last two indices."""
    return [(i, j, k) for i in range(p) for k in range(p) for j in range(k + 1)]


def contributions(i: int, j: int, k: int) -> list[tuple[tuple[int, int], int, float]]:
    """c_ijk = ½(∂_k M_ij + ∂_j M_ik − ∂_i M_jk): (M entry (a <= b), derivative coordinate, factor)."""
    key = lambda a, b: (min(a, b), max(a, b))
    return [(key(i, j), k, 0.5), (key(i, k), j, 0.5), (key(j, k), i, -0.5)]


class Christoffel:
    """The tensor c_ijk of a TrigMatrix of M (all p coordinates; M's ``dep`` are those it depends on) on boxes."""

    def __init__(self, M: TrigMatrix, p: int, order: int = 3):
        self.M, self.p, self.K = M, p, order
        self.dep = list(M.dep)
        nz = len(self.dep)
        self.nz = nz
        self.X = TermExpansion(M.alpha, M.w, M.ce, M.ent, M.ne, order + 1)       # M to order K + 1
        X = self.X
        max_order = 2 * np.abs(M.alpha).max(axis=0) if M.T else np.zeros(nz, dtype=np.int64)
        self.mons = monomials(max_order, order)
        self.nm = len(self.mons)
        self.lay = Layout(self.mons)
        src = {tuple(k): i for i, k in enumerate(X.mons.tolist())}
        pair_index = {ij: e for e, ij in enumerate(M.pairs)}
        self.entries = c_entries(p)
        self.n_c = len(self.entries)
        # the derivative of M's expansion in coordinate position kk: per target monomial, (source, factor)
        dmaps = []
        for kk in range(nz):
            rows, cols, vals = [], [], []
            for t, kap in enumerate(self.mons.tolist()):
                o = kap[kk]
                cand = []
                if o % 2 == 1:                                   # from e^j, j = (o + 1)/2: factor j
                    cand.append((o + 1, (o + 1) // 2))
                else:                                           # from s e^j, j = o/2: factor 1 + 2j
                    cand.append((o + 1, 1 + o))
                    if o >= 2:                                  # from s e^{j−1}: factor −j, j = o/2
                        cand.append((o - 1, -(o // 2)))
                for so, f in cand:
                    sk = list(kap)
                    sk[kk] = so
                    i = src.get(tuple(sk))
                    if i is not None:
                        rows.append(t)
                        cols.append(i)
                        vals.append(float(f))
            dmaps.append(sps.csr_matrix((vals, (rows, cols)), shape=(self.nm, X.nm)))
        # D: (n_c·nm) x (ne_M·nm_M), c's coefficients from M's
        blocks_r, blocks_c, blocks_v = [], [], []
        pat_w = np.zeros((self.n_c, len(X.pats)))
        nat0 = np.zeros(self.n_c)                              # Σ |½ α_d w| per entry (natural form)
        nat1 = np.zeros((self.n_c, nz))                        # Σ |½ α_d w| |α_k|
        drop_c = np.zeros(self.n_c)
        absw = np.abs(M.w) * (1 + 2 * U) + M.ce
        pat_of = self._patterns(M.alpha, X.pats)
        da, dw, dce, dent = M.dropped
        dabs = np.abs(dw) * (1 + 2 * U) + dce
        for ci, (i, j, k) in enumerate(self.entries):
            for ab, d, f in contributions(i, j, k):
                if d not in self.dep:
                    continue                                    # M does not depend on q_d
                kk = self.dep.index(d)
                e = pair_index[ab]
                Dm = dmaps[kk].tocoo()
                blocks_r.append(ci * self.nm + Dm.row)
                blocks_c.append(e * X.nm + Dm.col)
                blocks_v.append(f * Dm.data)
                sel = M.ent == e
                wt = abs(f) * np.abs(M.alpha[sel, kk]) * absw[sel]
                np.add.at(pat_w[ci], pat_of[sel], wt)
                nat0[ci] += wt.sum()
                nat1[ci] += wt @ np.abs(M.alpha[sel])
                dsel = dent == e
                if dsel.any():
                    drop_c[ci] += abs(f) * float((np.abs(da[dsel, kk]) * dabs[dsel]).sum())
        shape = (self.n_c * self.nm, M.ne * X.nm)
        self.D = sps.csr_matrix((np.concatenate(blocks_v), (np.concatenate(blocks_r), np.concatenate(blocks_c))),
                                shape=shape) if blocks_r else sps.csr_matrix(shape)
        self.absD = abs(self.D)
        self.row_nnz = int(np.diff(self.D.indptr).max()) if self.D.nnz else 0
        self.errw = (self.absD @ X.errw.reshape(-1)).reshape(self.n_c, self.nm)
        self.pat_w = sps.csr_matrix(pat_w * (1 + 2 * (len(X.pats) + 8) * U))
        self.drop_c = drop_c * (1 + 2 * (len(dw) + 8) * U)
        self.nat0 = nat0 * (1 + 2 * (M.T + 8) * U)
        self.nat1 = nat1 * (1 + 2 * (M.T + 8) * U)
        # where each (i, j), k of B reads its c entry
        index = {ijk: n for n, ijk in enumerate(self.entries)}
        self.Bmap = np.array([[index[(i, min(j, k), max(j, k))] for k in range(p)] for i in range(p) for j in range(p)])

    def coefficient_bound(self) -> float:
        """A proven bound of max_q k_C(q) from the coefficients alone. c_ijk's series is
        Re Σ_α z_α e^{iα·q} with z_α = ½ i (α_k w^{ij}_α + α_j w^{ik}_α − α_i w^{jk}_α) (its three parts summed per
        frequency, so cancellations between them are kept), so |c_ijk(q)| <= a_ijk = Σ_α |z_α| (+ the rounding of
        the sums, the coefficients' own errors and M's dropped terms) for every q, and with A_j = (a_ijk)_ik, for
        unit d, w: ‖C(q, d)w‖² <= Σ_j ‖C_j w‖² <= Σ_j ‖A_j |w|‖² <= λ_max(Σ_j A_jᵀA_j), bounded by Collatz–Wielandt
        (G >= 0 entrywise, any x > 0: λ_max(G) <= max_i (Gx)_i / x_i) in ball arithmetic. Loose, but it needs no
        search: it caps a search that ends on its budget."""
        from flint import arb

        from .ball import float_up
        M, p = self.M, self.p
        pair_index = {ij: e for e, ij in enumerate(M.pairs)}
        a = np.zeros(self.n_c)
        for ci, (i, j, k) in enumerate(self.entries):
            keys, vals, mags, errs = [], [], [], []
            for ab, d, f in contributions(i, j, k):
                if d not in self.dep:
                    continue
                kk = self.dep.index(d)
                sel = M.ent == pair_index[ab]
                fa = f * M.alpha[sel, kk]                         # ±½ α_d: exact in binary
                v = 1j * fa * M.w[sel]                            # one rounding per component
                keys.append(M.alpha[sel])
                vals.append(v)
                mags.append(np.abs(v))
                errs.append(np.abs(fa) * M.ce[sel])
            if not keys:
                continue
            K = np.concatenate(keys)
            V = np.concatenate(vals)
            _, inv = np.unique(K, axis=0, return_inverse=True)
            Z = np.zeros(inv.max() + 1, complex)
            np.add.at(Z, inv.ravel(), V)                          # at most 3 parts per frequency
            absparts = float(np.concatenate(mags).sum())
            total = float(np.abs(Z).sum()) * (1 + 2 * (len(Z) + 8) * U) + 8 * U * absparts
            a[ci] = (total + float(np.concatenate(errs).sum())) * (1 + 2 * (len(V) + 8) * U)
        a = (a + self.drop_c)[self.Bmap]                         # (i, j) row of B, k column: a_ijk
        A = a.reshape(p, p, p)                                   # A[i, j, k] = a_ijk; A_j = A[:, j, :]
        G = np.einsum("ijk,ijl->kl", A, A)
        x = np.abs(np.linalg.eigh(G)[1][:, -1]) + 1e-3 / math.sqrt(p)     # near its Perron vector
        Aa = [[[arb(float(A[i, j, k])) for k in range(p)] for j in range(p)] for i in range(p)]
        Ga = [[sum((Aa[i][j][k] * Aa[i][j][l] for i in range(p) for j in range(p)), arb(0)) for l in range(p)]
              for k in range(p)]
        lam = max(float_up(sum((Ga[k][l] * arb(float(x[l])) for l in range(p)), arb(0)) / arb(float(x[k])))
                  for k in range(p))
        return float_up(arb(lam).sqrt())

    @staticmethod
    def _patterns(alpha: np.ndarray, pats: np.ndarray) -> np.ndarray:
        index = {tuple(r): n for n, r in enumerate(pats.tolist())}
        return np.array([index[tuple(r)] for r in np.abs(alpha).tolist()], dtype=np.int64)

    def local(self, lo: np.ndarray, hi: np.ndarray):
        """(B as a LocalMatrix (b x p² x p), c at the centres (b x p x p x p), σ, ε) for boxes over ``dep``."""
        M, X = self.M, self.X
        b = lo.shape[0]
        nz = self.nz
        c = 0.5 * (lo + hi)
        r = np.nextafter(np.maximum(hi - c, c - lo), np.inf)
        sig, eps = radii(r)
        Z = M.expi(c) * M.w if M.T else np.zeros((b, 0), dtype=complex)
        CM = X.coefficients(Z).reshape(b, -1)                            # b x (ne_M·nm_M)
        Cc = np.asarray(self.D @ CM.T).T                                 # b x (n_c·nm)
        ecc = np.asarray(self.absD @ np.abs(CM).T).T * _gamma(self.row_nnz + 2)
        Cc = Cc.reshape(b, self.n_c, self.nm)
        mag = magnitudes(self.mons, sig, eps)
        err = (ecc.reshape(b, self.n_c, self.nm) + self.errw[None]) @ mag[:, :, None]
        tail = np.asarray(self.pat_w @ X.pattern_tails(sig, eps, self.K).T).T
        rad = (err[:, :, 0] + tail + self.drop_c[None, :]) * (1 + _gamma(self.nm + 8))
        Bc = Cc[:, self.Bmap]                                            # b x p² x p x nm
        B = local_from(Bc, self.lay, mag, sig, eps, rad[:, self.Bmap])
        p = self.p
        centre = Cc[:, :, 0]
        T = np.zeros((b, p, p, p))
        for n, (i, j, k) in enumerate(self.entries):
            T[:, i, j, k] = centre[:, n]
            T[:, i, k, j] = centre[:, n]
        nat = (np.minimum(2 * self.nat0[None, :], r @ self.nat1.T) * (1 + _gamma(nz + 4))
               + (self.errw[:, 0][None, :] + ecc.reshape(b, self.n_c, self.nm)[:, :, 0]) + self.drop_c[None, :])
        self._nat = nat[:, self.Bmap]
        return B, T, sig, eps

    def bound(self, lo: np.ndarray, hi: np.ndarray):
        """Proven upper bounds of σ_max(B)² on the boxes (b,), split scores (b x nz), and the tensors at the
        centres (b x p x p x p)."""
        B, T, _, _ = self.local(lo, hi)
        nat = self._nat
        # the natural form: σ_max(B(q)) <= σ_max(B(c)) + ‖B(q) − B(c)‖_F, the centre's σ_max from a
        # backward-stable SVD (|σ_computed − σ| <= 64 p² u ‖B‖_F, Weyl)
        fro = np.sqrt((B.c0 * B.c0).sum(axis=(1, 2)))
        s0 = np.linalg.svd(B.c0, compute_uv=False)[:, 0] + 64 * self.p ** 2 * U * fro
        sn = (s0 + np.sqrt((nat * nat).sum(axis=(1, 2))) * (1 + _gamma(self.p ** 3))) * (1 + 8 * U)
        ub_nat = sn * sn * (1 + 4 * U)
        G = B.transpose() @ B
        G.c0 = 0.5 * (G.c0 + np.swapaxes(G.c0, 1, 2))                   # exact symmetry of the centre (rounding in rem)
        ub, score, _ = lambda_max_local(G)
        return np.minimum(ub, ub_nat), score, T


def tensor_norm_batch(T: np.ndarray, starts: int = 3, iters: int = 60, seed: int = 0):
    """max over unit u, w of Σ T_ijk u_i w_j w_k (T symmetric in j, k), per row of a batch, by alternating
    maximisation from a few starts: (values (b,), u (b x p), w (b x p)); values attained (floats)."""
    b, p = T.shape[0], T.shape[1]
    rng = np.random.default_rng(seed)
    best = np.full(b, -np.inf)
    bu, bw = np.zeros((b, p)), np.zeros((b, p))
    for s in range(starts):
        w = np.ones((b, p)) if s == 0 else rng.standard_normal((b, p))
        w /= np.linalg.norm(w, axis=1, keepdims=True)
        for _ in range(iters):
            h = np.einsum("bijk,bj,bk->bi", T, w, w)
            u = h / np.maximum(np.linalg.norm(h, axis=1, keepdims=True), TINY)
            G = np.einsum("bi,bijk->bjk", u, T)
            ev, V = np.linalg.eigh(G)
            top = np.where((ev[:, -1] >= -ev[:, 0])[:, None], V[:, :, -1], V[:, :, 0])
            w = top
        h = np.einsum("bijk,bj,bk->bi", T, w, w)
        v = np.linalg.norm(h, axis=1)
        better = v > best
        best = np.where(better, v, best)
        bu = np.where(better[:, None], h / np.maximum(v[:, None], TINY), bu)
        bw = np.where(better[:, None], w, bw)
    return best, bu, bw


def christoffel_defect(wk, Ml: list, Cl: list) -> float:
    """δ >= sup_q max_{|d| = 1} ‖C(q, d) − C_c(q, d)‖₂, C_c(q, d)_ik = Σ_j c_ijk d_j with c of M, from the exact
    difference of the two (as Laurent polynomials with rational coefficients): |ΔC_ik(q, d)| <= Σ_j a_ikj |d_j|,
    a_ikj the sum of |coefficients| of the d_j-part, so ‖ΔC‖₂ <= ‖ΔC‖_F <= (Σ_ik Σ_j a_ikj²)^½. It is 0, or of the
    size of CasADi's constant folding (about 1e-20 for the URDF arms), when C is the Christoffel form of M.
    ``wk, Ml, Cl``: the walker and the Laurent forms of vec(M), vec(C) in one context, q̇ its polynomial
    variables (elgen.proof.trig_forms.TrigForms.mc_walk)."""
    from flint import arb, fmpq

    from .ball import float_up
    from .trigpoly import _Laurent, series_of
    p = wk.p
    gens = wk.gens

    def deriv(a: _Laurent, k: int) -> _Laurent:
        """∂/∂q_k of x^{−s}(A + iB) = i x^{−s}(x_k ∂_{x_k} − s_k)(A + iB)."""
        xk = gens[k]
        A1 = xk * a.A.derivative(k) - a.A * a.shift[k]
        B1 = xk * a.B.derivative(k) - a.B * a.shift[k]
        return _Laurent(-B1, A1, a.shift)

    dM = {(n % p, n // p, k): deriv(Ml[n], k) for n in range(p * p) for k in range(p)}
    total = fmpq(0)
    for k in range(p):
        for i in range(p):
            C = Cl[i + p * k]
            for P in (C.A, C.B):                            # Euler: Σ_j v_j ∂P/∂v_j = P iff P is linear in q̇
                if not (sum((gens[p + j] * P.derivative(p + j) for j in range(p)), 0 * P) - P).is_zero():
                    return math.inf
            for j in range(p):
                # the q̇_j-part of C_ik (C is linear in q̇: its derivative in v_j) against c_ijk
                Cj = _Laurent(C.A.derivative(p + j), C.B.derivative(p + j), C.shift)
                c = wk.add(wk.add(dM[(i, j, k)], dM[(i, k, j)]), dM[(j, k, i)], -1)
                diff = wk.add(Cj, wk.scale(c, fmpq(1, 2)), -1)
                if diff.A.is_zero() and diff.B.is_zero():
                    continue
                a = arb(0)
                for _, (re, im) in series_of(diff, p).items():
                    a = a + arb(re).abs_upper() + arb(im).abs_upper()
                total += fmpq(*float_up(a * a).as_integer_ratio())
    return float_up(arb(total).sqrt()) if total != 0 else 0.0
