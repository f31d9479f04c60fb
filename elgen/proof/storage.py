"""k_M and k_m of a revolute serial chain from a quadratic storage of its kinetic energy (no search over q).

elgen.model.rigid_body builds 2T = vᵀM(q)v = Σ_k ξ_kᵀ𝕄_kξ_k + Σ_k a_k v_k² with the body twists
ξ_k = X_k(q_k) ξ_{k−1} + s_k v_k, ξ_0 = 0 (X_k the twist transform of joint k, s_k = (axis, 0), 𝕄_k the
spatial inertia, a_k the armature). Read backwards, this is a chain of stages, and the largest value of the
tail Σ_{j>=k} ξ_jᵀ𝕄_jξ_j − (t − a_j)v_j² over q_k..q_n, v_k..v_n is a function of ξ_{k−1} alone. A quadratic
storage ξᵀQ_kξ that bounds it is checked one joint at a time: with Q_{n+1} = 0, P_k = 𝕄_k + Q_{k+1} and
A_k(θ) = [X_k(θ), s_k], if for k >= 2 and every θ in joint k's range

    L_k(θ) = σ (blkdiag(Q_k, t − a_k) − A_k(θ)ᵀ P_k A_k(θ)) ⪰ 0,   and   σ (t − a_1 − s_1ᵀ P_1 s_1) >= 0,

then, by induction from the tip, σ (t|v|² − vᵀM(q)v) >= 0 for every q in the box and every v: σ = +1 proves
λ_max(M(q)) <= t (k_M), σ = −1 proves λ_min(M(q)) >= t (k_m). Nothing is assumed of Q_k.

An SDP (CVXPY, Clarabel) chooses t and Q_k with the L_k imposed at sample angles, refined by cutting planes
at the angles where a dense float check finds λ_min(L_k) smallest. It only chooses. The proof is a 1-D
check per joint in ball arithmetic (python-flint arb), with the SDP's floats taken as exact: L_k is a
trigonometric polynomial of degree 2, L_k = F0 + F1 cos θ + G1 sin θ + F2 cos 2θ + G2 sin 2θ, so on
θ = m + δ, |δ| <= h, L_k = L_k(m) + δ L_k'(m) + R with ‖R‖₂ <= ½ h² (‖(F1, G1)‖_F + 4 ‖(F2, G2)‖_F), and
λ_min of the affine part is concave in δ: its minimum over [−h, h] is at ±h. Both ends are proven positive
definite, after subtracting the remainder, by a Cholesky factorisation in ball arithmetic; an interval that
fails is halved. For the one model elgen builds: the same snapped rotations and axes, the same parameters.
"""
from __future__ import annotations

import copy
import heapq
import math
import time
from dataclasses import dataclass

import numpy as np
from flint import arb, arb_mat

from .ball import float_down, float_up
from .spectral import positive_definite

SAMPLES = 48            # sample angles per joint in the first SDP
CHECK_GRID = 721        # angles per joint of the float check that places cutting planes
ROUNDS = 8              # SDP solves at most
MARGIN = 2e-6           # L_k >= MARGIN · t · I at the samples (room for the proof between them) ...
SOLVER_FLOOR = 1e-7     # ... and at least this times λ_max(M) (the SDP's solutions are this accurate)
PIECE = 0.5             # first split of a joint's range (rad; the check needs b − a <= π)
MIN_WIDTH = 1e-9        # an interval this narrow that fails ends the proof (not proven)
MAX_INTERVALS = 200_000
_PAIRS6 = [(i, j) for j in range(6) for i in range(j + 1)]
_TRI7 = tuple(np.array(x) for x in zip(*[(i, j) for j in range(7) for i in range(j + 1)]))   # Clarabel's svec order


@dataclass
class StorageBound:
    """A proven k_M (sense 'upper') or k_m ('lower') of a chain, or the reason there is none."""

    sense: str
    proven: float | None
    intervals: int                # 1-D intervals proven positive definite
    rounds: int                   # SDP solves
    seconds: float
    reason: str = ""
    Q: list | None = None          # the storages Q_2..Q_n proven (index k: joint k + 1's; Q[0] unused)

    @property
    def ok(self) -> bool:
        return self.proven is not None


