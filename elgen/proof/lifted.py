"""k_C through a lifted relaxation of the tensor norm, with a multiplier that vanishes on product vectors.

C is linear in q̇: C(q, d)w = K(q)(d ⊗ w) with the unfolding K (p x p², K_{i,(j,k)} = (C_j)_ik), so

    k_C² = max_q max over unit d, w of (d⊗w)ᵀ K(q)ᵀK(q) (d⊗w).

For any symmetric P, S = P − P^Γ (Γ: the partial transpose in w) has (d⊗w)ᵀS(d⊗w) = 0 for every real d, w.
An SDP at the worst point q* (min λ s.t. λI − KᵀK − S ⪰ 0) gives S and λ* = k_C(q*)² (the relaxation
is tight there on the arms tried). With t = (1 + SLACK)λ* and R = (tI − S)⁻¹ (floats, positive definite),
Cauchy–Schwarz in R's inner product gives for unit product x = d⊗w and every q

    ‖K(q)x‖² <= λ_max(K(q) R K(q)ᵀ) · xᵀR⁻¹x <= λ_max(K(q) R K(q)ᵀ) · m,   m >= t + ‖R⁻¹ − (tI − S)‖₂,

so k_C² <= m · max_q λ_max(K R Kᵀ): a p x p trigonometric matrix (elgen.proof.trig_forms), branched on
like Σ_j C_jᵀC_j (the case R = I up to the unfolding's mode), whose maximum is close to 1 when one S
serves every q (UR5e: within 0.1 %). m is proven in ball arithmetic: with G = tI − P + P^Γ (its entries
exact) and F = I − RG, R⁻¹ − G = G(I − F)⁻¹F, so ‖R⁻¹ − G‖₂ <= ‖G‖_F‖F‖_F / (1 − ‖F‖_F); R ≻ 0 by an
arb Cholesky. S is any symmetric matrix here: the SDP only chooses it, and a poor one gives a poor but
valid bound; elgen.proof.model_bounds takes, per box, the least of several such bounds (multipliers placed
where the previous search's maximum was) and of the unfolding's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from flint import arb, ctx

from .ball import float_up

SLACK = 1e-3          # t = (1 + SLACK) λ*: tI − S stays positive definite where K(q*)ᵀK(q*) is singular
PREC = 128            # bits of the ball arithmetic that proves m


@dataclass
class Multiplier:
    t: float              # (1 + SLACK) × the SDP value at the point (k_C(q*)² there)
    P: np.ndarray         # S = P − P^Γ
    R: np.ndarray         # ≈ (tI − S)⁻¹, exactly symmetric
    m: float              # proven >= max over unit d, w of (d⊗w)ᵀR⁻¹(d⊗w) (inf: not proven)


def unfolding(Cj: np.ndarray) -> np.ndarray:
    """K (p x p²) with K[i, j p + k] = (C_j)_ik, so that C(q, d)w = K (d ⊗ w); Cj[j] = C_j."""
    p = Cj.shape[0]
    return np.transpose(Cj, (1, 0, 2)).reshape(p, p * p)


def partial_transpose(P: np.ndarray, p: int) -> np.ndarray:
    """P^Γ_{(j,k),(j',k')} = P_{(j,k'),(j',k)}."""
    return P.reshape(p, p, p, p).transpose(0, 3, 2, 1).reshape(p * p, p * p)


def sdp_multiplier(A: np.ndarray, p: int) -> tuple[float, np.ndarray] | None:
    """(λ*, P) of min λ s.t. λI − A − (P − P^Γ) ⪰ 0 (Clarabel through CVXPY), or None when it fails."""
    import cvxpy as cp
    N = p * p
    P = cp.Variable((N, N), symmetric=True)
    lam = cp.Variable()
    perm = np.arange(N * N).reshape(p, p, p, p).transpose(0, 3, 2, 1).reshape(-1)
    PG = cp.reshape(cp.vec(P, order="C")[perm], (N, N), order="C")
    prob = cp.Problem(cp.Minimize(lam), [lam * np.eye(N) - A - (P - PG) >> 0])
    try:
        prob.solve(solver="CLARABEL")
    except Exception:                                   # a solver failure leaves the unfolding's bound
        return None
    if prob.status not in ("optimal", "optimal_inaccurate") or P.value is None or not np.isfinite(lam.value):
        return None
    Pv = np.asarray(P.value, float)
    return float(lam.value), 0.5 * (Pv + Pv.T)


def _cholesky_ok(R: np.ndarray) -> bool:
    """R ≻ 0, proven: an LDLᵀ in arb whose pivots are all > 0."""
    n = R.shape[0]
    L = [[arb(float(R[i, j])) for j in range(n)] for i in range(n)]
    for k in range(n):
        for j in range(k):
            L[k][k] -= L[k][j] * L[k][j]
        if not L[k][k] > 0:
            return False
        L[k][k] = L[k][k].sqrt()
        for i in range(k + 1, n):
            acc = L[i][k]
            for j in range(k):
                acc -= L[i][j] * L[k][j]
            L[i][k] = acc / L[k][k]
    return True


def product_bound(P: np.ndarray, t: float, R: np.ndarray) -> float:
    """A float m >= max over unit d, w of (d⊗w)ᵀR⁻¹(d⊗w) (module docstring), or inf when R is not proven
    positive definite or not close enough to (tI − P + P^Γ)⁻¹."""
    p = int(round(math.sqrt(P.shape[0])))
    N = p * p
    if not (np.array_equal(R, R.T) and np.all(np.isfinite(R)) and np.all(np.isfinite(P)) and math.isfinite(t)):
        return math.inf
    with ctx.workprec(PREC):
        if not _cholesky_ok(R):
            return math.inf
        PG = partial_transpose(P, p)
        G = [[(arb(t) if a == b else arb(0)) - arb(float(P[a, b])) + arb(float(PG[a, b])) for b in range(N)]
             for a in range(N)]
        Rb = [[arb(float(R[a, b])) for b in range(N)] for a in range(N)]
        f2, g2 = arb(0), arb(0)
        for a in range(N):
            for b in range(N):
                acc = arb(1) if a == b else arb(0)
                for c in range(N):                        # F = I − R G
                    acc -= Rb[a][c] * G[c][b]
                f2 += acc * acc
                g2 += G[a][b] * G[a][b]
        f, g = f2.sqrt(), g2.sqrt()
        if not f < 0.5:
            return math.inf
        return float_up(arb(t) + g * f / (1 - f))


def find_multiplier(Cj: np.ndarray, slack: float = SLACK) -> Multiplier | None:
    """The multiplier of the SDP at one point (Cj[j] = C_j there), with m proven; None when the SDP fails or
    m cannot be proven."""
    p = Cj.shape[0]
    K = unfolding(Cj)
    sol = sdp_multiplier(K.T @ K, p)
    if sol is None:
        return None
    lam, P = sol
    t = float(lam) * (1 + slack)
    if not (t > 0 and math.isfinite(t)):
        return None
    G = t * np.eye(p * p) - (P - partial_transpose(P, p))
    try:
        R = np.linalg.inv(G)
    except np.linalg.LinAlgError:
        return None
    R = 0.5 * (R + R.T)
    m = product_bound(P, t, R)
    if not math.isfinite(m):
        return None
    return Multiplier(t=t, P=P, R=R, m=m)


def weighted_value(Cj: np.ndarray, R: np.ndarray) -> float:
    """λ_max(K R Kᵀ) at one point in floats (what the branch-and-bound maximises)."""
    K = unfolding(Cj)
    return float(np.linalg.eigvalsh(K @ R @ K.T)[-1])
