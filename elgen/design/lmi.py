"""The LMI certificate of Theorem theorem:directed_main_MI: the paper's Lyapunov function with two free
weights, and the trigger error bounded follower by follower (an S-procedure), so the graph's structure is
kept instead of the norms ‖L22‖, λ_min(Q), γ̄ of the appendix chain (docs/gain-design.md, "The LMI
certificate").

    V = ½c uᵀQu + ½vᵀXv + (θ/μ) uᵀXv,   X = Γ_p M,   Q = ΓL22 + L22ᵀΓ            (c = θ = 1: eq. lyapunov_candidate)
    μV̇ = −½μ²vᵀQv − ½θuᵀQu + θvᵀXv + θuᵀΓ_pCᵀv + μuᵀ((c−θ)ΓL22 + (c−1)L22ᵀΓ)v − (θu + μv)ᵀΓ_p e

With X <= k̄_M Γ_p (P2), ‖C_i‖ <= k_C‖v_i‖ (P3), ‖u_i‖ <= r on the level set, and for every ν_i > 0
γ_i‖w_i‖‖e_i‖ <= γ_i²‖w_i‖²/(4ν_i) + ν_i‖e_i‖² with the trigger's ‖e_i‖² <= β1²μ⁻²‖l_iᵀu‖² + β2²‖l_iᵀv‖² + ω_i
(eq. agent_trigger_direct), the LMI 𝕄(ν, a, b) ⪰ 0 (below, a Schur complement in ν) gives

    μV̇ <= −a‖u‖² − b‖v‖² + Σ_i ν_i ω_i(t).

Everything else is the paper's construction: the level V̂ >= V(0) and the corner 𝒯 = [0, x_T) x [0, y_T)
inside it (V̄(x_T, y_T) <= V̂), a x_T² > Σν_iω_i(0) and b y_T² > Σν_iω_i(0) so V̇ < 0 outside 𝒯 (Part 2),
and V̇ <= −ψV + Σν_iω_i(t)/μ for the exponential convergence (Part 3).

Free choices: θ (cross term), c (weight of uᵀQu), φ (where the corner sits on the level curve) and s
(V̂ = (1 + s) V̄*). The multipliers ν and the rates a, b come from a semidefinite program (cvxpy with
Clarabel); the certificate at those numbers is then proven in ball arithmetic (elgen.proof.lmi).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .solve import Search

CHOICES = ("theta", "c_u", "phi", "level")
THETA_COARSE = (1.0, 0.5, 0.25)
T_MIN = 1e-7                  # certified when the SDP's relative margin t exceeds this (solver accuracy ~1e-8)
NU_WEIGHT = 1e-3              # the multipliers' block of 𝕄 must exceed t·NU_WEIGHT·λ_min(Q)
REL_TOL = 1e-7                # relative bracket of the bisections on μ and β
MAX_N = 60                    # the SDP has 3n x 3n blocks: larger networks use the chain's certifiers only
MU_DOUBLINGS = 16
LOCAL_EVALS_BOUNDARY = 6      # compass-search steps per bisection step while the bracket is wide
LEVEL_ROOM = 1e-7             # V̂ a little above V̄* and the corner a little inside V̂, so rounding cannot decide

# (key of elgen.proof.lmi's rows, row as reported, the paper's label it generalises)
ROWS = (
    ("R_pd", "V positive definite: R = c Q - (theta/mu)^2 (k_M+delta) Gamma > 0", "eq:cond_mu_Va"),
    ("rho_v", "V >= rho_v |v|^2: 1 - (theta/mu)^2 (k_M+delta) |Gamma^1/2 Q^-1 Gamma^1/2| / c > 0", "lem:W_bound"),
    ("level_initial", "level V^ >= V(0) (the initial set inside the level)", "subsec:IC_bound"),
    ("level_corner", "level V^ >= V_bar(x_T, y_T) (T inside the level)", "subsec:IC_bound"),
    ("lmi", "S-procedure LMI M(nu, a, b) > 0: mu V' <= -a|u|^2 - b|v|^2 + sum nu_i omega_i(t)",
     "eq:Vdot_derivative_boundb"),
    ("corner_u", "corner in u: a x_T^2 > sum_i nu_i omega_i(0)", "cor:bounded_pd_function_2"),
    ("corner_v", "corner in v: b y_T^2 > sum_i nu_i omega_i(0)", "cor:bounded_pd_function_2"),
)
# (key, symbol, meaning) of the quantities a certificate reports
QUANTITIES = (
    ("theta", "θ", "free choice: V's cross term (θ/μ) uᵀΓ_pMv (θ = 1: the paper's)"),
    ("c_u", "c", "free choice: V's term ½c uᵀQu (c = 1: the paper's)"),
    ("phi", "φ", "free choice: the corner of 𝒯 on the level curve, x_T = φ (V̂/(½cλ_max))^½"),
    ("level", "s", "free choice: the level V̂ = (1 + s) V̄*"),
    ("Vbar_star", "V̄*", "upper bound of V(0) on the initial set"),
    ("Vhat", "V̂", "the invariant level"),
    ("x_T", "x_T", "corner of 𝒯 in ‖u‖"),
    ("y_T", "y_T", "corner of 𝒯 in ‖v‖"),
    ("Z", "𝒵", "V̄(x_T, y_T): V on 𝒯 stays below"),
    ("X_inf", "r", "max_i ‖u_i‖ on the level set: (2V̂ max_i (R⁻¹)_ii)^½ (in the Coriolis term)"),
    ("X", "𝒳", "‖u‖ <= 𝒳 on the level set: (2V̂/λ_min(R))^½"),
    ("Y", "𝒴", "‖v‖ <= 𝒴 on the level set: (V̂/ρ_v)^½"),
    ("rho_v", "ρ_v", "V >= ρ_v ‖v‖² (v-Schur complement)"),
    ("lambda_min_R", "λ_min(R)", "V >= ½λ_min(R)‖u‖²"),
    ("a", "a", "μV̇ <= −a‖u‖² − b‖v‖² + Σν_iω_i(t)"),
    ("b", "b", "(b = μ² b̃ of the scaled LMI)"),
    ("c0", "Σν_iω_i(0)", "the offset's term at t = 0"),
    ("sdp_margin", "t", "the SDP's relative margin (> 0: certified in floating point)"),
    ("psi", "ψ", "Part 3: V̇ <= −ψV + Σν_iω_i(t)/μ, ψ = min(a, b)/(μ c_2)"),
    ("rate", "rate", "‖(u, v)‖ decays at least like exp(−rate·t): ½ min(ψ, min_i κ_i)"),
)


@dataclass(frozen=True)
class InitialSet:
    """Where the certificate starts: ``ball`` (Assumption assm:IC: ‖u(0)‖ <= k_a, ‖v(0)‖ <= k_b) or
    ``state`` (the spec's own initial state; V(0) from M_i(q_i(0)))."""

    kind: str
    k_a: float = 0.0
    k_b: float = 0.0
    u0: np.ndarray | None = None          # (n, p)
    v0: np.ndarray | None = None          # (n, p)
    M0: np.ndarray | None = None          # (n, p, p): M_i(q_i(0))

    def to_dict(self) -> dict:
        out = {"kind": self.kind}
        if self.kind == "ball":
            out.update(k_a=self.k_a, k_b=self.k_b)
        else:
            out.update(u0=self.u0.tolist(), v0=self.v0.tolist(), M0=self.M0.tolist())
        return out


@dataclass(frozen=True)
class LMIData:
    """The problem the LMI certificate is about: the (scaled) graph, Γ, the model bounds, the trigger's
    offsets and the initial set. Per-follower β's enter as in elgen.design.inputs (their largest value)."""

    L22: np.ndarray
    gamma: np.ndarray
    k_m: float
    k_M: float
    k_C: float
    delta: float
    omega0: np.ndarray                     # ω_i(0) = a_i (zeros: no offset term)
    omega_rate: np.ndarray
    initial: InitialSet
    Q: np.ndarray = field(init=False, repr=False)
    lambda_min_Q: float = field(init=False)
    lambda_max_Q: float = field(init=False)
    norm_S: float = field(init=False)

    def __post_init__(self):
        G = np.diag(self.gamma)
        Q = G @ self.L22 + self.L22.T @ G                                          # Lemma lem5
        ev = np.linalg.eigvalsh(Q)
        sg = np.sqrt(self.gamma)
        S = sg[:, None] * np.linalg.inv(Q) * sg[None, :]
        object.__setattr__(self, "Q", Q)
        object.__setattr__(self, "lambda_min_Q", float(ev[0]))
        object.__setattr__(self, "lambda_max_Q", float(ev[-1]))
        object.__setattr__(self, "norm_S", float(np.linalg.eigvalsh(0.5 * (S + S.T))[-1]))

    @property
    def n(self) -> int:
        return self.L22.shape[0]

    @property
    def kMd(self) -> float:
        return self.k_M + self.delta

    @property
    def kmd(self) -> float:
        return self.k_m - self.delta

    def to_dict(self) -> dict:
        return {"L22": self.L22.tolist(), "gamma": self.gamma.tolist(), "k_m": self.k_m, "k_M": self.k_M,
                "k_C": self.k_C, "delta": self.delta, "omega0": self.omega0.tolist(),
                "omega_rate": self.omega_rate.tolist(), "initial_set": self.initial.to_dict()}


def default_c(theta: float) -> float:
    """c = (1 + θ)/2 leaves the cross term ½(1 − θ)μ uᵀ(ΓL22 − L22ᵀΓ)v: only the skew part of ΓL22."""
    return 0.5 * (1.0 + theta)


def level_quantities(d: LMIData, mu: float, theta: float, c: float, phi: float, level: float) -> dict | None:
    """The level-set part of the certificate (floating point; None where V is not shown positive definite).

    V >= ½uᵀRu, R = cQ − (θ/μ)²k̄_MΓ (eliminate v), so V <= V̂ gives ‖u_i‖ <= r = (2V̂ (R⁻¹)_ii)^½;
    V >= ρ_v‖v‖², ρ_v = ½γ̲k̲_m(1 − (θ/μ)²k̄_M‖S‖/c) (eliminate u: the v-Schur complement);
    V <= V̄(‖u‖, ‖v‖) = ½cλ_max(Q)x² + ½γ̄k̄_My² + (θ/μ)γ̄k̄_Mxy."""
    eps = theta / mu
    kMd, gmax, gmin = d.kMd, float(d.gamma.max()), float(d.gamma.min())
    R = c * d.Q - eps**2 * kMd * np.diag(d.gamma)
    try:
        Lc = np.linalg.cholesky(R)
    except np.linalg.LinAlgError:
        return None
    rho_v = 0.5 * gmin * d.kmd * (1.0 - eps**2 * kMd * d.norm_S / c)
    if rho_v <= 0:
        return None
    Rinv = np.linalg.inv(Lc).T @ np.linalg.inv(Lc)
    va, vc, vb = 0.5 * c * d.lambda_max_Q, 0.5 * gmax * kMd, eps * gmax * kMd

    def vbar(x, y):
        return va * x**2 + vc * y**2 + vb * x * y

    ini = d.initial
    if ini.kind == "ball":
        vstar = vbar(ini.k_a, ini.k_b)
    else:
        u, v = ini.u0, ini.v0
        Mv = np.einsum("ipq,iq->ip", ini.M0, v)
        vstar = (0.5 * c * float(np.einsum("ip,ij,jp->", u, d.Q, u))
                 + 0.5 * float(np.sum(d.gamma * np.einsum("ip,ip->i", v, Mv)))
                 + eps * float(np.sum(d.gamma * np.einsum("ip,ip->i", u, Mv))))
    vhat = (1.0 + level) * max(vstar, 1e-300) * (1 + LEVEL_ROOM)
    x_T = phi * math.sqrt(vhat / va)
    disc = vb**2 * x_T**2 - 4 * vc * (va * x_T**2 - vhat)
    y_T = (-vb * x_T + math.sqrt(max(disc, 0.0))) / (2 * vc) * (1 - LEVEL_ROOM)   # V̄(x_T, y_T) just below V̂
    r = math.sqrt(2 * vhat * float(np.max(np.diag(Rinv))))
    lam_R = float(np.linalg.eigvalsh(R)[0])
    c2 = 0.5 * (va + vc) + math.sqrt(0.25 * (va - vc) ** 2 + 0.25 * vb**2)
    return {"eps": eps, "R": R, "Rinv_diag_max": float(np.max(np.diag(Rinv))), "lambda_min_R": lam_R,
            "rho_v": rho_v, "Vbar_star": vstar, "Vhat": vhat, "x_T": x_T, "y_T": y_T, "Z": vbar(x_T, y_T),
            "X_inf": r, "X": math.sqrt(2 * vhat / lam_R), "Y": math.sqrt(vhat / rho_v), "c2": c2}


def lmi_blocks(d: LMIData, mu: float, beta1: float, beta2: float, theta: float, c: float, r: float) -> dict:
    """The constant parts of 𝕄 in the scaled coordinates (u, μv) (a congruence: 𝕄 ⪰ 0 unchanged):

        𝕄 = [[½θQ − Σν_i w1_i l_il_iᵀ − aI,  H12,                                   ½θΓ],
             [H12ᵀ,                          ½Q − θ/μ²·diag(γ(k̄_M + k_C r)) − Σν_i w2_i l_il_iᵀ − b̃I,  ½Γ],
             [½θΓ,                           ½Γ,                                    diag(ν)]]

    H12 = −½((c − θ)ΓL22 + (c − 1)L22ᵀΓ), w1 = β1²/μ², w2 = β2²/μ², b = μ²b̃."""
    G = np.diag(d.gamma)
    n = d.n
    return {"A11": 0.5 * theta * d.Q, "A22": 0.5 * d.Q - np.diag(theta / mu**2 * d.gamma * (d.kMd + d.k_C * r)),
            "H12": -0.5 * ((c - theta) * G @ d.L22 + (c - 1.0) * d.L22.T @ G),
            "Pu": 0.5 * theta * G, "Pv": 0.5 * G,
            "w1": np.full(n, beta1**2 / mu**2), "w2": np.full(n, beta2**2 / mu**2)}


class _SDP:
    """max t s.t. 𝕄(ν, a, b̃) ⪰ t·diag(λI, λI, NU_WEIGHT·λI), a x_T² − ωᵀν >= tλx_T², b̃μ²y_T² − ωᵀν >= tλμ²y_T²,
    ν >= 0, t <= 1 (λ = λ_min(Q)), in Clarabel's conic form (x = (ν, a, b̃, t); s = b − Ax in the cones);
    the parts that depend on the graph only are vectorised once."""

    def __init__(self, d: LMIData):
        import clarabel
        import scipy.sparse as sp
        self.clarabel, self.sp = clarabel, sp
        n = d.n
        N = 3 * n
        self.n, self.N = n, N
        jj, ii = np.meshgrid(np.arange(N), np.arange(N))
        keep = ii <= jj
        order = np.lexsort((ii[keep], jj[keep]))                          # upper triangle, column-major
        self.ri, self.ci = ii[keep][order], jj[keep][order]
        self.w = np.where(self.ri == self.ci, 1.0, math.sqrt(2.0))       # Clarabel's svec scaling
        L = d.L22
        self.S11 = np.empty((len(self.ri), n))
        self.S22 = np.empty((len(self.ri), n))
        self.ST = np.empty((len(self.ri), n))
        for k in range(n):
            ll = np.outer(L[k], L[k])
            self.S11[:, k] = self.svec(self._embed(ll, 0, 0))
            self.S22[:, k] = self.svec(self._embed(ll, 1, 1))
            e = np.zeros((n, n))
            e[k, k] = 1.0
            self.ST[:, k] = self.svec(self._embed(e, 2, 2))
        self.Sa = self.svec(self._embed(np.eye(n), 0, 0))
        self.Sb = self.svec(self._embed(np.eye(n), 1, 1))
        lam = d.lambda_min_Q
        self.lam = lam
        self.SD = self.svec(np.diag(np.concatenate([np.full(2 * n, lam), np.full(n, NU_WEIGHT * lam)])))
        st = clarabel.DefaultSettings()
        st.verbose = False
        st.max_iter = 200
        self.settings = st
        self.cones = [clarabel.NonnegativeConeT(n + 3), clarabel.PSDTriangleConeT(N)]
        nv = n + 3
        self.P = sp.csc_matrix((nv, nv))
        self.q = np.zeros(nv)
        self.q[-1] = -1.0

    def svec(self, M: np.ndarray) -> np.ndarray:
        return M[self.ri, self.ci] * self.w

    def _embed(self, B: np.ndarray, bi: int, bj: int) -> np.ndarray:
        n = self.n
        out = np.zeros((self.N, self.N))
        out[bi * n:(bi + 1) * n, bj * n:(bj + 1) * n] = B
        if bi != bj:
            out[bj * n:(bj + 1) * n, bi * n:(bi + 1) * n] = B.T
        return out

    def solve(self, blocks: dict, omega0: np.ndarray, x_T: float, y_T: float, mu: float):
        n, N = self.n, self.N
        M0 = np.zeros((N, N))
        M0[:n, :n] = blocks["A11"]
        M0[n:2 * n, n:2 * n] = blocks["A22"]
        M0[:n, n:2 * n] = blocks["H12"]
        M0[n:2 * n, :n] = blocks["H12"].T
        M0[:n, 2 * n:] = blocks["Pu"]
        M0[2 * n:, :n] = blocks["Pu"].T
        M0[n:2 * n, 2 * n:] = blocks["Pv"]
        M0[2 * n:, n:2 * n] = blocks["Pv"].T
        cols = np.empty((len(self.ri), n + 3))
        cols[:, :n] = -(self.ST - self.S11 * blocks["w1"][None, :] - self.S22 * blocks["w2"][None, :])
        cols[:, n] = self.Sa                      # −(−I) in block 11
        cols[:, n + 1] = self.Sb
        cols[:, n + 2] = self.SD                  # −(−tD)
        om = np.asarray(omega0, float)
        xT2, myT2 = x_T**2, mu**2 * y_T**2
        lin = np.zeros((n + 3, n + 3))
        lin[:n, :n] = -np.eye(n)                                          # ν >= 0
        lin[n, :n], lin[n, n], lin[n, n + 2] = om, -xT2, self.lam * xT2     # a x_T² − ωᵀν − tλx_T² >= 0
        lin[n + 1, :n], lin[n + 1, n + 1], lin[n + 1, n + 2] = om, -myT2, self.lam * myT2
        lin[n + 2, n + 2] = 1.0                                           # t <= 1
        blin = np.zeros(n + 3)
        blin[-1] = 1.0
        A = self.sp.csc_matrix(np.vstack([lin, cols]))
        b = np.concatenate([blin, self.svec(M0)])
        try:
            solver = self.clarabel.DefaultSolver(self.P, self.q, A, b, self.cones, self.settings)
            r = solver.solve()
        except Exception:                 # noqa: BLE001 - a failed solve is "not certified here"
            return None
        if str(r.status) not in ("Solved", "AlmostSolved"):
            return None
        x = np.asarray(r.x, float)
        if not np.all(np.isfinite(x)):
            return None
        return {"t": float(x[-1]), "nu": np.maximum(x[:n], 0.0), "a": float(x[n]), "b_scaled": float(x[n + 1]),
                "status": str(r.status)}


@dataclass
class LMIPoint:
    """The LMI certificate's numbers at gains (μ, β1, β2) and choices (θ, c, φ, s), floating point."""

    gains: tuple
    choices: tuple
    margin: float                       # the SDP's relative margin t (> T_MIN: certified in floating point)
    level: dict | None
    sdp: dict | None

    @property
    def ok(self) -> bool:
        return self.margin > T_MIN

    def quantities(self, d: "LMIData") -> dict:
        theta, c, phi, level = self.choices
        out = {"theta": theta, "c_u": c, "phi": phi, "level": level}
        if self.level is None:
            return out
        lv = self.level
        out.update({k: lv[k] for k in ("Vbar_star", "Vhat", "x_T", "y_T", "Z", "X_inf", "X", "Y", "rho_v",
                                       "lambda_min_R")})
        if self.sdp is not None:
            mu = self.gains[0]
            a, b = self.sdp["a"], mu**2 * self.sdp["b_scaled"]
            psi = min(a, b) / (mu * lv["c2"])
            out.update(a=a, b=b, c0=float(np.dot(self.sdp["nu"], d.omega0)), sdp_margin=self.margin, psi=psi,
                       rate=0.5 * min(psi, float(np.min(d.omega_rate)) if np.any(d.omega0 > 0) else psi))
        return out

    def certificate_data(self, d: "LMIData") -> dict:
        """Every number of the certificate, enough to re-check it without elgen (tests/lmi_checker.py)."""
        mu, b1, b2 = self.gains
        theta, c, phi, level = self.choices
        out = dict(d.to_dict(), kind="lmi", mu=mu, beta1=b1, beta2=b2, theta=theta, c_u=c, phi=phi, level=level)
        if self.level is not None:
            out.update(Vhat=self.level["Vhat"], x_T=self.level["x_T"], y_T=self.level["y_T"])
        if self.sdp is not None:
            out.update(nu=self.sdp["nu"].tolist(), a=self.sdp["a"], b_scaled=self.sdp["b_scaled"])
        return out


class LMISolver:
    """Searches with the LMI certificate for one problem (the design's Γ and data): the interface of
    elgen.design.solve.ChainSolver (mu_min, beta_max, best_choices), plus ``point`` and ``certificate``."""

    certifier = "lmi"
    balls = None          # k_a, k_b, ‖S‖ as validated balls (elgen.design.inputs.input_balls, proof.network)
    M0_balls = None       # M_i(q_i(0)) as balls for the initial-state certificate

    def __init__(self, data: LMIData, weights: str = "free"):
        self.d = data
        self._sdp = _SDP(data)
        self.paper_weights = weights == "paper"      # θ = c = 1: the paper's V, only the S-procedure is new

    # -- one point ------------------------------------------------------------------------------
    def point(self, gains, choices) -> LMIPoint:
        mu, b1, b2 = (float(x) for x in gains)
        theta, c, phi, level = (float(x) for x in choices)
        lv = level_quantities(self.d, mu, theta, c, phi, level)
        if lv is None:
            return LMIPoint((mu, b1, b2), (theta, c, phi, level), -math.inf, None, None)
        blocks = lmi_blocks(self.d, mu, b1, b2, theta, c, lv["X_inf"])
        sol = self._sdp.solve(blocks, self.d.omega0, lv["x_T"], lv["y_T"], mu)
        t = -math.inf if sol is None else sol["t"]
        return LMIPoint((mu, b1, b2), (theta, c, phi, level), t, lv, sol)

    def margin(self, gains, choices) -> float:
        return self.point(gains, choices).margin

    def quantities(self, gains, choices) -> dict:
        return self.point(gains, choices).quantities(self.d)

    def certificate(self, gains, choices, *, margin: float = 0.0, unproven: tuple = ()):
        """The certificate at these gains and choices, every row decided in ball arithmetic (elgen.proof.lmi)."""
        from ..proof.lmi import check_lmi_certificate
        from .result import Certificate, InequalityRow
        pt = self.point(gains, choices)
        q = pt.quantities(self.d)
        data = pt.certificate_data(self.d)
        floats = self._row_values(pt)
        if pt.level is None or pt.sdp is None:
            checked = {}
        else:
            checked = {r.key: r for r in check_lmi_certificate(data, M0_balls=self.M0_balls, balls=self.balls)}
        rows = []
        for key, name, label in ROWS:
            v, b = floats.get(key, (math.nan, 0.0))
            ok = checked[key].proven if key in checked else False
            rows.append(InequalityRow(name, label, float(v), float(b), ">", validated=ok))
        return Certificate(gains=pt.gains, choices=pt.choices, quantities=q, rows=rows, certifier="lmi",
                           margin=margin, unproven=unproven, choice_names=CHOICES, data=data,
                           proof_detail=f"SDP margin t = {pt.margin:.3g}; every row in ball arithmetic "
                                        "(elgen.proof.lmi)")

    def _row_values(self, pt: LMIPoint) -> dict:
        """Floating-point value and bound of each row, for the report (the proof decides)."""
        if pt.level is None:
            return {"R_pd": (-math.inf, 0.0)}
        lv, d = pt.level, self.d
        out = {"R_pd": (lv["lambda_min_R"], 0.0), "rho_v": (lv["rho_v"], 0.0),
               "level_initial": (lv["Vhat"], lv["Vbar_star"]), "level_corner": (lv["Vhat"], lv["Z"])}
        if pt.sdp is not None:
            mu = pt.gains[0]
            c0 = float(np.dot(pt.sdp["nu"], d.omega0))
            out["lmi"] = (pt.margin, 0.0)
            out["corner_u"] = (pt.sdp["a"] * lv["x_T"] ** 2, c0)
            out["corner_v"] = (pt.sdp["b_scaled"] * mu**2 * lv["y_T"] ** 2, c0)
        return out

    # -- free choices -----------------------------------------------------------------------------
    # searched in z = (log θ, logit φ, log(1 + s)), c = (1 + θ)/2
    def _offsets(self) -> bool:
        return bool(np.any(self.d.omega0 > 0))

    def _choices(self, z) -> tuple:
        theta = 1.0 if self.paper_weights else math.exp(min(z[0], 0.0))
        phi = 1.0 / (1.0 + math.exp(-z[1]))
        return (theta, default_c(theta), phi, math.expm1(max(z[2], 0.0)))

    @staticmethod
    def _z(ch) -> list:
        theta, _, phi, level = ch
        phi = min(max(phi, 1e-9), 1 - 1e-9)
        return [math.log(theta), math.log(phi / (1 - phi)), math.log1p(level)]

    def _local(self, gains, z0, m0, steps, evals: int) -> tuple[list, float]:
        """Compass search from z0 (margin m0) over the coordinates with a non-zero step."""
        z, m = list(z0), m0
        steps = list(steps)
        used = 0
        while used < evals and max(steps) > 1e-3:
            improved = False
            for k, st in enumerate(steps):
                if st <= 1e-3:
                    continue
                for sgn in (1.0, -1.0):
                    zz = list(z)
                    zz[k] += sgn * st
                    if k == 0 and zz[0] > 0.0:
                        continue
                    if k == 2 and zz[2] < 0.0:
                        zz[2] = 0.0
                    if zz == z:
                        continue
                    mm = self.margin(gains, self._choices(zz))
                    used += 1
                    if mm > m:
                        z, m, improved = zz, mm, True
                        break
                if used >= evals:
                    break
            if not improved:
                steps = [st / 2 for st in steps]
        return z, m

    def best_choices(self, gains, *, choices=None, optimize: bool = True, evals: int = 24) -> tuple[tuple, float]:
        """The choices maximising the SDP's margin: a grid (θ, and the corner and level when the trigger has
        an offset), then a compass search; from ``choices`` alone when they are given (a warm start)."""
        if choices is not None:
            ch = tuple(float(x) for x in choices)
            m = self.margin(gains, ch)
            if not optimize:
                return ch, m
            starts = [(self._z(ch), m)]
        else:
            starts = []
            if not self._offsets():
                phis, levels = (0.6,), (0.0,)
            elif evals <= 0:                    # a scan: the coarsest grid
                phis, levels = (0.95,), (0.0, 30.0, 300.0)
            else:
                phis, levels = (0.9, 0.99), (0.0, 10.0, 100.0, 1000.0)
            for th in ((1.0,) if self.paper_weights else THETA_COARSE):
                for phi in phis:
                    for lev in levels:
                        ch = (th, default_c(th), phi, lev)
                        starts.append((self._z(ch), self.margin(gains, ch)))
        z0, m0 = max(starts, key=lambda t: t[1])
        if not math.isfinite(m0):
            return self._choices(z0), m0
        if evals <= 0:
            return self._choices(z0), m0
        steps = [0.0 if self.paper_weights else 0.35] + ([1.0, 1.0] if self._offsets() else [0.0, 0.0])
        if max(steps) == 0.0:
            return self._choices(z0), m0
        z, m = self._local(gains, z0, m0, steps, evals)
        return self._choices(z), m

    # -- μ ----------------------------------------------------------------------------------------
    def mu_lo(self) -> float:
        """A safe lower end for the scan: μ*_5 / 20 (μ*_5 = (γ̄k̄_M/λ_min(Q))^½, eq. cond_mu_Vb)."""
        d = self.d
        return math.sqrt(float(d.gamma.max()) * d.kMd / d.lambda_min_Q) / 20.0

    def _boundary(self, make_gains, lo: float, hi: float, ch, feasible_high: bool, geometric: bool,
                  tol: float = REL_TOL) -> tuple:
        """Bisection of [lo, hi] for the certified set's boundary: the choices re-optimised locally (warm)
        down to a 10⁻³ bracket, then at fixed choices to ``tol``. Returns (value certified, its choices)."""
        def split(a, b):
            return math.sqrt(a * b) if geometric else 0.5 * (a + b)

        def width(a, b):
            return (b / a - 1) if geometric else (b - a) / max(b, 1e-300)

        while width(lo, hi) > max(1e-3, tol):
            mid = split(lo, hi)
            c2, m = self.best_choices(make_gains(mid), choices=ch, evals=LOCAL_EVALS_BOUNDARY)
            if not m > T_MIN:                   # the warm start may be stuck: the grid from scratch once
                c3, m3 = self.best_choices(make_gains(mid), evals=LOCAL_EVALS_BOUNDARY)
                if m3 > m:
                    c2, m = c3, m3
            ok = m > T_MIN
            if ok:
                ch = c2
            if ok == feasible_high:
                hi = mid
            else:
                lo = mid
        while width(lo, hi) > tol:
            mid = split(lo, hi)
            ok = self.margin(make_gains(mid), ch) > T_MIN
            if ok == feasible_high:
                hi = mid
            else:
                lo = mid
        return (hi if feasible_high else lo), ch

    def mu_min(self, beta1: float = 0.0, beta2: float = 0.0, *, choices=None, optimize: bool = True,
               polish: bool = True, tol: float = REL_TOL) -> Search:
        """Doubling from μ*_5/4 (each μ with the global grid of choices) to a certified μ, then the boundary
        (to the relative ``tol``)."""
        mk = lambda mu: (mu, beta1, beta2)
        d = self.d
        mu5 = math.sqrt(float(d.gamma.max()) * d.kMd / d.lambda_min_Q)        # eq. cond_mu_Vb
        prev, hi, ch = mu5 / 8, None, None
        mu = mu5 / 4
        for _ in range(MU_DOUBLINGS):
            c2, m = self.best_choices(mk(mu), optimize=optimize, evals=0) if choices is None else \
                self.best_choices(mk(mu), choices=choices, optimize=optimize, evals=0)
            if m > T_MIN:
                hi, ch = mu, c2
                break
            prev, mu = mu, 2 * mu
        if hi is None:
            return Search(math.inf, None, None, False, "scan")
        ch, _ = self.best_choices(mk(hi), choices=ch, optimize=optimize)
        val, ch = self._boundary(mk, prev, hi, ch, True, True, tol)
        return Search(float(val), mk(float(val)), tuple(ch), True, "bisection")

    def beta_ray_max(self, mu: float, direction, *, cap: float) -> float:
        """The largest certified ρ <= cap with (β1, β2) = ρ·direction at μ (0 when β = 0 is not certified)."""
        d1, d2 = (float(x) for x in direction)
        mk = lambda r: (mu, r * d1, r * d2)
        ch, m = self.best_choices(mk(0.0))
        if not m > T_MIN:
            return 0.0
        ch2, m2 = self.best_choices(mk(cap), choices=ch, evals=LOCAL_EVALS_BOUNDARY)
        if m2 > T_MIN:
            return float(cap)
        val, _ = self._boundary(mk, 0.0, cap, ch, False, False, tol=1e-4)
        return float(val)

    # -- β ----------------------------------------------------------------------------------------
    @staticmethod
    def _beta_gains(mu, kind, b):
        return {"beta1": (mu, b, 0.0), "beta2": (mu, 0.0, b), "beta_eq": (mu, b, b)}[kind]

    def beta_max(self, mu: float, kind: str, *, choices=None, optimize: bool = True) -> Search:
        mk = lambda b: self._beta_gains(mu, kind, b)
        ch, m = self.best_choices(mk(0.0), choices=choices, optimize=optimize)
        if not m > T_MIN:
            ch, m = self.best_choices(mk(0.0), optimize=optimize)
            if not m > T_MIN:
                return Search(0.0, None, None, False, "scan")
        lo, hi = 0.0, 0.25
        while hi < 1e4:
            c2, m = self.best_choices(mk(hi), choices=ch, optimize=optimize, evals=12)
            if not m > T_MIN:
                break
            lo, ch, hi = hi, c2, hi * 2
        val, ch = self._boundary(mk, lo, hi, ch, False, False)
        return Search(float(val), mk(float(val)), tuple(ch), True, "bisection")


def lmi_data(spec, inputs, g, initial: str = "ball") -> LMIData:
    """The LMI certificate's problem for a spec (its scaled graph), the design inputs and a Γ candidate."""
    from .inputs import trigger_omega_scale
    n = spec.n
    tr = spec.trigger
    om = np.asarray(trigger_omega_scale(spec), float)
    rate = np.asarray(tr.omega_rate if tr.omega_rate is not None else np.ones(n), float)
    if initial == "ball":
        ini = InitialSet("ball", k_a=inputs.k_a, k_b=inputs.k_b)
    else:
        u0 = spec.initial.q - spec.initial.leader[None, :]
        v0 = np.asarray(spec.initial.dq, float)
        M0 = []
        for i in range(n):
            model, par = spec.follower_model(i)
            M0.append(np.asarray(model.M(spec.initial.q[i], par), float))
        M0 = np.stack(M0)
        ini = InitialSet("state", u0=np.asarray(u0, float), v0=v0, M0=M0)
    return LMIData(L22=np.asarray(spec.network.L22, float), gamma=np.asarray(g.choice.gamma, float),
                   k_m=inputs.k_m, k_M=inputs.k_M, k_C=inputs.k_C, delta=inputs.delta, omega0=om,
                   omega_rate=rate, initial=ini)


def initial_inertia_balls(spec) -> list:
    """M_i(q_i(0)) of every follower in ball arithmetic (its SX graph at the spec's exact floats)."""
    import casadi as ca
    from flint import arb

    from ..proof.ball import working_precision
    from ..proof.sx_arb import BallFunction
    out, cache = [], {}
    with working_precision(128):
        for i in range(spec.n):
            model, par = spec.follower_model(i)
            if id(model) not in cache:
                f = ca.Function("M0", [model.q_sx, model.p_sx], [ca.densify(ca.vec(model.M_sx))])
                cache[id(model)] = BallFunction(f, f"M(q) of agent '{model.name}'")
            F = cache[id(model)]
            q = [arb(float(x)) for x in spec.initial.q[i]]
            pv = [arb(float(x)) for x in np.asarray(par, float).ravel()]
            vec = F([q, pv])[0]
            p = model.dof
            out.append([[vec[a + b * p] for b in range(p)] for a in range(p)])     # column-major
    return out
