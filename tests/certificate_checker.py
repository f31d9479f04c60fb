"""An independent checker of elgen's constant-gain certificates from their data alone (`elgen design --json`,
``certificate["data"]``): no elgen import. The LMI certificate is checked in exact rational arithmetic
(every float of the data is an exact rational; positive definiteness by an LDLᵀ factorisation with exact
pivots, square roots bounded by rationals); the chain's certificates (Corollary 2, direct criterion) by
the formulas of docs/gain-design.md in floating point, the direct criterion's p > 0 on a dense grid."""
from __future__ import annotations

import math
from fractions import Fraction as Fr

import numpy as np


# -- exact linear algebra ------------------------------------------------------------------------------
def F(x) -> Fr:
    return x if isinstance(x, Fr) else Fr(float(x))


def mat(A) -> list[list[Fr]]:
    return [[F(x) for x in row] for row in A]


def positive_definite(A: list[list[Fr]]) -> bool:
    """Exact LDLᵀ: every pivot > 0 (A symmetric)."""
    n = len(A)
    A = [row[:] for row in A]
    for k in range(n):
        if A[k][k] <= 0:
            return False
        for i in range(k + 1, n):
            f = A[i][k] / A[k][k]
            if f:
                for j in range(k + 1, n):
                    A[i][j] -= f * A[k][j]
    return True


def solve(A: list[list[Fr]], b: list[Fr]) -> list[Fr]:
    n = len(A)
    M = [row[:] + [b[i]] for i, row in enumerate(A)]
    for k in range(n):
        piv = next(i for i in range(k, n) if M[i][k] != 0)
        M[k], M[piv] = M[piv], M[k]
        for i in range(n):
            if i != k and M[i][k] != 0:
                f = M[i][k] / M[k][k]
                M[i] = [a - f * c for a, c in zip(M[i], M[k])]
    return [M[i][n] / M[i][i] for i in range(n)]


def sqrt_up(x: Fr) -> Fr:
    """A rational >= sqrt(x)."""
    s = Fr(math.sqrt(float(x))) * (1 + Fr(1, 10**12)) + Fr(1, 10**300)
    while s * s < x:
        s *= 1 + Fr(1, 10**9)
    return s


def lambda_max_up(A: list[list[Fr]]) -> Fr:
    """A rational l with lI − A positive definite."""
    lam = float(np.linalg.eigvalsh(np.array([[float(x) for x in r] for r in A]))[-1])
    l = Fr(lam) + Fr(abs(lam) + 1e-300) * Fr(1, 10**13)
    n = len(A)
    while not positive_definite([[(l if i == j else 0) - A[i][j] for j in range(n)] for i in range(n)]):
        l += Fr(abs(lam) + 1e-12) * Fr(1, 10**6)
    return l


