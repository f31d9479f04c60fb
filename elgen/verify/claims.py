"""The Lyapunov-like functions of the proofs and what each proof claims about them, as CasADi expressions.

A claim compares ``lhs`` with ``rhs`` (functions of the state x, the trigger errors w and time t):
``identity`` lhs = rhs, ``upper`` lhs ≤ rhs (usually V̇ ≤ bound, valid on the trigger set),
``positive`` lhs > 0, ``matrix_pd`` the symmetric matrix ``lhs`` > 0; ``integral`` claims need a whole
trajectory and are evaluated there only. V̇ is the gradient of V times the closed-loop right-hand
side (``ca.jtimes``), never a finite difference.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .closed_loop import Loop, norm


@dataclass
class Claim:
    name: str
    title: str
    label: str
    kind: str                       # identity | upper | positive | matrix_pd | integral | trigger
    lhs: ca.SX | None = None
    rhs: ca.SX | None = None
    needs_trigger: bool = False     # holds only for errors inside the trigger set
    informational: bool = False     # reported, never fails the verification (e.g. a form as printed)
    search: bool = True             # included in the state-space search
    extra: dict = field(default_factory=dict)


@dataclass
class LyapunovSetup:
    loop: Loop
    V: ca.SX
    Vdot: ca.SX
    claims: list[Claim]
    constants: dict                 # μ̄, a, χ, Γ, ... as used


def _sum_sq(blocks) -> ca.SX:
    return sum(ca.dot(b, b) for b in blocks)


def variable_gain(loop: Loop, mu_bar: float | None = None, a: float | None = None) -> LyapunovSetup:
    """Section III, eq. lyapunov_candidate_undirected; the identity eq. Vdot and the bounds after it."""
    d, n = loop.data, loop.n
    u, v, e, mu = loop.parts["u"], loop.parts["v"], loop.parts["e"], loop.parts["mu"]
    uu, vv = ca.vertcat(*u), ca.vertcat(*v)
    alpha = d["alpha"]
    beta = d["beta"] if d["beta"] is not None else np.zeros(n)
    beta_eff = {"mixed": beta, "state": beta ** 2, "time": np.zeros(n)}[loop.trigger]
    bmax = float(np.max(beta_eff))
    a = max(np.sqrt(bmax), 0.5) if a is None else float(a)       # a >= 1/2 keeps the printed + ω̄(t)
    mu_bar = a + bmax / a if mu_bar is None else float(mu_bar)
    chi = mu_bar - a / 2 - bmax / (2 * a)
    L22 = d["L22"]
    V1 = 0.5 * ca.dot(uu, ca.mtimes(ca.DM(np.kron(L22, np.eye(loop.p))), uu))
    V2 = 0.5 * sum(ca.dot(v[i], ca.mtimes(d["M"][i], v[i])) for i in range(n))
    V3 = sum((mu[i] - mu_bar) ** 2 / (2 * alpha) for i in range(n))
    V = V1 + V2 + V3
    Vdot = ca.jtimes(V, loop.x, loop.f)
    ve = sum(ca.dot(v[i], e[i]) for i in range(n))
    kappa, rate, t = d["omega_scale"], d["omega_rate"], loop.t
    if loop.trigger == "mixed":
        omega_bar, omega_int = sum(kappa[i] * ca.exp(-rate[i] * t) for i in range(n)), float(np.sum(kappa / rate))
    elif loop.trigger == "time":
        omega_bar = sum(kappa[i] ** 2 * ca.exp(-2 * rate[i] * t) for i in range(n))
        omega_int = float(np.sum(kappa ** 2 / (2 * rate)))
    else:
        omega_bar, omega_int = ca.SX(0), 0.0
    vv2 = ca.dot(vv, vv)
    claims = [
        Claim("vdot_identity", "Vdot = -mu_bar |v|^2 - v'e (sign derived)", "Vdot", "identity",
              Vdot, -mu_bar * vv2 - ve),
        Claim("vdot_identity_printed", "Vdot = -mu_bar |v|^2 + v'e (as printed)", "Vdot", "identity",
              Vdot, -mu_bar * vv2 + ve, informational=True),
        Claim("vdot_bound", "Vdot <= -chi |v|^2 + omega_bar(t)", "Vdot (bound below it)", "upper",
              Vdot, -chi * vv2 + omega_bar, needs_trigger=True),
        Claim("integral_bound", "V(t) + chi int |v|^2 <= V(0) + sum kappa_i/eps_i",
              "integral below Vdot", "integral", extra={"rate": chi * vv2, "budget": omega_int}),
    ]
    return LyapunovSetup(loop, V, Vdot, claims, {"mu_bar": mu_bar, "a": a, "chi": chi, "beta_eff_max": bmax,
                                                  "omega_integral": omega_int})


def constant_gain(loop: Loop, gamma: np.ndarray, p_bound=None) -> LyapunovSetup:
    """Appendix B, eq. lyapunov_candidate with Q = Γ L22 + L22ᵀ Γ; eq. lyapunov_candidate_derivative_b,
    eq. cond_mu_Va, and (when given) the bound V̇ ≤ −μ⁻¹ p(‖u‖, ‖v‖) of eq. p_uv_def."""
    d, n, p = loop.data, loop.n, loop.p
    u, v, e = loop.parts["u"], loop.parts["v"], loop.parts["e"]
    uu, vv = ca.vertcat(*u), ca.vertcat(*v)
    mu, L22 = d["mu"], d["L22"]
    G = np.diag(gamma)
    Q = G @ L22 + L22.T @ G
    Qp = ca.DM(np.kron(Q, np.eye(p)))
    GM = [gamma[i] * d["M"][i] for i in range(n)]
    V = 0.5 * ca.dot(uu, ca.mtimes(Qp, uu)) + sum(0.5 * ca.dot(v[i], ca.mtimes(GM[i], v[i]))
                                                 + ca.dot(u[i], ca.mtimes(GM[i], v[i])) / mu for i in range(n))
    Vdot = ca.jtimes(V, loop.x, loop.f)
    rhs_b = (-0.5 * mu * ca.dot(vv, ca.mtimes(Qp, vv)) - 0.5 / mu * ca.dot(uu, ca.mtimes(Qp, uu))
             + sum(ca.dot(v[i], ca.mtimes(GM[i], v[i])) / mu
                   + gamma[i] * ca.dot(u[i], ca.mtimes(d["C"][i].T, v[i])) / mu
                   - gamma[i] * ca.dot(v[i], e[i]) - gamma[i] * ca.dot(u[i], e[i]) / mu for i in range(n)))
    Mblk = ca.diagcat(*GM)
    pd_matrix = 0.5 * Qp - 0.5 / mu ** 2 * Mblk                     # eq. cond_mu_Va
    claims = [
        Claim("vdot_identity", "Vdot = eq. lyapunov_candidate_derivative_b", "lyapunov_candidate_derivative_b",
              "identity", Vdot, rhs_b),
        Claim("v_positive_definite", "Q/2 - mu^-2 Gamma_p M(q)/2 > 0 (V positive definite)", "cond_mu_Va",
              "matrix_pd", pd_matrix),
        Claim("v_positive", "V > 0 along the trajectory", "lyapunov_candidate", "positive", V, search=False),
    ]
    if p_bound is not None:
        claims.append(Claim("vdot_bound", "Vdot <= -mu^-1 p(|u|, |v|)", "p_uv_def", "upper", Vdot,
                            -p_bound(norm(uu), norm(vv), loop.t) / mu, needs_trigger=True))
    return LyapunovSetup(loop, V, Vdot, claims, {"gamma": np.asarray(gamma), "Q": Q,
                                                  "lambda_min_Q": float(np.linalg.eigvalsh(Q)[0])})


def adaptive(loop: Loop) -> LyapunovSetup:
    """Section V, eq. r7 with Θ̃ = Θ − Θ̂ (eq. r11); the identity behind eq. r6, eq. r6 and eq. r8."""
    d, n = loop.data, loop.n
    s, e, eps, th = loop.parts["s"], loop.parts["e"], loop.parts["eps"], loop.parts["theta_hat"]
    K, Lam, gam = d["K"], d["Lambda"], d["gamma"]
    kappa, rate, t = d["omega_scale"], d["omega_rate"], loop.t
    V = 0
    for i in range(n):
        tt = d["theta_true"][i] - th[i]
        V += 0.5 * ca.dot(s[i], ca.mtimes(d["M"][i], s[i])) + 0.5 * ca.dot(tt, ca.mtimes(ca.DM(np.linalg.inv(Lam[i])), tt))
    Vdot = ca.jtimes(V, loop.x, loop.f)
    ident = sum(-ca.dot(s[i], ca.mtimes(ca.DM(K[i]), s[i] + e[i])) + ca.dot(s[i], eps[i]) for i in range(n))
    lmin = np.array([np.linalg.eigvalsh(K[i])[0] for i in range(n)])
    if loop.trigger == "mixed":                     # eq. r6
        bound = sum((gam[i] - 1) * lmin[i] * ca.dot(s[i], s[i]) + kappa[i] ** 2 / (2 * gam[i]) * ca.exp(-2 * rate[i] * t)
                    for i in range(n))
        rates = [(1 - gam[i]) * lmin[i] for i in range(n)]
        budget = float(np.sum(kappa ** 2 / (4 * gam * rate)))          # eq. r8
    elif loop.trigger == "state":                   # no offset: V̇ ≤ Σ (γ_i/2 − 1) λmin ‖s_i‖²
        bound = sum((gam[i] / 2 - 1) * lmin[i] * ca.dot(s[i], s[i]) for i in range(n))
        rates = [(1 - gam[i] / 2) * lmin[i] for i in range(n)]
        budget = 0.0
    else:                                           # offset only: Young with weight 1/2
        bound = sum(-0.5 * lmin[i] * ca.dot(s[i], s[i]) + kappa[i] ** 2 / 2 * ca.exp(-2 * rate[i] * t)
                    for i in range(n))
        rates = [0.5 * lmin[i] for i in range(n)]
        budget = float(np.sum(kappa ** 2 / (4 * rate)))
    claims = [
        Claim("vdot_identity", "Vdot = -sum s'K(s + e) + sum s'eps", "r6 (derivation)", "identity", Vdot, ident),
        Claim("vdot_bound", "Vdot <= sum (gamma_i - 1) lmin(K_i)|s_i|^2 + sum sigma_i^2/(2 gamma_i) e^(-2 kappa_i t)",
              "r6", "upper", Vdot, bound, needs_trigger=True),
        Claim("integral_bound", "V(t) + sum (1-gamma_i) lmin(K_i) int |s_i|^2 <= V(0) + sum sigma_i^2/(4 gamma_i kappa_i)",
              "r8", "integral", extra={"rate": sum(rates[i] * ca.dot(s[i], s[i]) for i in range(n)),
                                       "budget": budget}),
    ]
    return LyapunovSetup(loop, V, Vdot, claims, {"lambda_min_K": lmin, "omega_integral": budget})
