"""λ_max of a symmetric matrix function over a box, from its local expansion (elgen.proof.trig_expand).

On the box, H = Σ_κ C_κ mon_κ(s, e) + E with |E_ij| <= rad_ij, where s_k = sin δ_k ∈ [−σ_k, σ_k] and
e_k = 1 − cos δ_k ∈ [0, ε_k]. In the float eigenbasis V of C_0 = H(centre), B = VᵀHV = Σ_κ R_κ mon_κ + Vᵀ E V
with R_κ = Vᵀ C_κ V, and each entry of B is bounded on the box by its low-order model (orders 0, 1, 2: the
value, s_k, e_k and s_k s_l) plus |R_κ| |mon_κ| for the higher κ and |V|ᵀ rad |V| (all entrywise, in ``Hrot``).

The coefficients are kept as a ``LocalMatrix``: c0 + Σ_k L_k s_k + Σ_k E_k e_k + Σ_{k<l} X_kl s_k s_l + F,
|F| <= rem entrywise; products of LocalMatrix's keep orders <= 2 exactly (s_k s_k = 2e_k − e_k²) and bound the
rest entrywise. Two bounds of λ_max(B), the smaller kept:

* the comparison matrix (as elgen.proof.eigbasis): Ud_i >= B_ii on the box — each diagonal's model
  a·s + ½ sᵀWs, through e >= s²/2 for a negative e-coefficient and e <= s²/(2 − ε) for a positive one,
  maximised by elgen.proof.box_qp (the Lagrangian bound on the top two) — and O_ij >= |B_ij|; then the best
  2 x 2 compression and the Collatz–Wielandt bound of its Perron vector;
* the top pair: with S the indices of the two largest eigenvalues at the centre and R the rest,
  d >= λ_max(B_RR) on the box (the first bound on the sub-block) and τ_0 = λ_max(centre) > d, for every unit
  x = (x_S, x_R), 2|x_Sᵀ B_SR x_R| <= x_Sᵀ B_SR B_RS x_S/(τ − d) + (τ − d)‖x_R‖², so λ_max(B) <= τ as soon as
  λ_max(E) <= τ for E = B_SS + B_SR B_RS/(τ_0 − d) (a LocalMatrix product; the bound is then
  max(τ_0, max λ_max(E))). λ_max of the 2 x 2 E is max over φ of ½(E11 + E22) + ½(E11 − E22) cos φ +
  E12 sin φ, linear in (cos φ, sin φ): each of PAIR_ARCS arcs lies in the triangle of its ends and its tangents'
  intersection, so its maximum is at the 3 vertices, each a scalar model bounded over the box (the
  Lagrangian refinement on the PAIR_REFINE largest). This sees the eigenvectors of the top pair turning
  over the box, which a bound per entry pays for twice.

Finally λ_max(H) <= λ_max(B)/(1 − ε) (>= 0; else /(1 + ε)), ε >= ‖VᵀV − I‖₂.

Rounding: R_κ is computed in floats: |ΔR_κ| <= 2γ_n |V|ᵀ|C_κ||V|, summed over κ with |mon_κ| into Hrot;
every further sum of m non-negative terms is inflated by γ_m, every difference gets γ_m of its magnitudes.
"""
from __future__ import annotations

import math

import numpy as np

from . import box_qp

U = 2.0 ** -53
TINY = 1e-300


def _gamma(n: int) -> float:
    return 1.01 * n * U


def _up(v: np.ndarray) -> np.ndarray:
    return v + np.abs(v) * (4 * U) + TINY


class Layout:
    """Where the low orders sit among the monomials (elgen.proof.trig_expand.monomials)."""

    def __init__(self, mons: np.ndarray):
        nz = mons.shape[1]
        index = {tuple(k): i for i, k in enumerate(mons.tolist())}
        I = np.eye(nz, dtype=np.int64)
        self.nz = nz
        self.lin = np.array([index.get(tuple(I[k]), -1) for k in range(nz)], dtype=np.int64)
        self.quad = np.array([index.get(tuple(2 * I[k]), -1) for k in range(nz)], dtype=np.int64)
        self.pairs = [(k, l) for k in range(nz) for l in range(k + 1, nz)]
        self.cross = np.array([index.get(tuple(I[k] + I[l]), -1) for k, l in self.pairs], dtype=np.int64)
        order = mons.sum(axis=1)
        self.high = np.nonzero(order >= 3)[0]
        self.share = mons / np.maximum(order, 1)[:, None]          # how a monomial's size is shared by coordinates
        self.pk = np.array([k for k, _ in self.pairs], dtype=np.int64)
        self.pl = np.array([l for _, l in self.pairs], dtype=np.int64)