def _skew(p):
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])


def spatial_inertia_float(pi: np.ndarray) -> np.ndarray:
    """elgen.proof.structure.spatial_inertia in floats (each entry is one parameter or its negation: exact)."""
    from .structure import spatial_inertia
    return np.array([[float(x.mid()) for x in row] for row in spatial_inertia(pi)])


def _fro(X: arb_mat) -> arb:
    tot = arb(0)
    for i in range(X.nrows()):
        for j in range(X.ncols()):
            tot += X[i, j] * X[i, j]
    return tot.sqrt()


def interval_positive(F, a: float, b: float, remainder: bool = True) -> bool:
    """Proven: L(θ) = F0 + F1 cos θ + G1 sin θ + F2 cos 2θ + G2 sin 2θ ⪰ 0 for every θ in [a, b]
    (b − a <= π). About m = (a + b)/2, with u = sin δ, e = 1 − cos δ (exactly, cos 2δ = 1 − 4e + 2e² and
    sin 2δ = 2u(1 − e)): L = L0 + u (D1 + 2 D2) − e (C1 + 4 C2) + [2e² C2 − 2ue D2], where C_j, D_j are the
    degree-j parts turned to m. The bracket's norm is at most 2ε² ‖C2‖_F + 2σε ‖D2‖_F for |u| <= σ = sin h,
    0 <= e <= ε = 1 − cos h; λ_min of the affine rest is concave in (u, e), so the four corners decide."""
    F0, F1, G1, F2, G2 = F
    m = 0.5 * (a + b)
    h = arb(max(float_up(arb(b) - arb(m)), float_up(arb(m) - arb(a))))
    am = arb(m)
    c, s = am.cos(), am.sin()
    c2, s2 = (2 * am).cos(), (2 * am).sin()
    C1, D1 = F1 * c + G1 * s, G1 * c - F1 * s
    C2, D2 = F2 * c2 + G2 * s2, G2 * c2 - F2 * s2
    L0 = F0 + C1 + C2
    Lu, Le = D1 + D2 * 2, -(C1 + C2 * 4)
    sig, eps = h.sin(), 1 - h.cos()
    rem = (eps * eps * _fro(C2) + sig * eps * _fro(D2)) * 2 if remainder else arb(0)
    n = L0.nrows()
    for u in (sig, -sig):
        for e in (arb(0), eps):
            E = L0 + Lu * u + Le * e
            if not positive_definite([[E[i, j] - (rem if i == j else 0) for j in range(n)] for i in range(n)]):
                return False
    return True


class _Stage:
    """Joint k's twist transform X(θ) = X_0 + X_c cos θ + X_s sin θ and s = (axis, 0), in floats and balls.

    R(θ) = R0 (C_cos cos θ + C_sin sin θ + C_1), X = [[Rᵀ, 0], [−Rᵀ[p0]×, Rᵀ]] (elgen.model.rigid_body:
    ω_k = Rᵀω_{k−1} + a v_k, v_k = Rᵀ(v_{k−1} + ω_{k−1} × p0))."""

    def __init__(self, body):
        from ..model.rigid_body import joint_frame, rotation_terms
        R0, p0, axis = joint_frame(body)
        self.s = np.concatenate([axis, np.zeros(3)])
        parts_f, parts_b = [], []
        for C in rotation_terms(body.axis):                    # C_cos, C_sin, C_1
            Rb = arb_mat(R0.tolist()) * arb_mat(C.tolist())    # exact floats, enclosed product
            Rtb = Rb.transpose()
            Pb = arb_mat(_skew(p0).tolist())
            low = -(Rtb * Pb)
            Xb = arb_mat(6, 6)
            for i in range(3):
                for j in range(3):
                    Xb[i, j] = Rtb[i, j]
                    Xb[3 + i, 3 + j] = Rtb[i, j]
                    Xb[3 + i, j] = low[i, j]
            parts_b.append(Xb)
            parts_f.append(np.array([[float(Xb[i, j].mid()) for j in range(6)] for i in range(6)]))
        self.Xc, self.Xs, self.X0 = parts_f
        self.Xc_b, self.Xs_b, self.X0_b = parts_b

    def A(self, theta: np.ndarray) -> np.ndarray:
        """A(θ) = [X(θ), s] for an array of angles: (len θ, 6, 7)."""
        th = np.asarray(theta, float)[:, None, None]
        X = self.X0[None] + self.Xc[None] * np.cos(th) + self.Xs[None] * np.sin(th)
        s = np.broadcast_to(self.s[None, :, None], (len(theta), 6, 1))
        return np.concatenate([X, s], axis=2)


