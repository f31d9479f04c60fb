"""The repaired Appendix-B chain of the constant-gain controller (Theorem theorem:directed_main_MI) as
CasADi expressions of the gains (μ, β1, β2), the free choices (split, θx, θy) and the data.

Every quantity of subsection subsec:IC_bound and of the proof is an entry of ``chain_quantities``;
``chain_rows`` lists the inequalities of the certificate. The repairs are documented, with their
equation labels, in docs/gain-design.md; the comments here name the label of each formula.

Convention (repair R6 of the docs): the reference gain of subsec:IC_bound (the paper's μ*_3) is the μ
being certified, so 𝒳_1, 𝒴_1, 𝒳, 𝒴 are functions of μ.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .coefficients import p_coefficients
from .lemmas import corollary_bounds, lemma_b_bound

DATA = ("k_m", "k_M", "k_C", "k_a", "k_b", "omega_bar0", "delta", "lambda_min_Q", "lambda_max_Q",
        "gamma_min", "gamma_max", "norm_L22", "norm_S")
GAINS = ("mu", "beta1", "beta2")
CHOICES = ("split", "theta_x", "theta_y")

# (key, symbol as printed in reports, what it is)
QUANTITIES = (
    ("kM_delta", "k_M+δ", "upper bound of M used (P2 with margin δ)"),
    ("km_delta", "k_m-δ", "lower bound of M used (P2 with margin δ)"),
    ("mu1", "μ*_1", "L_μ > 0 (subsec:IC_bound, as printed; not needed after repair)"),
    ("mu2", "μ*_2", "N_μ > 0 (subsec:IC_bound, as printed; not needed after repair)"),
    ("mu3", "μ*_3", "max(μ*_1, μ*_2) (as printed; replaced by μ*_4)"),
    ("rho1", "ρ_1", "v-Schur complement of L_μ, with γ factors"),
    ("rho2", "ρ_2", "v-Schur complement of N_μ, with γ factors"),
    ("rho3", "ρ_3", "V >= ρ_3 ‖v‖² (Lemma W_bound on G; used)"),
    ("rho3_paper", "ρ_3 (paper form)", "½γ̲(k_m-δ) − ½μ⁻²γ̄²(k_M+δ)²‖Q⁻¹‖"),
    ("rho3_sharp", "ρ_3 (sharp)", "½γ̲(k_m-δ) − ½μ⁻²γ̲(k_M+δ)²‖Γ^½Q⁻¹Γ^½‖"),
    ("rho3_schur", "ρ_3 (Schur)", "½γ̲(k_m-δ)(1 − μ⁻²(k_M+δ)‖Γ^½Q⁻¹Γ^½‖): the v-Schur complement of G"),
    ("rho3_u", "ρ_3u", "V >= ρ_3u ‖u‖² (Lemma W_bound on G; used)"),
    ("rho_order", "ρ_1 >= ρ_3 > ρ_2", "the printed ordering (1 = holds); not needed after repair"),
    ("mu4", "μ*_4", "ρ_3 > 0 for μ > μ*_4 (replaces μ*_3)"),
    ("mu5", "μ*_5", "eq. cond_mu_Vb: V positive definite, ρ_3u > 0"),
    ("Vbar_star", "V̄*", "V̄_μ(k_a, k_b) >= V(0)"),
    ("X1", "𝒳_1", "sqrt(V̄*/ρ_3u)"),
    ("Y1", "𝒴_1", "sqrt(V̄*/ρ_3)"),
    ("x_T", "𝒳-ϑ_0", "corner of 𝒯 in ‖u‖: θx 𝒳_1"),
    ("y_T", "𝒴-φ_0", "corner of 𝒯 in ‖v‖: θy 𝒴_1"),
    ("Z", "𝒵", "V̄_μ at the corner of 𝒯 (bound of V on 𝒯)"),
    ("Vhat_star", "V̂*", "the invariant level: max(V̄*, 𝒵)"),
    ("X", "𝒳", "sqrt(V̂*/ρ_3u): ‖u(t)‖ <= 𝒳"),
    ("Y", "𝒴", "sqrt(V̂*/ρ_3): ‖v(t)‖ <= 𝒴"),
    ("vartheta0", "ϑ_0", "𝒳 − x_T"),
    ("varphi0", "φ_0", "𝒴 − y_T"),
    ("A1", "A_1", "eq. p_uv_def"),
    ("A2", "A_2", "eq. p_uv_def (repaired: ‖L22‖ on μβ2)"),
    ("A3", "A_3", "eq. p_uv_def"),
    ("A4", "A_4", "eq. p_uv_def (repaired: γ̄‖L22‖(β1+β2))"),
    ("A5", "A_5(0)", "eq. p_uv_def at t = 0"),
    ("A6", "A_6(μ,0)", "eq. p_uv_def at t = 0"),
    ("a_star", "a*", "Corollary 2: (1 − split) A_1"),
    ("a1", "a_1", "Corollary 2: split A_1"),
    ("a_bound", "e/(𝒳−ϑ_0)", "Corollary 2 a-condition: a_1 must exceed this"),
    ("b_star", "b*", "Lemma bounded_pd_function: A_3 𝒳 + A_4²/(4a*)"),
    ("b1x", "b_1,x", "Corollary 2: f²/(4(a_1 x_T² − e x_T))"),
    ("b1y", "b_1,y", "Corollary 2: e²/(4 a_1 y_T²) + f/y_T"),
    ("b_required", "b* + max(b_1,x, b_1,y)", "Corollary 2 b-condition: A_2 must exceed this"),
    ("b_lemma", "A_3𝒳 + A_4²/(4A_1)", "Lemma bounded_pd_function at t -> inf (implied)"),
    ("kappa_p", "κ_p", "Part 3: p(x, y) >= κ_p (x² + y²) on [0, 𝒳] x [0, inf) once ω̄ = 0"),
    ("c2", "c_2", "Part 3: V <= c_2 (‖u‖² + ‖v‖²)"),
    ("psi", "ψ", "Part 3: √V decays at least like exp(−ψ t) once ω̄ = 0: κ_p/(2 μ c_2)"),
    ("beta1_bound", "β1 bound", "A_1 > 0: β1 < μ λ_min(Q)/(2 γ̄ ‖L22‖)"),
    ("beta2_bound", "β2 bound", "eq. beta2_req repaired: A_2 > 0"),
)
QUANTITY_KEYS = tuple(q[0] for q in QUANTITIES)


def vbar(d: dict, mu, x, y):
    """Repaired eq. V_bar as a function of the norms: V <= V̄_μ(‖u‖, ‖v‖) for every μ > 0 (eq. lyapunov_upperbound)."""
    kMd = d["k_M"] + d["delta"]
    return 0.5 * d["lambda_max_Q"] * x**2 + 0.5 * d["gamma_max"] * kMd * y**2 + d["gamma_max"] * kMd * x * y / mu


def chain_quantities(d: dict, mu, beta1, beta2, split, theta_x, theta_y, rho3: str = "schur", *,
                     guard: bool = True) -> dict:
    """All quantities of the repaired chain, in the order of QUANTITIES, as SX expressions of SX arguments.
    Numbers come from ``Chain`` (the compiled Functions)."""
    lmin, lmax, gl, gu = d["lambda_min_Q"], d["lambda_max_Q"], d["gamma_min"], d["gamma_max"]
    ell = d["norm_L22"]
    kMd, kmd = d["k_M"] + d["delta"], d["k_m"] - d["delta"]
    q = {"kM_delta": kMd, "km_delta": kmd}
    q["mu1"] = ca.sqrt(gu * kMd / (2 * lmax))                      # subsec:IC_bound, L_μ > 0
    q["mu2"] = ca.sqrt(2 * gl * kmd / lmin)                        # subsec:IC_bound, N_μ > 0
    q["mu3"] = ca.fmax(q["mu1"], q["mu2"])
    q["rho1"] = 0.5 * gu * kMd - 0.25 * gu**2 * kMd**2 / (lmax * mu**2)    # ρ_1 with γ̄ factors
    q["rho2"] = 0.5 * gl * kmd - gl**2 * kmd**2 / (lmin * mu**2)           # ρ_2 with γ̲ factors
    q["rho3_paper"] = 0.5 * gl * kmd - 0.5 * gu**2 * kMd**2 / (lmin * mu**2)  # ρ_3 with γ factors
    q["rho3_sharp"] = 0.5 * gl * kmd - 0.5 * gl * kMd**2 * d["norm_S"] / mu**2
    # v-Schur complement of G: ½X − ½μ⁻²XQ⁻¹X = ½X^½(I − μ⁻²X^½Q⁻¹X^½)X^½, X = Γ_pM, ‖X^½Q⁻¹X^½‖ <= k̄_M‖S‖
    q["rho3_schur"] = 0.5 * gl * kmd * (1 - kMd * d["norm_S"] / mu**2)
    q["rho3"] = {"schur": q["rho3_schur"], "sharp": q["rho3_sharp"], "paper": q["rho3_paper"]}[rho3]
    q["rho3_u"] = 0.5 * lmin - 0.5 * gu * kMd / mu**2                       # u-Schur complement of G
    q["rho_order"] = ca.if_else(ca.logic_and(q["rho1"] >= q["rho3"], q["rho3"] > q["rho2"]), 1.0, 0.0)
    if rho3 == "schur":
        q["mu4"] = ca.sqrt(kMd * d["norm_S"])
    elif rho3 == "sharp":
        q["mu4"] = ca.sqrt(kMd**2 * d["norm_S"] / kmd)
    else:
        q["mu4"] = ca.sqrt(gu**2 * kMd**2 / (gl * kmd * lmin))
    q["mu5"] = ca.sqrt(gu * kMd / lmin)                                      # eq. cond_mu_Vb
    q["Vbar_star"] = vbar(d, mu, d["k_a"], d["k_b"])                         # V̄* (at μ, ½λ_max)
    q["X1"] = ca.sqrt(q["Vbar_star"] / q["rho3_u"])
    q["Y1"] = ca.sqrt(q["Vbar_star"] / q["rho3"])                            # printed: ρ_2(μ*_3)
    q["x_T"] = theta_x * q["X1"]
    q["y_T"] = theta_y * q["Y1"]
    q["Z"] = vbar(d, mu, q["x_T"], q["y_T"])
    q["Vhat_star"] = ca.fmax(q["Vbar_star"], q["Z"])                         # printed: V̄(𝒳_1, 𝒴_1)
    q["X"] = ca.sqrt(q["Vhat_star"] / q["rho3_u"])
    q["Y"] = ca.sqrt(q["Vhat_star"] / q["rho3"])                             # printed: ρ_2(μ*_3)
    q["vartheta0"] = q["X"] - q["x_T"]
    q["varphi0"] = q["Y"] - q["y_T"]
    A = p_coefficients(mu, beta1, beta2, lambda_min_Q=lmin, gamma_max=gu, norm_L22=ell, k_M=kMd,
                       k_C=d["k_C"], omega_bar=d["omega_bar0"])
    q.update(A.as_dict())
    cb = corollary_bounds(A.A1, A.A3, A.A4, A.A5, A.A6, q["X"], q["x_T"], q["y_T"], split, guard=guard)
    q["a_star"], q["a1"], q["a_bound"] = cb.a_star, cb.a1, cb.a_bound
    q["b_star"], q["b1x"], q["b1y"] = cb.b_star, cb.b1x, cb.b1y
    q["b_required"] = ca.fmax(cb.b_required_x, cb.b_required_y)
    q["b_lemma"] = lemma_b_bound(A.A1, A.A3, A.A4, q["X"])
    if guard:
        q["b_lemma"] = ca.if_else(A.A1 > 0, q["b_lemma"], np.inf)
    # Part 3 (repaired): p_∞ >= A1 x² + (A2 − A3 𝒳) y² − A4 x y >= κ_p (x² + y²) for x <= 𝒳
    pa, pc, pb = A.A1, A.A2 - A.A3 * q["X"], -0.5 * A.A4
    q["kappa_p"] = 0.5 * (pa + pc) - ca.sqrt(0.25 * (pa - pc) ** 2 + pb**2)
    va, vc, vb2 = 0.5 * lmax, 0.5 * gu * kMd, 0.5 * gu * kMd / mu              # V̄_μ as a quadratic form
    q["c2"] = 0.5 * (va + vc) + ca.sqrt(0.25 * (va - vc) ** 2 + vb2**2)
    q["psi"] = q["kappa_p"] / (2 * mu * q["c2"])
    q["beta1_bound"] = mu * lmin / (2 * gu * ell)                            # A_1 > 0
    q["beta2_bound"] = (mu * lmin / 2 - gu * kMd / mu) / (gu * ell)          # eq. beta2_req, repaired
    q["_b_required_x"], q["_b_required_y"] = cb.b_required_x, cb.b_required_y
    return q


@dataclass(frozen=True)
class RowDef:
    name: str
    label: str
    value: str          # key of the quantity (or gain) compared
    bound: str
    sense: str          # ">" value must exceed bound, "<" value must stay below it
    scale: str          # key of a positive normaliser for the margin used by the solvers


ROWS = (
    RowDef("mu > mu*_5 (V positive definite)", "eq:cond_mu_Vb", "mu", "mu5", ">", "mu"),
    RowDef("mu > mu*_4 (rho_3 > 0)", "subsec:IC_bound", "mu", "mu4", ">", "mu"),
    RowDef("beta1 < beta1 bound (A_1 > 0)", "eq:p_uv_def", "beta1", "beta1_bound", "<", "beta1_bound"),
    RowDef("beta2 < beta2 bound (A_2 > 0)", "eq:beta2_req", "beta2", "beta2_bound", "<", "beta1_bound"),
    RowDef("a-condition: a_1 > e/(X - vartheta_0)", "cor:bounded_pd_function_2", "a1", "a_bound", ">", "_half_lmin"),
    RowDef("b-condition on U: A_2 > b* + b_1,x", "cor:bounded_pd_function_2", "A2", "_b_required_x", ">", "_half_lmu2"),
    RowDef("b-condition on V: A_2 > b* + b_1,y", "cor:bounded_pd_function_2", "A2", "_b_required_y", ">", "_half_lmu2"),
    RowDef("Lemma at t -> inf: A_2 > A_3 X + A_4^2/(4 A_1)", "lem:bounded_pd_function", "A2", "b_lemma", ">",
           "_half_lmu2"),
)


def row_margins(q: dict, gains: dict, d: dict) -> list:
    """Normalised margins (> 0 where a row holds), one per ROWS entry."""
    env = dict(q, **gains, _half_lmin=0.5 * d["lambda_min_Q"], _half_lmu2=0.5 * d["lambda_min_Q"] * gains["mu"]**2)
    out = []
    for r in ROWS:
        diff = env[r.value] - env[r.bound] if r.sense == ">" else env[r.bound] - env[r.value]
        out.append(diff / env[r.scale])
    return out


class Chain:
    """The chain compiled to CasADi Functions: quantities and row margins of (data, gains, choices)."""

    def __init__(self, rho3: str = "schur"):
        self.rho3 = rho3
        data = ca.SX.sym("data", len(DATA))
        gains = ca.SX.sym("gains", len(GAINS))
        choices = ca.SX.sym("choices", len(CHOICES))
        d = dict(zip(DATA, ca.vertsplit(data)))
        g = dict(zip(GAINS, ca.vertsplit(gains)))
        c = dict(zip(CHOICES, ca.vertsplit(choices)))
        q = chain_quantities(d, g["mu"], g["beta1"], g["beta2"], c["split"], c["theta_x"], c["theta_y"], rho3)
        self.data_sx, self.gains_sx, self.choices_sx = data, gains, choices
        self.margins_sx = ca.vertcat(*row_margins(q, g, d))
        raw = chain_quantities(d, g["mu"], g["beta1"], g["beta2"], c["split"], c["theta_x"], c["theta_y"], rho3,
                               guard=False)
        # for the optimiser: no +inf guards (the a-condition and A_1 > 0 rows keep the domain valid)
        self.f_margins_raw = ca.Function("chain_margins_raw", [data, gains, choices],
                                         [ca.vertcat(*row_margins(raw, g, d))])
        self.f_quantities = ca.Function("chain_quantities", [data, gains, choices],
                                        [ca.vertcat(*[q[k] for k in QUANTITY_KEYS])])
        self.f_rows = ca.Function("chain_rows", [data, gains, choices],
                                  [ca.vertcat(*[q[r.value] if r.value in q else g[r.value] for r in ROWS]),
                                   ca.vertcat(*[q[r.bound] for r in ROWS])])
        self.f_margins = ca.Function("chain_margins", [data, gains, choices], [self.margins_sx])
        self.f_margins_quantities = ca.Function("chain_margins_quantities", [data, gains, choices],
                                                [self.margins_sx, ca.vertcat(*[q[k] for k in QUANTITY_KEYS])])
        self._bmaps: dict[int, ca.Function] = {}
        self._maps: dict[int, ca.Function] = {}
        self._qmaps: dict[int, ca.Function] = {}

    def quantities(self, data, gains, choices) -> dict:
        vals = np.array(self.f_quantities(data, gains, choices)).ravel()
        return dict(zip(QUANTITY_KEYS, vals.tolist()))

    def rows(self, data, gains, choices) -> list[tuple[RowDef, float, float]]:
        v, b = self.f_rows(data, gains, choices)
        return list(zip(ROWS, np.array(v).ravel().tolist(), np.array(b).ravel().tolist()))

    def margins(self, data, gains, choices) -> np.ndarray:
        m = np.array(self.f_margins(data, gains, choices)).ravel()
        return np.where(np.isnan(m), -np.inf, m)

    def margins_batch(self, data, gains: np.ndarray, choices: np.ndarray) -> np.ndarray:
        """Margins for N columns of gains (3, N) and choices (3, N); returns (N, rows)."""
        N = gains.shape[1]
        P = 1 << max(N - 1, 0).bit_length()          # maps of power-of-two sizes, padded: few to build
        if P not in self._maps:
            self._maps[P] = self.f_margins.map(P)
        pad = lambda a: np.hstack([a, np.repeat(a[:, -1:], P - N, axis=1)]) if P > N else a
        m = np.array(self._maps[P](np.asarray(data, float), pad(gains), pad(choices))).T[:N]
        return np.where(np.isnan(m), -np.inf, m)

    def quantities_batch(self, data, gains: np.ndarray, choices: np.ndarray) -> np.ndarray:
        """Quantities for N columns of gains and choices; returns (len(QUANTITY_KEYS), N)."""
        N = gains.shape[1]
        P = 1 << max(N - 1, 0).bit_length()          # maps of power-of-two sizes, padded: few to build
        if P not in self._qmaps:
            self._qmaps[P] = self.f_quantities.map(P)
        pad = lambda a: np.hstack([a, np.repeat(a[:, -1:], P - N, axis=1)]) if P > N else a
        return np.array(self._qmaps[P](np.asarray(data, float), pad(gains), pad(choices)))[:, :N]

    def margins_quantities_batch(self, data, gains: np.ndarray, choices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """margins_batch and quantities_batch in one call: ((N, rows), (len(QUANTITY_KEYS), N))."""
        N = gains.shape[1]
        P = 1 << max(N - 1, 0).bit_length()
        if P not in self._bmaps:
            self._bmaps[P] = self.f_margins_quantities.map(P)
        pad = lambda a: np.hstack([a, np.repeat(a[:, -1:], P - N, axis=1)]) if P > N else a
        m, q = self._bmaps[P](np.asarray(data, float), pad(gains), pad(choices))
        m = np.array(m).T[:N]
        return np.where(np.isnan(m), -np.inf, m), np.array(q)[:, :N]