# -- the LMI certificate (elgen.design.lmi) ---------------------------------------------------------------
def check_lmi(d: dict) -> dict[str, bool]:
    """Every row of an LMI certificate, exactly. Returns row -> holds."""
    n = len(d["gamma"])
    L = mat(d["L22"])
    g = [F(x) for x in d["gamma"]]
    Q = [[g[i] * L[i][j] + L[j][i] * g[j] for j in range(n)] for i in range(n)]     # Q = ΓL22 + L22ᵀΓ
    mu, b1, b2 = F(d["mu"]), F(d["beta1"]), F(d["beta2"])
    th, c = F(d["theta"]), F(d["c_u"])
    kM = F(d["k_M"]) + F(d["delta"])
    km = F(d["k_m"]) - F(d["delta"])
    kC = F(d["k_C"])
    eps = th / mu
    gmax, gmin = max(g), min(g)
    out = {"Q_pd": positive_definite(Q)}
    R = [[c * Q[i][j] - (eps * eps * kM * g[i] if i == j else 0) for j in range(n)] for i in range(n)]
    out["R_pd"] = positive_definite(R)
    # ‖Γ^½Q⁻¹Γ^½‖ <= s  <=>  Q − Γ/s ⪰ 0: the smallest such s, found in floats and proven
    Qf = np.array([[float(x) for x in r] for r in Q])
    sg = np.sqrt(np.array([float(x) for x in g]))
    s = Fr(float(np.linalg.eigvalsh(sg[:, None] * np.linalg.inv(Qf) * sg[None, :])[-1])) * (1 + Fr(1, 10**9))
    while not positive_definite([[Q[i][j] - (g[i] / s if i == j else 0) for j in range(n)] for i in range(n)]):
        s *= 1 + Fr(1, 10**6)
    rho_v = gmin * km * (1 - eps * eps * kM * s / c) / 2                          # the v-Schur complement
    out["rho_v"] = rho_v > 0
    lmax = lambda_max_up(Q)

    def vbar(x, y):
        return c * lmax * x * x / 2 + gmax * kM * y * y / 2 + eps * gmax * kM * x * y

    ini = d["initial_set"]
    if ini["kind"] == "ball":
        vstar = vbar(F(ini["k_a"]), F(ini["k_b"]))
    else:
        u, v, M0 = ([[F(x) for x in r] for r in ini[k]] for k in ("u0", "v0")), None, ini["M0"]
        u, v = list(u)
        p = len(u[0])
        M = [mat(Mi) for Mi in M0]
        quad = sum(Q[i][j] * sum(u[i][k] * u[j][k] for k in range(p)) for i in range(n) for j in range(n))
        kin = sum(g[i] * sum(v[i][a] * M[i][a][b] * v[i][b] for a in range(p) for b in range(p)) for i in range(n))
        cross = sum(g[i] * sum(u[i][a] * M[i][a][b] * v[i][b] for a in range(p) for b in range(p)) for i in range(n))
        vstar = c * quad / 2 + kin / 2 + eps * cross
    vhat = F(d["Vhat"])
    out["level_initial"] = vhat >= vstar
    xT, yT = F(d["x_T"]), F(d["y_T"])
    out["level_corner"] = vhat >= vbar(xT, yT)
    # r >= max_i ‖u_i‖ on {V <= V̂}: r² = 2V̂ max_i (R⁻¹)_ii
    dmax = max(solve(R, [Fr(1 if k == i else 0) for k in range(n)])[i] for i in range(n)) if out["R_pd"] else None
    r = sqrt_up(2 * vhat * dmax) if dmax is not None else None
    nu = [F(x) for x in d["nu"]]
    a, bs = F(d["a"]), F(d["b_scaled"])
    N = 3 * n
    Mb = [[Fr(0)] * N for _ in range(N)]
    G = [[g[i] if i == j else Fr(0) for j in range(n)] for i in range(n)]
    GL = [[g[i] * L[i][j] for j in range(n)] for i in range(n)]
    for i in range(n):
        for j in range(n):
            w1 = sum(nu[k] * L[k][i] * L[k][j] for k in range(n)) * b1 * b1 / (mu * mu)
            w2 = sum(nu[k] * L[k][i] * L[k][j] for k in range(n)) * b2 * b2 / (mu * mu)
            Mb[i][j] = th * Q[i][j] / 2 - w1 - (a if i == j else 0)
            damp = th / (mu * mu) * g[i] * (kM + kC * r) if (i == j and r is not None) else 0
            Mb[n + i][n + j] = Q[i][j] / 2 - damp - w2 - (bs if i == j else 0)
            h12 = -((c - th) * GL[i][j] + (c - 1) * GL[j][i]) / 2
            Mb[i][n + j] = Mb[n + j][i] = h12
            Mb[i][2 * n + j] = Mb[2 * n + j][i] = th * G[i][j] / 2
            Mb[n + i][2 * n + j] = Mb[2 * n + j][n + i] = G[i][j] / 2
        Mb[2 * n + i][2 * n + i] = nu[i]
    out["lmi"] = r is not None and positive_definite(Mb)
    c0 = sum(x * F(w) for x, w in zip(nu, d["omega0"]))
    out["corner_u"] = a * xT * xT > c0
    out["corner_v"] = bs * mu * mu * yT * yT > c0
    # p(x, y) = a x² + b y² − Σν_iω_i(0) > 0 on 𝒮 minus 𝒯, densely (the argument of Part 2)
    X = math.sqrt(2 * float(vhat) / float(np.linalg.eigvalsh(np.array([[float(x) for x in rr] for rr in R]))[0]))
    Y = math.sqrt(float(vhat) / float(rho_v)) if rho_v > 0 else math.inf
    out["p_dense"] = bool(math.isfinite(Y) and dense_min(lambda x, y: float(a) * x**2 + float(bs * mu * mu) * y**2
                                                        - float(c0), X, Y, float(xT), float(yT)) > 0)
    return out


