"""The matrices whose largest eigenvalue gives each bound, in exact trigonometric form (elgen.proof.trigpoly):

    k_M:  λ_max(M(q))                      k_m:  −λ_max(−M(q))
    k_g:  √λ_max(g(q)ᵀg(q))  (1 x 1)
    k_C:  √λ_max(Σ_j C_jᵀ C_j),  C(q, q̇) = Σ_j q̇_j C_j(q)

For k_C the matrix is an unfolding of the tensor C_ikj: for unit d, w,
‖C(q, d)w‖ = ‖Σ_j d_j C_j w‖ <= Σ_j |d_j| ‖C_j w‖ <= ‖d‖ (Σ_j ‖C_j w‖²)^½ = (wᵀ Σ_j C_jᵀC_j w)^½, so its
square root bounds k_C from above without branching on the direction of q̇ (its maximum over q is
within about 17 % of k_C on the UR5e; elgen.proof.model_bounds also runs the exact search when it is
small). Products are formed exactly on the Laurent forms.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from .trig_box import TrigMatrix
from .trigpoly import NotTrig, _Laurent, _q, laurent_outputs, series_add, series_of

MAX_TERMS = 400_000        # exact series larger than this are left to the general interval evaluation
MAX_TERMS_C = 60_000       # C's series: Σ_j C_jᵀC_j has up to the square of its terms per entry


class TrigForms:
    """Builds the TrigMatrix of each bound for one agent (parameters substituted), lazily; ``reason``
    says why a form is not available (not a trigonometric polynomial, too large)."""

    def __init__(self, M: ca.SX, C: ca.SX, g: ca.SX, q: ca.SX, dq: ca.SX):
        self.M, self.C, self.g, self.q, self.dq = M, C, g, q, dq
        self.p = q.numel()
        self._cache: dict = {}
        self.reason: dict[str, str] = {}

    def matrix(self, name: str) -> TrigMatrix | None:
        if name not in self._cache:
            try:
                self._cache[name] = self._build(name)
            except NotTrig as exc:
                self.reason[name] = f"not a trigonometric polynomial in q ({exc})"
                self._cache[name] = None
        return self._cache[name]

    def mc_walk(self):
        """(walker, Laurent forms of vec(M), of vec(C)) in one context with q̇ as polynomial variables (cached)."""
        if "_mc" not in self._cache:
            w, outs = laurent_outputs(ca.Function("MC", [self.q, self.dq], [ca.densify(ca.vec(self.M)),
                                                                            ca.densify(ca.vec(self.C))]), 0, (1,))
            self._cache["_mc"] = (w, outs[0], outs[1])
        return self._cache["_mc"]

    def c_slices(self):
        """(walker, Cj) with Cj[j][i + p k] the Laurent form of (C_j)_ik, C(q, q̇) = Σ_j q̇_j C_j(q); raises NotTrig
        when C is not linear and homogeneous in q̇ or its series is too large for forming products of it."""
        if "_cj" in self._cache:
            return self._cache["_cj"]
        p = self.p
        w, _, outs = self.mc_walk()
        size = sum(len(v.A) + len(v.B) for v in outs)    # >= its number of terms: checked before converting it
        if size > 2 * MAX_TERMS_C:
            raise NotTrig(f"C's exact series has about {size // 2} terms or more, more than {MAX_TERMS_C} for "
                          "forming Σ_j C_jᵀC_j")
        for v in outs:                                   # C must be linear and homogeneous in q̇
            for (_, e) in series_of(v, w.p):
                if sum(e) != 1:
                    raise NotTrig("C(q, dq) is not linear and homogeneous in dq")
        total = sum(len(series_of(v, w.p)) for v in outs)
        if total > MAX_TERMS_C:
            raise NotTrig(f"C's exact series has {total} terms, more than {MAX_TERMS_C} for forming Σ_j C_jᵀC_j")
        Cj = [[_Laurent(v.A.derivative(w.p + j), v.B.derivative(w.p + j), v.shift) for v in outs] for j in range(p)]
        self._cache["_cj"] = (w, Cj)
        return w, Cj

    def weighted(self, R: np.ndarray) -> TrigMatrix:
        """K(q) R K(q)ᵀ (p x p) for a symmetric p² x p² R of floats (taken exactly), K the unfolding of C with
        K_{i,(j,k)} = (C_j)_ik (elgen.proof.lifted): Y_la = Σ_b R_ab K_lb, then (K R Kᵀ)_il = Σ_a K_ia Y_la."""
        w, Cj = self.c_slices()
        p = self.p
        N = p * p
        K = [[Cj[a // p][i + p * (a % p)] for a in range(N)] for i in range(p)]
        Rq = [[_q(float(R[a, b])) for b in range(N)] for a in range(N)]
        Y = []
        for l in range(p):
            row = []
            for a in range(N):
                acc = w.const(0)
                for b in range(N):
                    if Rq[a][b] != 0:
                        acc = w.add(acc, w.scale(K[l][b], Rq[a][b]))
                row.append(acc)
            Y.append(row)
        ent = {}
        for l in range(p):
            for i in range(l + 1):
                acc = w.const(0)
                for a in range(N):
                    acc = w.add(acc, w.mul(K[i][a], Y[l][a]))
                ent[(i, l)] = series_of(acc, w.p)
        return TrigMatrix(p, ent, p)

    def _series(self, expr: ca.SX, inputs, poly=()):
        w, outs = laurent_outputs(ca.Function("F", inputs, [ca.densify(ca.vec(expr))]), 0, poly)
        return w, outs[0]

    def _check_size(self, name: str, series: list[dict]) -> None:
        total = sum(len(s) for s in series)
        if total > MAX_TERMS:
            raise NotTrig(f"its exact series has {total} terms, more than {MAX_TERMS}")

    def _build(self, name: str) -> TrigMatrix:
        p = self.p
        if name in ("k_M", "k_m"):
            w, outs = self._series(self.M, [self.q])
            ser = [series_of(v, w.p) for v in outs]
            self._check_size(name, ser)
            # the exact symmetric part (xᵀMx sees only it; eigvalsh would read one triangle)
            ent = {(i, j): ser[i + p * j] if ser[i + p * j] == ser[j + p * i] else
                   {k: (v[0] / 2, v[1] / 2) for k, v in series_add(ser[i + p * j], ser[j + p * i]).items()}
                   for j in range(p) for i in range(j + 1)}
            return TrigMatrix(p, ent, p, sign=-1 if name == "k_m" else 1, refine=True)
        if name == "k_g":
            w, outs = self._series(self.g, [self.q])
            acc = w.const(0)
            for v in outs:
                acc = w.add(acc, w.mul(v, v))
            return TrigMatrix(1, {(0, 0): series_of(acc, w.p)}, p)
        w, Cj = self.c_slices()
        ent = {}
        for l in range(p):
            for k in range(l + 1):
                acc = w.const(0)
                for j in range(p):
                    for i in range(p):                   # (C_jᵀ C_j)_kl = Σ_i (C_j)_ik (C_j)_il
                        acc = w.add(acc, w.mul(Cj[j][i + p * k], Cj[j][i + p * l]))
                ent[(k, l)] = series_of(acc, w.p)
        return TrigMatrix(p, ent, p)


def tensor_norm(Cj: np.ndarray, starts: int = 8, iters: int = 300, seed: int = 0) -> tuple[float, np.ndarray]:
    """max over unit d of σ_max(Σ_j d_j C_j) at one q (alternating maximisation from several starts);
    returns (σ_max(C(q, d)), d) for the best d found: a value attained at (q, d)."""
    p = Cj.shape[0]
    rng = np.random.default_rng(seed)
    best, best_d = -1.0, np.eye(p)[0]
    for s in range(starts):
        d = rng.normal(size=p) if s else np.ones(p)
        d /= np.linalg.norm(d)
        for _ in range(iters):
            K = np.einsum("j,jik->ik", d, Cj)
            Uu, S, Vt = np.linalg.svd(K)
            u, x = Uu[:, 0], Vt[0]
            d2 = np.einsum("jik,i,k->j", Cj, u, x)
            nd = np.linalg.norm(d2)
            if nd == 0:
                break
            d = d2 / nd
        val = float(np.linalg.svd(np.einsum("j,jik->ik", d, Cj), compute_uv=False)[0])
        if val > best:
            best, best_d = val, d
    return best, best_d