class ChainStorage:
    """The storage certificate's data for one parameter row of a revolute chain (elgen.urdf.SerialChain)."""

    def __init__(self, chain, row: np.ndarray, armature: bool, lo: np.ndarray, hi: np.ndarray):
        n = chain.dof
        if any(b.kind != "revolute" for b in chain.bodies):
            raise ValueError("the storage certificate needs revolute joints only")
        self.n = n
        row = np.asarray(row, float)
        self.Mk = [spatial_inertia_float(row[10 * k:10 * k + 10]) for k in range(n)]
        self.a = row[10 * n:11 * n].copy() if armature else np.zeros(n)
        self.stages = [_Stage(b) for b in chain.bodies]
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)

    # -- the matrix M(q) the certificate is about (for tests: it must equal the model's) -------------------
    def M(self, q: np.ndarray) -> np.ndarray:
        J = np.zeros((6, self.n))
        M = np.diag(self.a)
        for k, st in enumerate(self.stages):
            J = st.A(np.array([q[k]]))[0, :, :6] @ J
            J[:, k] += st.s
            M = M + J.T @ self.Mk[k] @ J
        return M

    def witness(self, sb: "StorageBound", polish: int = 2000) -> tuple[float, np.ndarray]:
        """(λ, q): a configuration where λ_max(M) (sense 'upper'; λ_min for 'lower') comes close to the proven
        bound. Where the storage is tight its conditions bind: q_k = argmin over a grid of λ_min(L_k); then a
        short Nelder–Mead polish inside the box. An attained value, not a bound."""
        from scipy.optimize import minimize
        sigma = 1 if sb.sense == "upper" else -1
        q = 0.5 * (self.lo + self.hi)
        for k in range(1, self.n):
            grid = np.linspace(self.lo[k], self.hi[k], 2 * CHECK_GRID)
            q[k] = grid[np.argmin(np.linalg.eigvalsh(self._L(k, grid, sb.proven, sb.Q, sigma))[:, 0])]

        def value(x):
            lam = np.linalg.eigvalsh(self.M(np.clip(x, self.lo, self.hi)))
            return float(lam[-1]) if sigma > 0 else float(lam[0])
        if polish and self.n > 1:
            r = minimize(lambda x: -sigma * value(x), q, method="Nelder-Mead",
                         options={"maxiter": polish, "xatol": 1e-10, "fatol": 1e-15})
            if float(r.fun) <= -sigma * value(q):
                q = np.clip(r.x, self.lo, self.hi)
        return value(q), q

    # -- the SDP that chooses t and Q_k ---------------------------------------------------------------------
    def _L(self, k: int, theta: np.ndarray, t: float, Q: list, sigma: float) -> np.ndarray:
        A = self.stages[k].A(theta)
        P = self.Mk[k] + Q[k + 1]
        D = np.zeros((7, 7))
        D[:6, :6] = Q[k]
        D[6, 6] = t - self.a[k]
        return sigma * (D[None] - np.einsum("nij,ik,nkl->njl", A, P, A))

    def _solve(self, samples: list, sigma: float, margin: float):
        """min σt over t, Q_2..Q_n with L_k(θ) ⪰ margin·I at the samples (Clarabel, PSD triangle cones).
        Variables x = (t, the upper triangles of Q_2..Q_n); each cone holds svec(L_k(θ) − margin·I)."""
        import clarabel
        from scipy import sparse
        n = self.n
        nv = 1 + 21 * (n - 1)
        E = np.zeros((21, 6, 6))
        for v, (i, j) in enumerate(_PAIRS6):
            E[v, i, j] = E[v, j, i] = 1.0
        def col(k):                                     # Q_k's first variable (stages 2..n: k = 1..n−1)
            return 1 + 21 * (k - 1)
        rows_A, rows_b, cones = [], [], []
        s1 = self.stages[0].s                          # base: σ(t − a_1 − s_1ᵀ(𝕄_1 + Q_2)s_1) >= 0
        a_row = np.zeros(nv)
        a_row[0] = sigma
        a_row[col(1):col(1) + 21] = -sigma * np.einsum("i,vij,j->v", s1, E, s1)
        rows_A.append(-a_row[None])
        rows_b.append(np.array([sigma * (-self.a[0] - s1 @ self.Mk[0] @ s1)]))
        cones.append(clarabel.NonnegativeConeT(1))
        iu, ju = _TRI7
        scale = np.where(iu == ju, 1.0, math.sqrt(2.0))
        for k in range(1, n):
            A = self.stages[k].A(samples[k])                               # (N, 6, 7)
            N = len(A)
            G = np.zeros((N, nv, 7, 7))
            const = -np.einsum("nia,ij,njb->nab", A, self.Mk[k], A)
            const[:, 6, 6] -= self.a[k]
            G[:, 0, 6, 6] = 1.0
            G[:, col(k):col(k) + 21, :6, :6] = E[None]
            if k + 1 < n:
                G[:, col(k + 1):col(k + 1) + 21] = -np.einsum("nia,vij,njb->nvab", A, E, A)
            const, G = sigma * const, sigma * G
            const[:, np.arange(7), np.arange(7)] -= margin
            rows_b.append((const[:, iu, ju] * scale).reshape(-1))
            rows_A.append(-(G[:, :, iu, ju] * scale).transpose(0, 2, 1).reshape(-1, nv))
            cones += [clarabel.PSDTriangleConeT(7)] * N
        Am = sparse.csc_matrix(np.vstack(rows_A))
        b = np.concatenate(rows_b)
        q = np.zeros(nv)
        q[0] = sigma
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        sol = clarabel.DefaultSolver(sparse.csc_matrix((nv, nv)), q, Am, b, cones, settings).solve()
        if str(sol.status) not in ("Solved", "AlmostSolved"):
            return None
        x = np.asarray(sol.x, float)
        Q = [None]
        for k in range(1, n):
            Qk = np.zeros((6, 6))
            for v, (i, j) in enumerate(_PAIRS6):
                Qk[i, j] = Qk[j, i] = x[col(k) + v]
            Q.append(Qk)
        Q.append(np.zeros((6, 6)))
        return float(x[0]), Q

    def _worst(self, k: int, t: float, Q: list, sigma: float) -> tuple[float, np.ndarray]:
        """The float check: min over a dense grid of λ_min(L_k), and the grid's local minimisers."""
        grid = np.linspace(self.lo[k], self.hi[k], CHECK_GRID)
        lam = np.linalg.eigvalsh(self._L(k, grid, t, Q, sigma))[:, 0]
        inner = np.r_[True, lam[1:-1] <= np.minimum(lam[:-2], lam[2:]), True]
        return float(lam.min()), grid[inner & (lam < np.quantile(lam, 0.1))]

    # -- the proof ------------------------------------------------------------------------------------------
    def _coefficients(self, k: int, t: arb, Q: list, sigma: int):
        """F0, F1, G1, F2, G2 of L_k(θ) as 7 x 7 ball matrices (the floats of Q, t exact)."""
        st = self.stages[k]

        def ext(X):
            A = arb_mat(6, 7)
            for i in range(6):
                for j in range(6):
                    A[i, j] = X[i, j]
            return A
        S = arb_mat(6, 7)
        for i in range(6):
            S[i, 6] = arb(float(st.s[i]))
        A0, Ac, As = ext(st.X0_b) + S, ext(st.Xc_b), ext(st.Xs_b)
        P = arb_mat(self.Mk[k].tolist()) + arb_mat(Q[k + 1].tolist())      # P_k = 𝕄_k + Q_{k+1} exactly
        D = arb_mat(7, 7)
        for i in range(6):
            for j in range(6):
                D[i, j] = arb(float(Q[k][i, j]))
        D[6, 6] = t - arb(float(self.a[k]))

        def sym(X, Y):
            return X.transpose() * P * Y + Y.transpose() * P * X
        half = arb(0.5)
        cc, ss, cs = Ac.transpose() * P * Ac, As.transpose() * P * As, sym(Ac, As)
        F0 = D - A0.transpose() * P * A0 - (cc + ss) * half        # c² = (1 + cos 2θ)/2, s² = (1 − cos 2θ)/2
        F1, G1 = -sym(A0, Ac), -sym(A0, As)
        F2, G2 = -(cc - ss) * half, -cs * half                      # c s = sin 2θ / 2
        if sigma < 0:
            F0, F1, G1, F2, G2 = (-X for X in (F0, F1, G1, F2, G2))
        return F0, F1, G1, F2, G2

    def _prove_stage(self, k: int, t: arb, Q: list, sigma: int) -> tuple[bool, int, float]:
        """L_k(θ) ⪰ 0 on joint k's whole range? (proven, intervals, where it failed or nan)."""
        F = self._coefficients(k, t, Q, sigma)
        lo, hi = float(self.lo[k]), float(self.hi[k])
        pieces = max(1, math.ceil((hi - lo) / PIECE))
        cuts = [lo + (hi - lo) * i / pieces for i in range(pieces)] + [hi]
        stack = [(cuts[i], cuts[i + 1]) for i in reversed(range(pieces))]
        count = 0
        while stack:
            a, b = stack.pop()
            count += 1
            if count > MAX_INTERVALS:
                return False, count, a
            if interval_positive(F, a, b):
                continue
            m = 0.5 * (a + b)
            if b - a < MIN_WIDTH:
                return False, count, m
            stack.append((m, b))
            stack.append((a, m))
        return True, count, math.nan

    def prove(self, sense: str, progress=None) -> StorageBound:
        t0 = time.perf_counter()
        sigma = 1 if sense == "upper" else -1
        n = self.n
        if n == 1:                                             # M = s_1ᵀ𝕄_1 s_1 + a_1: a constant
            v = arb(float(self.stages[0].s @ self.Mk[0] @ self.stages[0].s)) + arb(float(self.a[0]))
            val = float_up(v) if sigma > 0 else float_down(v)
            return StorageBound(sense, val, 0, 0, time.perf_counter() - t0)
        samples = [np.linspace(self.lo[k], self.hi[k], SAMPLES) for k in range(n)]
        rng = np.random.default_rng(0)
        lam = [np.linalg.eigvalsh(self.M(q))[[0, -1]] for q in rng.uniform(self.lo, self.hi, (64, n))]
        size = max(l[-1] for l in lam)
        own = size if sigma > 0 else min(l[0] for l in lam)
        margin = max(MARGIN * abs(own), SOLVER_FLOOR * size, 1e-300)   # the bound's own size, above the SDP's accuracy
        rounds = 0
        tot = 0
        why = f"no storage proven in {ROUNDS} SDP solves"
        while rounds < ROUNDS:
            rounds += 1
            sol = self._solve(samples, sigma, margin)
            if sol is None:
                why = "the SDP found no storage"
                break
            t, Q = sol
            worst = [self._worst(k, t, Q, sigma) for k in range(1, n)]
            low = min(w[0] for w in worst)
            if low < 0.25 * margin and rounds < ROUNDS:
                for k, (lam, th) in enumerate(worst, start=1):
                    if lam < 0.5 * margin:
                        samples[k] = np.sort(np.r_[samples[k], th])
                continue
            # the proof. t enters every L_k through σ(t − a_k) only, so raising σt keeps them; the base
            # condition then fixes t at no less (σ) than a_1 + s_1ᵀ(𝕄_1 + Q_2)s_1, enclosed in balls
            s1 = arb_mat([[float(x)] for x in self.stages[0].s])
            need = arb(float(self.a[0])) + (s1.transpose() * (arb_mat(self.Mk[0].tolist()) + arb_mat(Q[1].tolist()))
                                            * s1)[0, 0]
            tval = max(float(t), float_up(need)) if sigma > 0 else min(float(t), float_down(need))
            tb = arb(tval)
            good = True
            for k in range(1, n):
                ok, cnt, where = self._prove_stage(k, tb, Q, sigma)
                tot += cnt
                if not ok:
                    good = False
                    why = f"joint {k + 1}'s condition failed near q = {where:.6g}"
                    samples[k] = np.sort(np.r_[samples[k], where])
                    margin *= 4
                    break
            if good:
                if progress:
                    progress(f"storage certificate: {'λ_max' if sigma > 0 else 'λ_min'}(M) "
                             f"{'<=' if sigma > 0 else '>='} {tval:.7g} ({rounds} SDP solves, {tot} intervals)")
                return StorageBound(sense, tval, tot, rounds, time.perf_counter() - t0, Q=Q)
        return StorageBound(sense, None, tot, rounds, time.perf_counter() - t0, reason=why)


    def restricted(self, lo: np.ndarray, hi: np.ndarray) -> "ChainStorage":
        """The same chain over a sub-box of the joint ranges."""
        out = copy.copy(self)
        out.lo, out.hi = np.asarray(lo, float), np.asarray(hi, float)
        return out

    def prove_split(self, sense: str, budget: float, tol: float = 1e-3, attained: float | None = None,
                    progress=None, max_boxes: int = 10_000) -> tuple["StorageBound", float, np.ndarray, int]:
        """Best-first over sub-boxes of q_2..q_n, each bounded by its own certificate (a child whose
        certificate fails keeps its parent's). The largest bound among the leaves, which cover the box, is
        proven. Stops when it is within ``tol`` of the best value attained (witnesses, or ``attained``) or
        after ``budget`` seconds or ``max_boxes`` certificates. Returns (bound, attained, its q, boxes)."""
        t0 = time.perf_counter()
        sigma = 1 if sense == "upper" else -1
        root = self.prove(sense)
        if not root.ok:
            return root, math.nan, 0.5 * (self.lo + self.hi), 1
        best, best_q = self.witness(root)
        if attained is not None and sigma * attained > sigma * best:
            best = attained
        heap = [(-sigma * root.proven, 0, self.lo.copy(), self.hi.copy())]
        count, intervals, rounds = 1, root.intervals, root.rounds

        def gap():
            return sigma * (-sigma * heap[0][0] - best) / max(abs(best), 1e-300)
        while gap() > tol and time.perf_counter() - t0 < budget and self.n > 1 and count + 2 <= max_boxes:
            neg, _, lo, hi = heapq.heappop(heap)
            j = 1 + int(np.argmax((hi - lo)[1:]))               # the widest of q_2..q_n
            mid = 0.5 * (lo[j] + hi[j])
            for a, b in ((lo[j], mid), (mid, hi[j])):
                clo, chi = lo.copy(), hi.copy()
                clo[j], chi[j] = a, b
                sub = self.restricted(clo, chi)
                r = sub.prove(sense)
                count += 1
                intervals, rounds = intervals + r.intervals, rounds + r.rounds
                bound = -sigma * neg
                if r.ok:
                    bound = min(bound, r.proven) if sigma > 0 else max(bound, r.proven)
                    w, q = sub.witness(r)
                    if sigma * w > sigma * best:
                        best, best_q = w, q
                heapq.heappush(heap, (-sigma * bound, count, clo, chi))
            if progress:
                progress(f"storage certificates on {count} boxes: {-sigma * heap[0][0]:.7g} (attained {best:.7g})")
        top = -sigma * heap[0][0]
        sb = StorageBound(sense, top, intervals, rounds, time.perf_counter() - t0,
                          Q=root.Q if count == 1 else None)
        return sb, best, best_q, count


def chain_storage(spec):
    """For a spec whose agent is a URDF chain of revolute joints: (params, lo, hi) -> ChainStorage; else None."""
    return agent_storage(spec.agent_spec)


def agent_storage(agent_spec):
    """chain_storage for one agent spec (a mixed fleet's group: FollowerGroup.agent_spec)."""
    from ..spec.urdf_agent import UrdfAgentSpec
    if not isinstance(agent_spec, UrdfAgentSpec) or any(b.kind != "revolute" for b in agent_spec.chain.bodies):
        return None
    chain, armature = agent_spec.chain, agent_spec.armature is not None
    return lambda row, lo, hi: ChainStorage(chain, row, armature, lo, hi)
