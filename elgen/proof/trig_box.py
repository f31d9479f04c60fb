"""λ_max of a symmetric trigonometric-polynomial matrix over boxes, many boxes at a time.

Two bounds: the second-order Taylor bound below (cheap), and, for boxes it does not settle but might, the
exact local expansion in s = sin δ, e = 1 − cos δ (elgen.proof.trig_expand) bounded in the centre's
eigenbasis (elgen.proof.local_eig): it keeps the cancellations between terms at every order it forms, so
it is much tighter on larger boxes. The Taylor bound:

H(z) has entries h_e(z) = Re Σ_t w_t e^{iα_t·z} (exact series of elgen.proof.trigpoly, coefficients
rounded to doubles with their exact errors kept). On a box with centre c and half-widths r, with
θ_t = α_t·δ and ρ_t = Σ_k |α_tk| r_k >= |θ_t|, second-order Taylor with a Lagrange remainder,

    h_e(c + δ) = h_e(c) + ∇h_e(c)·δ + ½ δᵀ∇²h_e(c) δ + R_e,   |R_e| <= Σ_t |w_t| ρ_t³/6

(|e^{iθ} − 1 − iθ + θ²/2| <= |θ|³/6), and the natural form |h_e(c + δ) − h_e(c)| <= min(2Σ_t |w_t|,
Σ_t |w_t| ρ_t). Both sums are forms in r whose coefficients (moments Σ_t |w_t| |α_tk||α_tl|..) are
computed once, so a box costs no work per term beyond the centre's value, gradient and Hessian.
In the float eigenbasis V of H(c), B(δ) = Vᵀ H V: each entry's range is bounded from the two forms
(the diagonal one by maximising t δ_k + ½ w δ_k² per coordinate exactly), then λ_max(B) by the best
2 x 2 compression of elgen.proof.eigbasis or the Collatz–Wielandt bound of the comparison matrix, and
λ_max(H) <= λ_max(B)/(1 − ε), ε >= ‖VᵀV − I‖₂.

Rounding: the sines and cosines of m·c come from arb at 128 bits (within ½ ulp after rounding), the
rest is IEEE double arithmetic in round-to-nearest, whose error is bounded a priori and added:
per entry 2 Σ_t (u κ_e |w_t| + ce_t)(1 + ρ_t + ρ_t²), with ce_t the exact error of rounding the
coefficient w_t and κ_e = 2(8K + 8 + T_e) for K coordinates and T_e terms (the products of K table
entries, the coefficient product, and a dot product of T_e terms, γ_n <= 1.01nu); sums of non-negative terms are inflated by (1 + 2(n + 8)u); the eigenbasis transforms and the
final formula get an absolute margin of 64 n² u times the magnitudes they combine.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sps
from flint import arb, ctx, fmpq

from .local_eig import Layout, _up, comparison_bound, lambda_max_bound
from .trig_expand import TermExpansion, magnitudes, radii

U = 2.0 ** -53
TINY = 1e-300
REFINE = 3.0          # a box is bounded again by the expansion when its excess is within this many slacks
REFINE_AFTER = 30000  # ... once this many boxes were bounded (a search that converges sooner does not need it)


def _float_err(x: fmpq) -> tuple[float, float]:
    """(float(x), an upper bound of |float(x) − x|)."""
    f = float(x)
    d = abs(fmpq(*float(f).as_integer_ratio()) - x)
    return f, float(d) * (1 + 4 * U) + TINY if d != 0 else 0.0


class TrigMatrix:
    """A symmetric n x n matrix function of z (the coordinates ``dep`` of q) as float series.

    ``entries``: {(i, j): series} for i <= j, series {α (over all p coordinates): (re, im)} exact
    (elgen.proof.trigpoly, real functions: z_{−α} = conj z_α); ``sign``: −1 to represent −H; ``order``: the
    order K of the local expansion (elgen.proof.trig_expand); ``refine``: in a search, bound the boxes near the
    settling level again by that expansion (``bound``; M's frequencies are at most 2 per joint, where it is
    strongest)."""

    def __init__(self, n: int, entries: dict, p: int, sign: int = 1, dep: list[int] | None = None,
                 drop: float = 1e-6, order: int = 4, refine: bool = False):
        self.n = n
        pairs = [(i, j) for j in range(n) for i in range(j + 1)]
        self.pairs = pairs
        self.ne = len(pairs)
        entries = {ij: {(a[0] if a and isinstance(a[0], tuple) else a): v for a, v in s.items()}
                   for ij, s in entries.items()}                 # keys (α, ()) of trigpoly or α
        used = set()
        for s in entries.values():
            for a in s:
                used.update(k for k, x in enumerate(a) if x != 0)
        self.dep = sorted(used) if dep is None else list(dep)
        nz = len(self.dep)
        self.nz = nz
        al, ws, ce, ent = [], [], [], []
        for e, (i, j) in enumerate(pairs):
            s = entries.get((i, j), {})
            for a, (re, im) in s.items():
                key = tuple(a[k] for k in self.dep)
                if any(x != 0 for k, x in enumerate(a) if k not in self.dep):
                    raise ValueError("a frequency in a coordinate outside dep")
                first = next((x for x in key if x != 0), 0)
                if first < 0:
                    continue                                     # its conjugate carries it
                mult = 1 if first == 0 else 2                    # z_α e^{iα·z} + conj = 2 Re(z_α e^{iα·z})
                if first == 0:
                    im = fmpq(0)                                 # Re z_0 (Im z_0 = 0 for a real entry)
                fr, er = _float_err(sign * mult * re)
                fi, ei = _float_err(sign * mult * im)
                al.append(key)
                ws.append(complex(fr, fi))
                ce.append(er + ei)
                ent.append(e)
        w_all = np.array(ws, dtype=complex)
        ce_all = np.array(ce, float)
        ent_all = np.array(ent, dtype=np.int64)
        # the smallest terms (together at most ``drop`` of Σ|w|) become a constant radius of their entry:
        # |Σ_dropped w e^{iα·z}| <= Σ_dropped |w|
        mags = np.abs(w_all) * (1 + 2 * U) + ce_all
        keep = np.ones(len(ws), bool)
        self.const_rad = np.zeros(self.ne)
        if len(ws) and drop > 0:
            idx = np.argsort(mags)
            cut = int(np.searchsorted(np.cumsum(mags[idx]), drop * mags.sum()))
            gone = idx[:cut]
            keep[gone] = False
            np.add.at(self.const_rad, ent_all[gone], mags[gone])
            self.const_rad *= 1 + 2 * (len(ws) + 8) * U
        self.T = int(keep.sum())
        alpha_all = np.array(al, dtype=np.int64).reshape(len(ws), nz)
        self.dropped = (alpha_all[~keep], w_all[~keep], ce_all[~keep], ent_all[~keep])
        self.order = int(order)
        self.refines = bool(refine)
        self.use_c = True                                        # the compiled kernel when there is one
        self._expansion = None
        self.alpha = alpha_all[keep]
        self.w = w_all[keep]
        self.ce = ce_all[keep]
        self.ent = ent_all[keep]
        self.absw = np.abs(self.w) * (1 + 2 * U)
        self.D = np.abs(self.alpha).max(axis=0) if self.T else np.zeros(nz, dtype=np.int64)
        S = np.zeros((self.T, self.ne))
        S[np.arange(self.T), self.ent] = 1.0
        self.S = S
        self.k_pairs = [(k, l) for k in range(nz) for l in range(k, nz)]
        self.ki = np.array([k for k, _ in self.k_pairs], dtype=np.int64)
        self.li = np.array([l for _, l in self.k_pairs], dtype=np.int64)
        self.ck = np.where(self.ki == self.li, 0.5, 1.0)         # ½δᵀHδ = Σ_k ½H_kk δ_k² + Σ_{k<l} H_kl δ_k δ_l
        self.kk = [self.k_pairs.index((k, k)) for k in range(nz)]
        self.cross = [p for p, (k, l) in enumerate(self.k_pairs) if k != l]
        # gradient and Hessian weights α_tk S_te, α_tk α_tl S_te: one nonzero per term and column block
        self.G = sps.csc_matrix(np.concatenate([self.alpha[:, [k]] * S for k in range(nz)], axis=1)
                                if nz else np.zeros((self.T, 0)))
        self.Hs = sps.csc_matrix(np.concatenate([(self.alpha[:, [k]] * self.alpha[:, [l]]) * S
                                                 for k, l in self.k_pairs], axis=1) if nz else np.zeros((self.T, 0)))
        A = np.abs(self.alpha).astype(float)
        T_e = np.bincount(self.ent, minlength=self.ne)
        kappa = 2.0 * (8 * nz + 8 + T_e)                         # per entry
        self.weight_k = (self.absw[:, None] * A).sum(axis=0) if self.T else np.zeros(nz)
        # moments of the weights per entry, so that Σ_t v_t ρ_t^m (ρ_t = Σ_k |α_tk| r_k) is a form in r:
        # Σ_t v_t ρ_t^m = Σ_{k1..km} r_k1..r_km Σ_t v_t |α_tk1|..|α_tkm|  (exact identity)
        self.mom_w = self._moments(self.absw[:, None] * S, A)
        self.mom_rr = self._moments((self.absw * U)[:, None] * S * kappa[None, :] + self.ce[:, None] * S, A)
        self._tables: list[dict] = [dict() for _ in range(nz)]
        # e^{iα·c} = Π over two groups of coordinates, each a product over its distinct sub-frequencies
        half = (nz + 1) // 2
        self.groups = []
        for g in ([list(range(half)), list(range(half, nz))] if nz else []):
            if not g:
                continue
            keys, inv = np.unique(self.alpha[:, g], axis=0, return_inverse=True)
            self.groups.append((g, keys, inv.ravel()))

    @staticmethod
    def _moments(V: np.ndarray, A: np.ndarray) -> list[np.ndarray]:
        """[Σ_t V_te, Σ_t V_te A_tk, Σ_t V_te A_tk A_tl, Σ_t V_te A_tk A_tl A_tm] (ne, ne x nz, ne x nz², ne x nz³)."""
        nz = A.shape[1]
        m0 = V.sum(axis=0)
        m1 = V.T @ A
        A2 = (A[:, :, None] * A[:, None, :]).reshape(A.shape[0], nz * nz)
        m2 = V.T @ A2
        A3 = (A2[:, :, None] * A[:, None, :]).reshape(A.shape[0], nz ** 3)
        m3 = V.T @ A3
        return [m0, m1, m2, m3]

    def _radii(self, r: np.ndarray):
        """Per box and entry: Σ|w|ρ³/6 (Taylor remainder), min(2Σ|w|, Σ|w|ρ) (natural form) and the
        rounding radius 2(uκΣ|w| + Σ ce)(1 + ρ + ρ²) plus the dropped terms."""
        b, nz = r.shape
        r2 = (r[:, :, None] * r[:, None, :]).reshape(b, nz * nz)
        r3 = (r2[:, :, None] * r[:, None, :]).reshape(b, nz ** 3)
        infl = 1 + 4 * (self.T + nz ** 3 + 16) * U
        w0, w1, w2, w3 = self.mom_w
        R3 = (r3 @ w3.T) * (infl / 6)
        R0 = np.minimum(2 * w0[None, :], r @ w1.T) * infl
        e0, e1, e2, _ = self.mom_rr
        RR = 2 * (e0[None, :] + r @ e1.T + r2 @ e2.T) * infl + self.const_rad
        return R3, R0, RR

    # -- numbers at points ---------------------------------------------------------------------------
    def _table(self, k: int, x: float) -> np.ndarray:
        t = self._tables[k].get(x)
        if t is None:
            D = int(self.D[k])
            t = np.empty(2 * D + 1, dtype=complex)
            with ctx.workprec(128):                              # m·x exact, sin/cos to 128 bits: within ½ ulp
                ax = arb(x)
                for m in range(D + 1):
                    s, c = (ax * m).sin_cos()
                    t[D + m] = complex(float(c.mid()), float(s.mid()))
                    t[D - m] = t[D + m].conjugate()
            self._tables[k][x] = t
        return t

    def expi(self, c: np.ndarray) -> np.ndarray:
        """e^{iα_t·c} for a batch of centres (b x nz): b x T."""
        b = c.shape[0]
        E = None
        for g, keys, inv in self.groups:
            part = np.ones((b, keys.shape[0]), dtype=complex)
            for j, k in enumerate(g):
                tab = np.stack([self._table(k, float(x)) for x in c[:, k]])
                part *= np.take(tab, keys[:, j] + int(self.D[k]), axis=1)
            E = np.take(part, inv, axis=1) if E is None else E * np.take(part, inv, axis=1)
        return np.ones((b, self.T), dtype=complex) if E is None else E

    def _sym(self, flat: np.ndarray) -> np.ndarray:
        """(..., ne) upper-triangle entries -> (..., n, n) symmetric."""
        out = np.zeros(flat.shape[:-1] + (self.n, self.n))
        for e, (i, j) in enumerate(self.pairs):
            out[..., i, j] = flat[..., e]
            out[..., j, i] = flat[..., e]
        return out

    def value(self, z: np.ndarray) -> np.ndarray:
        """H at a batch of points (b x nz) -> b x n x n (floats)."""
        z = np.atleast_2d(np.asarray(z, float))
        E = np.exp(1j * (z @ self.alpha.T.astype(float)))
        return self._sym(np.real(E * self.w) @ self.S)

    # -- bounds on boxes -----------------------------------------------------------------------------
    def bound(self, lo: np.ndarray, hi: np.ndarray, threshold: float | None = None, searched: int = 0):
        """For boxes (b x nz each): proven upper bounds of λ_max(H) (b,), split scores (b x nz), the
        centres (b x nz) and λ_max(H(centre)) (floats, attained).

        With ``threshold`` (the search's settling level), a box whose Taylor bound is above it but within
        REFINE times its own slack (threshold − centre value) is bounded again by the local expansion
        (elgen.proof.trig_expand, elgen.proof.local_eig) and the smaller bound kept, once the search has bounded
        ``searched`` >= REFINE_AFTER boxes (a search that converges sooner is faster with Taylor boxes alone)."""
        ub, score, c, lam = self._taylor(np.atleast_2d(lo), np.atleast_2d(hi))
        if not self.refines or threshold is None or searched < REFINE_AFTER or self.T == 0:
            return ub, score, c, lam
        slack = threshold - lam
        pick = np.nonzero((ub > threshold) & (slack > 0) & (ub - lam <= REFINE * slack))[0]
        if len(pick):
            ub2, score2, _ = self.refine(np.atleast_2d(lo)[pick], np.atleast_2d(hi)[pick])
            better = ub2 < ub[pick]
            ub[pick] = np.minimum(ub[pick], ub2)
            score[pick[better]] = score2[better]
        return ub, score, c, lam

    # -- the local expansion (larger boxes) ----------------------------------------------------------
    @property
    def expansion(self) -> TermExpansion:
        if self._expansion is None:
            self._expansion = TermExpansion(self.alpha, self.w, self.ce, self.ent, self.ne, self.order)
            self._layout = Layout(self._expansion.mons)
        return self._expansion

    def local(self, lo: np.ndarray, hi: np.ndarray):
        """The boxes' expansions: (σ, ε, Cm (b x nm x n x n), magnitudes (b x nm), rad (b x n x n), natural-form
        radius (b x n x n))."""
        X = self.expansion
        c = 0.5 * (lo + hi)
        r = np.nextafter(np.maximum(hi - c, c - lo), np.inf)
        sig, eps = radii(r)
        Z = self.expi(c) * self.w
        C = X.coefficients(Z)
        mag = magnitudes(X.mons, sig, eps)
        rad = X.tail(sig, eps) + X.error(mag) + self.const_rad[None, :]
        w0, w1 = self.mom_w[0], self.mom_w[1]
        infl = 1 + 4 * (self.T + self.nz + 16) * U
        nat = np.minimum(2 * w0[None, :], r @ w1.T) * infl + X.errw[:, 0][None, :] + self.const_rad[None, :]
        return sig, eps, self._sym(np.moveaxis(C, 2, 1)), mag, self._sym(rad), self._sym(nat)

    def refine(self, lo: np.ndarray, hi: np.ndarray):
        """(proven upper bounds of λ_max(H), split scores, λ_max(H(centre))) by the local expansion."""
        sig, eps, Cm, mag, rad, nat = self.local(lo, hi)
        return lambda_max_bound(Cm, self._layout, mag, sig, eps, rad, nat)

    @property
    def kernel(self):
        """The compiled Taylor bound (elgen.proof.ckernel), or None (no C compiler, or a shape it does not take)."""
        if not hasattr(self, "_kernel"):
            from . import ckernel
            k = ckernel.TaylorKernel(self) if ckernel.available() else None
            self._kernel = k if k is not None and k.ok else None
        return self._kernel

    def _taylor(self, lo: np.ndarray, hi: np.ndarray):
        """The second-order Taylor bounds (module docstring): compiled C when available, else NumPy."""
        K = self.kernel if self.use_c else None
        if K is None:
            return self._taylor_numpy(lo, hi)
        c = 0.5 * (lo + hi)
        r = np.nextafter(np.maximum(hi - c, c - lo), np.inf)
        ub, score, lam = K.taylor(c, r)
        return ub, score, c, lam

    def _taylor_numpy(self, lo: np.ndarray, hi: np.ndarray):
        """The second-order Taylor bounds in NumPy."""
        b, n, nz = lo.shape[0], self.n, self.nz
        if self.T == 0 and not self.const_rad.any():            # H = 0 exactly
            return np.zeros(b), np.zeros((b, nz)), 0.5 * (lo + hi), np.zeros(b)
        c = 0.5 * (lo + hi)
        r = np.nextafter(np.maximum(hi - c, c - lo), np.inf)
        E = self.expi(c)
        Z = E * self.w
        Zr, Zi = Z.real, Z.imag
        val = Zr @ self.S                                        # b x ne
        grad = -np.asarray(Zi @ self.G).reshape(b, nz, self.ne)
        hess = -np.asarray(Zr @ self.Hs).reshape(b, len(self.k_pairs), self.ne)
        R3, R0, RR = self._radii(r)
        Hc = self._sym(val)
        Gm = self._sym(grad)                                     # b x nz x n x n
        Wm = self._sym(hess)                                     # b x npairs x n x n
        lam, V = np.linalg.eigh(Hc)
        ext = n - 1                                              # eigh sorts ascending: the extreme index
        Vt = np.swapaxes(V, -1, -2)
        B0 = Vt @ Hc @ V
        Tk = Vt[:, None] @ Gm @ V[:, None]
        Wk = Vt[:, None] @ Wm @ V[:, None]
        aV = np.abs(V)
        aVt = np.swapaxes(aV, -1, -2)
        R3t = aVt @ self._sym(R3 + RR) @ aV
        R0t = aVt @ self._sym(R0 + RR) @ aV
        crr = r[:, self.ki] * r[:, self.li] * self.ck            # b x npairs
        lin_rad = np.einsum("bkij,bk->bij", np.abs(Tk), r)
        quad_rad = np.einsum("bpij,bp->bij", np.abs(Wk), crr)
        off = lin_rad + quad_rad + R3t
        # the diagonal: exact per-coordinate maximum of t δ + ½ w δ² on [−r, r], the cross terms by |.|
        diag_idx = np.arange(n)
        t = Tk[:, :, diag_idx, diag_idx]                         # b x nz x n
        wdiag = Wk[:, self.kk][:, :, diag_idx, diag_idx]              # b x nz x n
        rk = r[:, :, None]
        inner = (wdiag < 0) & (np.abs(t) < -wdiag * rk)
        with np.errstate(divide="ignore", invalid="ignore"):
            one_d = np.where(inner, t * t / np.where(inner, -2 * wdiag, 1.0), np.abs(t) * rk + 0.5 * wdiag * rk * rk)
        cross = self.cross
        cross_rad = np.einsum("bpi,bp->bi", np.abs(Wk[:, cross][:, :, diag_idx, diag_idx]), crr[:, cross]) \
            if cross else np.zeros((b, n))
        inc3 = one_d.sum(axis=1) + cross_rad + R3t[:, diag_idx, diag_idx]
        inc0 = R0t[:, diag_idx, diag_idx]
        B0d = B0[:, diag_idx, diag_idx]
        mag = (np.abs(Hc).max(axis=(1, 2)) + np.einsum("bk,bk->b", np.abs(Gm).max(axis=(2, 3)), r)
               + np.einsum("bp,bp->b", np.abs(Wm).max(axis=(2, 3)), crr) + (R0 + R3 + RR).max(axis=1))
        eps_tr = 64 * n * n * U * mag * 4 + TINY
        Ud = B0d + np.minimum(inc3, inc0) + eps_tr[:, None]
        O = np.abs(B0) + np.minimum(off, R0t) + eps_tr[:, None, None]
        O[:, diag_idx, diag_idx] = 0.0
        lamB = comparison_bound(Ud, O)
        scale = np.abs(Ud).max(axis=1) + O.sum(axis=(1, 2))
        lamB = _up(lamB + 64 * n * n * U * scale)
        F = Vt @ V - np.eye(n)
        eps = np.sqrt((F * F).sum(axis=(1, 2))) * (1 + 8 * U) + 4 * n * (n + 2) * U
        with np.errstate(invalid="ignore"):
            ub = _up(np.where(lamB >= 0, lamB / (1 - eps), lamB / (1 + eps)))
        ub = np.where((eps < 0.5) & np.isfinite(ub), ub, np.inf)
        # split scores: the extreme row's linear coupling, its curvature, a share of the remainder
        s_lin = np.abs(Tk[:, :, ext, :]).sum(axis=2) * r
        s_quad = np.zeros((b, nz))
        for p, (k, l) in enumerate(self.k_pairs):
            v = np.abs(Wk[:, p, ext, ext]) * crr[:, p]
            s_quad[:, k] += v
            if l != k:
                s_quad[:, l] += v
        share = r * self.weight_k
        tot = share.sum(axis=1, keepdims=True)
        s_rem = R3t[:, ext, ext][:, None] * np.where(tot > 0, share / np.where(tot > 0, tot, 1), 1.0 / max(nz, 1))
        score = s_lin + s_quad + s_rem
        return ub, score, c, lam[:, -1]