def dense_min(p, X, Y, x_T, y_T, n: int = 600) -> float:
    """min of p on a grid of the closure of 𝒮 minus 𝒯 = ([x_T, 𝒳] x [0, y_T]) ∪ ([0, 𝒳] x [y_T, 𝒴])."""
    best = math.inf
    for xa, xb, ya, yb in ((x_T, X, 0.0, y_T), (0.0, X, y_T, Y)):
        x, y = np.meshgrid(np.linspace(xa, xb, n), np.linspace(ya, yb, n))
        best = min(best, float(np.min(p(x, y))))
    return best


# -- the chain's certificates (docs/gain-design.md, sections 1-4') ----------------------------------------
def check_chain(d: dict) -> dict[str, bool]:
    """The repaired chain from its data, in floating point: every row of the certificate's certifier."""
    kMd, kmd = d["k_M"] + d["delta"], d["k_m"] - d["delta"]
    lmin, lmax, gl, gu, ell, S = (d[k] for k in ("lambda_min_Q", "lambda_max_Q", "gamma_min", "gamma_max",
                                                 "norm_L22", "norm_S"))
    mu, b1, b2 = d["mu"], d["beta1"], d["beta2"]
    rho3 = {"schur": 0.5 * gl * kmd * (1 - kMd * S / mu**2),
            "sharp": 0.5 * gl * kmd - 0.5 * gl * kMd**2 * S / mu**2,
            "paper": 0.5 * gl * kmd - 0.5 * gu**2 * kMd**2 / (lmin * mu**2)}[d["rho3"]]
    rho3u = 0.5 * lmin - 0.5 * gu * kMd / mu**2
    vbar = lambda x, y: 0.5 * lmax * x**2 + 0.5 * gu * kMd * y**2 + gu * kMd * x * y / mu
    out = {"rho3": rho3 > 0, "rho3u": rho3u > 0}
    if not (rho3 > 0 and rho3u > 0):
        return out
    vstar = vbar(d["k_a"], d["k_b"])
    X1, Y1 = math.sqrt(vstar / rho3u), math.sqrt(vstar / rho3)
    xT, yT = d["theta_x"] * X1, d["theta_y"] * Y1
    vhat = max(vstar, vbar(xT, yT))
    X, Y = math.sqrt(vhat / rho3u), math.sqrt(vhat / rho3)
    A1 = lmin / 2 - gu * b1 * ell / mu
    A2 = mu**2 * lmin / 2 - gu * (kMd + mu * b2 * ell)
    A3, A4 = gu * d["k_C"], gu * ell * (b1 + b2)
    A5, A6 = gu * d["omega_bar0"], mu * gu * d["omega_bar0"]
    out.update(A1=A1 > 0, A2=A2 > 0, lemma=A1 > 0 and A2 > A3 * X + A4**2 / (4 * A1))
    if d["kind"] == "corollary2":
        s = d["split"]
        a_star, a1 = (1 - s) * A1, s * A1
        out["a_condition"] = a1 > A5 / xT
        den = a1 * xT**2 - A5 * xT
        b_star = A3 * X + A4**2 / (4 * a_star)
        out["b_condition"] = den > 0 and A2 > b_star + max(A6**2 / (4 * den), A5**2 / (4 * a1 * yT**2) + A6 / yT)
    else:
        p = lambda x, y: A1 * x**2 + A2 * y**2 - A3 * x * y**2 - A4 * x * y - A5 * x - A6 * y
        out["p_dense"] = dense_min(p, X, Y, xT, yT) > 0
    return out


def check(d: dict) -> dict[str, bool]:
    return check_lmi(d) if d["kind"] == "lmi" else check_chain(d)