def _pick(R: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """R[:, idx] with idx = −1 (monomial absent) giving zeros."""
    out = R[:, np.maximum(idx, 0)]
    if np.any(idx < 0):
        out = out * (idx >= 0).reshape((1, -1) + (1,) * (R.ndim - 2))
    return out


def _compression(Ud: np.ndarray, O: np.ndarray) -> np.ndarray:
    """Best 2 x 2 compression bound over the splits S = {last k indices} (centre eigenvalues ascending)."""
    b, n = Ud.shape
    best = np.full(b, np.inf)
    for k in range(1, n + 1):
        S, R = slice(n - k, n), slice(0, n - k)
        a = (Ud[:, S] + O[:, S, S].sum(axis=2)).max(axis=1)
        if n - k:
            d = (Ud[:, R] + O[:, R, R].sum(axis=2)).max(axis=1)
            beta2 = (O[:, S, R] ** 2).sum(axis=(1, 2))
            v = 0.5 * (a + d) + np.sqrt(0.25 * (a - d) ** 2 + beta2)
        else:
            v = a
        best = np.minimum(best, v)
    return best


def _collatz(Ud: np.ndarray, O: np.ndarray) -> np.ndarray:
    """λ_max(K) <= max_i (Kx)_i / x_i for x > 0, K = diag(Ud) + O (non-negative off-diagonal)."""
    n = Ud.shape[1]
    K = O.copy()
    K[:, np.arange(n), np.arange(n)] = Ud
    out = np.full(K.shape[0], np.inf)
    fin = np.all(np.isfinite(K), axis=(1, 2))
    if not fin.any():
        return out
    Kf = K[fin]
    _, vec = np.linalg.eigh(Kf)
    x = np.abs(vec[:, :, -1]) + 1e-3 / math.sqrt(n)
    Kx = (Kf @ x[:, :, None])[:, :, 0]
    err = 2 * (n + 2) * U * (np.abs(Kf) @ x[:, :, None])[:, :, 0]
    out[fin] = _up((Kx + err) / x).max(axis=1)
    return out


def comparison_bound(Ud: np.ndarray, O: np.ndarray) -> np.ndarray:
    """λ_max bound of K = diag(Ud) + O (non-negative off-diagonal): the better of the 2 x 2 compression and
    Collatz–Wielandt bounds (not yet widened by the rounding of forming Ud and O)."""
    return np.minimum(_compression(Ud, O), _collatz(Ud, O))


def _sub_bound(Ud: np.ndarray, O: np.ndarray) -> np.ndarray:
    """λ_max bound of the comparison matrix (the better of compression and Collatz–Wielandt), rounded up."""
    v = comparison_bound(Ud, O)
    scale = np.abs(Ud).max(axis=1) + O.sum(axis=(1, 2))
    return _up(v + _gamma(4 * Ud.shape[1] + 8) * scale)


class LocalMatrix:
    """A matrix function on a box: c0 + Σ_k L_k s_k + Σ_k E_k e_k + Σ_{k<l} X_kl s_k s_l + F with |F| <= rem
    entrywise (b x n x n blocks; L, E: b x nz x n x n, X: b x npairs x n x n)."""

    def __init__(self, c0, L, E, X, rem, lay: Layout, sig, eps):
        self.c0, self.L, self.E, self.X, self.rem = c0, L, E, X, rem
        self.lay, self.sig, self.eps = lay, sig, eps
        self.ss = sig[:, lay.pk] * sig[:, lay.pl] if len(lay.pairs) else np.zeros((sig.shape[0], 0))

    def parts(self):
        """(|linear part|, |second-order part|) entrywise bounds on the box."""
        lin = np.einsum("bkij,bk->bij", np.abs(self.L), self.sig)
        sec = np.einsum("bkij,bk->bij", np.abs(self.E), self.eps)
        if len(self.lay.pairs):
            sec = sec + np.einsum("bpij,bp->bij", np.abs(self.X), self.ss)
        return lin, sec

    def bar(self) -> np.ndarray:
        lin, sec = self.parts()
        return np.abs(self.c0) + lin + sec + self.rem

    def block(self, rows, cols) -> "LocalMatrix":
        r, c = np.asarray(rows), np.asarray(cols)
        g = lambda a: a[..., r[:, None], c[None, :]]
        return LocalMatrix(g(self.c0), g(self.L), g(self.E), g(self.X), g(self.rem), self.lay, self.sig, self.eps)

    def scaled(self, f: np.ndarray) -> "LocalMatrix":
        """f (b,) >= 0 times the matrix (rounding added to rem)."""
        f0 = f[:, None, None]
        f1 = f[:, None, None, None]
        rem = f0 * self.rem + _gamma(2) * f0 * self.bar()
        return LocalMatrix(f0 * self.c0, f1 * self.L, f1 * self.E, f1 * self.X, rem, self.lay, self.sig, self.eps)

    def __add__(self, W: "LocalMatrix") -> "LocalMatrix":
        rem = self.rem + W.rem + _gamma(2) * (self.bar() + W.bar())
        return LocalMatrix(self.c0 + W.c0, self.L + W.L, self.E + W.E, self.X + W.X, rem, self.lay, self.sig, self.eps)

    def transpose(self) -> "LocalMatrix":
        t = lambda a: np.swapaxes(a, -1, -2)
        return LocalMatrix(t(self.c0), t(self.L), t(self.E), t(self.X), t(self.rem), self.lay, self.sig, self.eps)

    def __matmul__(self, W: "LocalMatrix") -> "LocalMatrix":
        """The product, its orders <= 2 exact (s_k s_k = 2e_k − e_k²), the rest bounded entrywise."""
        Y, lay = self, self.lay
        n = Y.c0.shape[-1]
        c0 = Y.c0 @ W.c0
        L = Y.c0[:, None] @ W.L + Y.L @ W.c0[:, None]
        LL = Y.L @ W.L                                                   # same coordinate: 2 e_k − e_k²
        E = Y.c0[:, None] @ W.E + Y.E @ W.c0[:, None] + 2 * LL
        if len(lay.pairs):
            X = (Y.c0[:, None] @ W.X + Y.X @ W.c0[:, None] + Y.L[:, lay.pk] @ W.L[:, lay.pl]
                 + Y.L[:, lay.pl] @ W.L[:, lay.pk])
        else:
            X = Y.X
        ly, sy = Y.parts()
        lw, sw = W.parts()
        rem = (np.einsum("bkij,bk->bij", np.abs(LL), self.eps * self.eps)
               + ly @ sw + sy @ lw + sy @ sw
               + Y.rem @ W.bar() + (Y.bar() - Y.rem) @ W.rem)
        rem = rem + _gamma(6 * n + 8) * (Y.bar() @ W.bar())
        return LocalMatrix(c0, L, E, X, rem * (1 + _gamma(4 * n + 8)), lay, self.sig, self.eps)


def local_from(C: np.ndarray, lay: Layout, mag: np.ndarray, sig: np.ndarray, eps: np.ndarray,
               rad: np.ndarray) -> LocalMatrix:
    """The LocalMatrix of expansion coefficients C (b x r x c x nm): orders <= 2 kept, the higher ones' magnitudes
    (|C_κ| |mon_κ|) and ``rad`` (b x r x c) in rem."""
    Cm = np.moveaxis(C, 3, 1)                                            # b x nm x r x c
    b, _, r, c = Cm.shape
    hi = np.einsum("bm,bmij->bij", mag[:, lay.high], np.abs(Cm[:, lay.high]))
    rem = (hi + rad) * (1 + _gamma(len(lay.high) + 4))
    return LocalMatrix(Cm[:, 0], _pick(Cm, lay.lin), _pick(Cm, lay.quad),
                       _pick(Cm, lay.cross) if len(lay.pairs) else np.zeros((b, 0, r, c)), rem, lay, sig, eps)


def _diagonal_models(B: LocalMatrix):
    """Each diagonal entry's model on the box, a·s + ½ sᵀWs plus a constant (e >= s²/2 for a negative e
    coefficient, e <= s²/(2 − ε) for a positive one when ε <= 1, else its bε in the constant): rows b·n."""
    b, n, _ = B.c0.shape
    lay = B.lay
    nz = lay.nz
    di = np.arange(n)
    a = np.moveaxis(B.L[:, :, di, di], 2, 1).reshape(b * n, nz)
    bd = np.moveaxis(B.E[:, :, di, di], 2, 1).reshape(b * n, nz)
    sig = np.repeat(B.sig, n, axis=0)
    eps = np.repeat(B.eps, n, axis=0)
    flat = (bd > 0) & (eps > 1.0)
    w = np.where(bd <= 0, bd, np.where(flat, 0.0, 2 * bd / (2 - np.minimum(eps, 1.0))))
    W = np.zeros((b * n, nz, nz))
    W[:, np.arange(nz), np.arange(nz)] = w
    if len(lay.pairs):
        x = np.moveaxis(B.X[:, :, di, di], 2, 1).reshape(b * n, len(lay.pairs))
        W[:, lay.pk, lay.pl] = x
        W[:, lay.pl, lay.pk] = x
    extra = np.where(flat, bd * eps, 0.0).sum(axis=1)
    base = (B.c0[:, di, di] + B.rem[:, di, di]).reshape(b * n)
    mag = (np.abs(B.c0[:, di, di]) + B.rem[:, di, di]).reshape(b * n) + extra
    return a, W, sig, base + extra, mag


def _finish(q: np.ndarray, const: np.ndarray, mag: np.ndarray) -> np.ndarray:
    return _up(const + q + _gamma(8) * (mag + np.abs(q)))


def _diagonal_bounds(B: LocalMatrix, refine: np.ndarray | None = None) -> np.ndarray:
    """Upper bounds of every diagonal entry on the box (b x n): the centre value plus the proven maximum of its
    quadratic model (elgen.proof.box_qp; its Lagrangian bound on the entries ``refine``, a b x n mask, default
    the top two) plus the rest."""
    b, n, _ = B.c0.shape
    a, W, sig, const, mag = _diagonal_models(B)
    if refine is None:
        refine = np.zeros((b, n), bool)
        refine[:, max(n - 2, 0):] = True
    q = box_qp.maximum_bound(a, W, sig, refine.reshape(b * n))
    return _finish(q, const, mag).reshape(b, n)


def _matrix_bound(B: LocalMatrix, nat: np.ndarray | None = None) -> np.ndarray:
    """λ_max bound of the LocalMatrix by the comparison matrix (diagonal bounds, off-diagonal magnitudes)."""
    n = B.c0.shape[-1]
    di = np.arange(n)
    Ud = _diagonal_bounds(B)
    lin, sec = B.parts()
    O = (np.abs(B.c0) + lin + sec + B.rem) * (1 + _gamma(4 * B.lay.nz + 8))
    if nat is not None:
        Ud = np.minimum(Ud, _up(B.c0[:, di, di] + nat[:, di, di]))
        O = np.minimum(O, (np.abs(B.c0) + nat) * (1 + _gamma(4)))
    O[:, di, di] = 0.0
    return _sub_bound(Ud, O)


PAIR_ARCS = 12        # the circle of φ = 2θ is covered by this many arcs, each inside a triangle
PAIR_REFINE = 4       # vertices per box whose bound gets the Lagrangian refinement


def _arc_vertices(m: int = PAIR_ARCS) -> np.ndarray:
    """3m points v (m arcs of [−π, π), each arc inside the triangle of its ends and its tangents' intersection)."""
    h = math.pi / m
    out = []
    for j in range(m):
        c = -math.pi + (2 * j + 1) * h
        out += [(math.cos(c - h), math.sin(c - h)), (math.cos(c + h), math.sin(c + h)),
                (math.cos(c) / math.cos(h), math.sin(c) / math.cos(h))]
    return np.array(out)


ARC_V = _arc_vertices()


def _pair_bound(B: LocalMatrix, lam: np.ndarray, Ud: np.ndarray, O: np.ndarray) -> np.ndarray:
    """λ_max bound from the top pair of eigenvalues treated together (module docstring)."""
    b, n, _ = B.c0.shape
    S = [n - 2, n - 1]
    E = B.block(S, S)
    if n > 2:
        R = list(range(n - 2))
        d = _sub_bound(Ud[:, R], O[:, R][:, :, R])
        tmin = lam[:, -1]
        live = tmin > d
        gap = np.where(live, tmin - d, 1.0)
        C = B.block(S, R)
        E = E + (C @ C.transpose()).scaled(1.0 / gap * (1 + 4 * U))
    else:
        live = np.ones(b, bool)
        tmin = np.full(b, -np.inf)
    # λ_max(E) = max over φ of ½(E11 + E22) + ½(E11 − E22) cos φ + E12 sin φ: on each arc at most its triangle's
    # vertices' values, each a scalar function of s bounded by its quadratic model
    V = ARC_V
    al = 0.5 * (1 + V[:, 0])
    be = 0.5 * (1 - V[:, 0])
    ga = V[:, 1]
    nv = len(V)

    def comb(a):                                         # a[..., 2, 2] -> a[..., nv]
        return (a[..., 0, 0, None] * al + a[..., 1, 1, None] * be + a[..., 0, 1, None] * ga)

    def flat(a):                                         # (b, [k,] nv) -> (b·nv, [k,] 1, 1)
        a = np.moveaxis(a, -1, 1)
        return a.reshape((b * nv,) + a.shape[2:] + (1, 1))
    c0 = flat(comb(E.c0))
    L = flat(comb(E.L))
    Ee = flat(comb(E.E))
    X = flat(comb(E.X))
    remv = (E.rem[..., 0, 0, None] * np.abs(al) + E.rem[..., 1, 1, None] * np.abs(be)
            + E.rem[..., 0, 1, None] * np.abs(ga))
    barE = E.bar()
    remv = remv + 1e-14 * (barE[..., 0, 0, None] + barE[..., 1, 1, None] + barE[..., 0, 1, None]) \
        + _gamma(6) * (np.abs(E.c0[..., 0, 0, None] * al) + np.abs(E.c0[..., 1, 1, None] * be)
                       + np.abs(E.c0[..., 0, 1, None] * ga) + remv)
    Hs = LocalMatrix(c0, L, Ee, X, flat(remv), B.lay, np.repeat(B.sig, nv, axis=0), np.repeat(B.eps, nv, axis=0))
    a, W, sg, const, mag = _diagonal_models(Hs)
    q = box_qp.separable(a, W, sg)
    sep = _finish(q, const, mag).reshape(b, nv)
    # the Lagrangian bound only where it can matter: the vertices with the largest separable bounds
    top = np.argsort(sep, axis=1)[:, -PAIR_REFINE:]
    rows = (np.arange(b)[:, None] * nv + top).ravel()
    q2 = np.minimum(q[rows], box_qp.lagrangian_shifts(a[rows], W[rows], sg[rows]))
    val = sep.reshape(b * nv).copy()
    val[rows] = _finish(q2, const[rows], mag[rows])
    v = val.reshape(b, nv).max(axis=1)
    v = np.maximum(v, tmin)                              # (the rest's coupling was taken at τ >= λ_max(centre))
    return np.where(live, v, np.inf)


def rotate(B: LocalMatrix, V: np.ndarray) -> LocalMatrix:
    """VᵀBV, coefficient by coefficient; rem becomes |V|ᵀ rem |V| plus the rounding 2γ_n |V|ᵀ bar(B) |V|."""
    n = V.shape[-1]
    Vt = np.swapaxes(V, 1, 2)
    aV = np.abs(V)
    aVt = np.swapaxes(aV, 1, 2)
    r1 = lambda a: Vt[:, None] @ a @ V[:, None]
    rem = (aVt @ B.rem @ aV + 2 * _gamma(n + 2) * (aVt @ B.bar() @ aV)) * (1 + _gamma(2 * n + 4))
    return LocalMatrix(Vt @ B.c0 @ V, r1(B.L), r1(B.E), r1(B.X), rem, B.lay, B.sig, B.eps)


def _bound_rotated(B: LocalMatrix, lam: np.ndarray, nat: np.ndarray | None, pair: bool) -> np.ndarray:
    """λ_max bound of B (in the centre's eigenbasis, eigenvalues ``lam`` ascending): the comparison matrix, and
    the top pair treated together."""
    b, n, _ = B.c0.shape
    nz = B.lay.nz
    lamB = _matrix_bound(B, nat)
    if pair and n >= 2 and nz:
        Ud = _diagonal_bounds(B)
        lin_, sec_ = B.parts()
        O = (np.abs(B.c0) + lin_ + sec_ + B.rem) * (1 + _gamma(4 * nz + 8))
        O[:, np.arange(n), np.arange(n)] = 0.0
        lamB = np.minimum(lamB, _pair_bound(B, lam, Ud, O))
    return lamB


def _unrotate(lamB: np.ndarray, V: np.ndarray) -> np.ndarray:
    """λ_max(H) from λ_max(VᵀHV) for the float eigenvectors V: /(1 − ε) (>= 0) or /(1 + ε), ε >= ‖VᵀV − I‖₂."""
    n = V.shape[-1]
    F = np.swapaxes(V, 1, 2) @ V - np.eye(n)
    epsV = np.sqrt((F * F).sum(axis=(1, 2))) * (1 + 8 * U) + 4 * n * (n + 2) * U
    with np.errstate(invalid="ignore"):
        ub = _up(np.where(lamB >= 0, lamB / (1 - epsV), lamB / (1 + epsV)))
    return np.where((epsV < 0.5) & np.isfinite(ub), ub, np.inf)


def _score(B: LocalMatrix, extra: np.ndarray | None = None) -> np.ndarray:
    """Split scores: what each coordinate adds to the top index's bound."""
    lay = B.lay
    t = B.c0.shape[-1] - 1
    score = (np.abs(B.L[:, :, t, t]) * B.sig + np.abs(B.E[:, :, t, t]) * B.eps
             + np.abs(B.L[:, :, t, :]).sum(axis=2) * B.sig)
    if extra is not None:
        score = score + extra
    if len(lay.pairs):
        v = np.abs(B.X[:, :, t, t]) * B.ss
        np.add.at(score, (slice(None), lay.pk), v)
        np.add.at(score, (slice(None), lay.pl), v)
    return score


def lambda_max_bound(Cm: np.ndarray, lay: Layout, mag: np.ndarray, sig: np.ndarray, eps: np.ndarray,
                     rad: np.ndarray, nat: np.ndarray | None = None, pair: bool = True):
    """Proven upper bounds of λ_max(H) on boxes, from the expansion's coefficient matrices.

    ``Cm`` (b x nm x n x n): Cm[:, 0] the centre's matrix; ``mag`` (b x nm) the monomials' magnitude bounds;
    ``sig``, ``eps`` (b x nz); ``rad`` (b x n x n) entrywise bound of what the expansion leaves out; ``nat``
    (b x n x n or None) an entrywise bound of |H − H(centre)| on the box (the natural form, for large boxes).
    The orders >= 3 are rotated before their magnitudes are taken (their cancellations in the eigenbasis count).
    Returns (bounds (b,), split scores (b x nz), λ_max(H(centre)) (b,))."""
    b, nm, n, _ = Cm.shape
    lam, V = np.linalg.eigh(Cm[:, 0])
    Vt = np.swapaxes(V, 1, 2)
    R = Vt[:, None] @ Cm @ V[:, None]                                   # b x nm x n x n
    aV = np.abs(V)
    aVt = np.swapaxes(aV, 1, 2)
    absC = np.einsum("bm,bmij->bij", mag, np.abs(Cm))
    erot = 2 * _gamma(n + 2) * (aVt @ absC @ aV)
    Rh = np.abs(R[:, lay.high]) * mag[:, lay.high, None, None]
    Hrot = (Rh.sum(axis=1) + aVt @ rad @ aV + erot) * (1 + _gamma(nm + 2 * n + 4))
    B = LocalMatrix(R[:, 0], _pick(R, lay.lin), _pick(R, lay.quad),
                    _pick(R, lay.cross) if len(lay.pairs) else np.zeros((b, 0, n, n)), Hrot, lay, sig, eps)
    natB = None if nat is None else aVt @ nat @ aV * (1 + _gamma(2 * n + 4)) + erot
    ub = _unrotate(_bound_rotated(B, lam, natB, pair), V)
    t = n - 1
    extra = Rh[:, :, t, t] @ lay.share[lay.high]
    return ub, _score(B, extra), lam[:, -1]


def lambda_max_local(G: LocalMatrix, pair: bool = True):
    """Proven upper bounds of λ_max of a LocalMatrix on its boxes (rotated into its centre's eigenbasis first).
    Returns (bounds (b,), split scores (b x nz), λ_max at the centre (b,))."""
    lam, V = np.linalg.eigh(G.c0)
    B = rotate(G, V)
    ub = _unrotate(_bound_rotated(B, lam, None, pair), V)
    return ub, _score(B), lam[:, -1]
