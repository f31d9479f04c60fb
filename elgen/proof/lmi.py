"""The LMI certificate of the constant-gain controller (elgen.design.lmi) checked in ball arithmetic.

Given the certificate as numbers (the graph L22, Γ, the bounds, the gains, the free choices θ, c, the
corner (x_T, y_T), the level V̂ and the SDP's multipliers ν and rates a, b̃), every row is recomputed here
at 128 bits with outward rounding from the exact float inputs: the matrices Q, R and 𝕄 are formed in
balls and proven positive definite by Cholesky factorisations (elgen.proof.spectral), (R⁻¹)_ii is
enclosed by a ball inverse, and the scalar rows are decided by certain comparisons. Nothing is taken
from the floating-point search but the numbers named above, any of which may be wrong: then a row fails.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from flint import arb, arb_mat

from .ball import working_precision
from .network import eig_enclosure
from .spectral import positive_definite

PRECISION = 128


@dataclass(frozen=True)
class LMIRow:
    key: str
    value: arb
    bound: arb
    proven: bool


def _b(x) -> arb:
    return x if isinstance(x, arb) else arb(float(x))


def _mat(A) -> list[list[arb]]:
    return [[_b(x) for x in row] for row in A]


def _add(A, B, s=1):
    return [[a + s * b for a, b in zip(ra, rb)] for ra, rb in zip(A, B)]


def _scale(A, c):
    return [[c * a for a in row] for row in A]


def _matmul(A, B):
    n, m, k = len(A), len(B[0]), len(B)
    return [[sum((A[i][t] * B[t][j] for t in range(k)), arb(0)) for j in range(m)] for i in range(n)]


def _transpose(A):
    return [list(r) for r in zip(*A)]


def _diag(v):
    n = len(v)
    return [[v[i] if i == j else arb(0) for j in range(n)] for i in range(n)]


def _quad(A, x):
    """xᵀAx for block vectors x (n, p) and an n x n ball matrix (A ⊗ I_p)."""
    n = len(A)
    return sum((A[i][j] * sum((x[i][k] * x[j][k] for k in range(len(x[i]))), arb(0))
                for i in range(n) for j in range(n)), arb(0))


def vbar(c, lmax, gmax, kMd, eps, x, y):
    """V̄(x, y) = ½cλ_max(Q)x² + ½γ̄k̄_My² + εγ̄k̄_Mxy: V <= V̄(‖u‖, ‖v‖) (eq. lyapunov_upperbound generalised)."""
    return c * lmax * x * x / 2 + gmax * kMd * y * y / 2 + eps * gmax * kMd * x * y


def initial_level(cert: dict, Q, eps, c, lmax, gmax, kMd, M0_balls=None) -> arb:
    """An upper ball of V(0): V̄(k_a, k_b) for the ball initial set, V(x(0)) for the spec's own initial state
    (M_i(q_i(0)) as balls ``M0_balls``, (n, p, p); the certificate's float M0 when not given)."""
    ini = cert["initial_set"]
    if ini["kind"] == "ball":
        return vbar(c, lmax, gmax, kMd, eps, _b(ini["k_a"]), _b(ini["k_b"]))
    u = [[_b(x) for x in r] for r in ini["u0"]]
    v = [[_b(x) for x in r] for r in ini["v0"]]
    M0 = M0_balls if M0_balls is not None else [[[_b(x) for x in r] for r in Mi] for Mi in ini["M0"]]
    gam = [_b(x) for x in cert["gamma"]]
    p = len(u[0])
    kin = arb(0)
    cross = arb(0)
    for i, (ui, vi, Mi) in enumerate(zip(u, v, M0)):
        Mv = [sum((Mi[a][b] * vi[b] for b in range(p)), arb(0)) for a in range(p)]
        kin += gam[i] * sum((vi[a] * Mv[a] for a in range(p)), arb(0))
        cross += gam[i] * sum((ui[a] * Mv[a] for a in range(p)), arb(0))
    return c * _quad(Q, u) / 2 + kin / 2 + eps * cross


def check_lmi_certificate(cert: dict, M0_balls=None, balls: dict | None = None) -> list[LMIRow]:
    """Every row of an LMI certificate (the dict of elgen.design.lmi certificate_data), in ball arithmetic.
    ``balls``: optional enclosures of k_a, k_b (the least values for the spec's [initial], which are not
    floats) and of ‖S‖; otherwise the certificate's numbers are used as exact."""
    with working_precision(PRECISION):
        n = len(cert["gamma"])
        L = _mat(cert["L22"])
        gam = [_b(x) for x in cert["gamma"]]
        G = _diag(gam)
        Q = _add(_matmul(G, L), _matmul(_transpose(L), G))                          # Lemma lem5
        mu, b1, b2 = (_b(x) for x in (cert["mu"], cert["beta1"], cert["beta2"]))
        theta, c = _b(cert["theta"]), _b(cert["c_u"])
        kMd = _b(cert["k_M"]) + _b(cert["delta"])
        kmd = _b(cert["k_m"]) - _b(cert["delta"])
        kC = _b(cert["k_C"])
        eps = theta / mu
        gmax = max(gam, key=lambda g: float(g.mid())).upper()
        gmin = min(gam, key=lambda g: float(g.mid())).lower()
        lmax = eig_enclosure(Q, "max")
        rows = []

        def row(key, value, bound, sense=">"):
            ok = bool(value > bound) if sense == ">" else bool(value < bound)
            rows.append(LMIRow(key, value, bound, ok))
            return ok

        row("Q_pd", arb(1 if positive_definite(Q) else 0), arb(0))
        # V >= ½uᵀRu, R = cQ − ε²k̄_MΓ
        R = _add(_scale(Q, c), _scale(G, eps * eps * kMd), -1)
        R_ok = positive_definite(R)
        row("R_pd", arb(1 if R_ok else 0), arb(0))
        # V >= ρ_v‖v‖²: the v-Schur complement, ‖X^½(cQ)⁻¹X^½‖ <= k̄_M‖S‖/c
        s = [g.rsqrt() for g in gam]
        W = [[s[i] * Q[i][j] * s[j] for j in range(n)] for i in range(n)]       # S⁻¹ = Γ^-½QΓ^-½
        norm_S = (balls or {}).get("norm_S") or 1 / eig_enclosure(W, "min")
        rho_v = gmin * kmd * (1 - eps * eps * kMd * norm_S / c) / 2
        row("rho_v", rho_v, arb(0))
        if balls and "k_a" in balls and cert["initial_set"]["kind"] == "ball":
            cert = dict(cert, initial_set=dict(cert["initial_set"], k_a=balls["k_a"], k_b=balls["k_b"]))
        vstar = initial_level(cert, Q, eps, c, lmax, gmax, kMd, M0_balls)
        vhat = _b(cert["Vhat"])
        row("level_initial", vhat - vstar, arb(0))
        x_T, y_T = _b(cert["x_T"]), _b(cert["y_T"])
        Z = vbar(c, lmax, gmax, kMd, eps, x_T, y_T)
        rows.append(LMIRow("level_corner", vhat - Z, arb(0), bool(vhat - Z >= 0)))     # 𝒯 inside the level
        if R_ok:
            Rinv = arb_mat(R).inv()
            dmax = max((Rinv[i, i] for i in range(n)), key=lambda x: float(x.upper()))
            r = (2 * vhat * dmax.upper()).sqrt()
        else:
            r = arb("inf")
        # 𝕄(ν, a, b̃) in the coordinates (u, μv) (elgen.design.lmi.lmi_blocks)
        nu = [_b(x) for x in cert["nu"]]
        a, bs = _b(cert["a"]), _b(cert["b_scaled"])
        LT = _transpose(L)

        def weighted_gram(w):            # Σ_i ν_i w l_i l_iᵀ = L22ᵀ diag(ν w) L22
            return _matmul(LT, _matmul(_diag([x * w for x in nu]), L))

        w1, w2 = b1 * b1 / (mu * mu), b2 * b2 / (mu * mu)
        I = _diag([arb(1)] * n)
        H11 = _add(_add(_scale(Q, theta / 2), weighted_gram(w1), -1), _scale(I, a), -1)
        damp = _diag([theta / (mu * mu) * g * (kMd + kC * r) for g in gam])
        H22 = _add(_add(_add(_scale(Q, arb(1) / 2), damp, -1), weighted_gram(w2), -1), _scale(I, bs), -1)
        H12 = _scale(_add(_scale(_matmul(G, L), c - theta), _scale(_matmul(LT, G), c - 1)), arb(-1) / 2)
        Pu, Pv = _scale(G, theta / 2), _scale(G, arb(1) / 2)
        N = _diag(nu)
        Mbig = [H11[i] + H12[i] + Pu[i] for i in range(n)] + \
               [_transpose(H12)[i] + H22[i] + Pv[i] for i in range(n)] + \
               [_transpose(Pu)[i] + _transpose(Pv)[i] + N[i] for i in range(n)]
        row("lmi", arb(1 if (R_ok and r.is_finite() and positive_definite(Mbig)) else 0), arb(0))
        c0 = sum((x * _b(w) for x, w in zip(nu, cert["omega0"])), arb(0))
        row("corner_u", a * x_T * x_T - c0, arb(0))
        row("corner_v", bs * mu * mu * y_T * y_T - c0, arb(0))
        return rows
