"""Gain design for the constant-gain controller (Theorem theorem:directed_main_MI): Γ choice, the
smallest certified μ, the largest certified β1, β2, and the verdict on the spec's gains."""
from __future__ import annotations

import math

import numpy as np

from ..spec import Spec
from .chain import DATA, QUANTITIES
from .gamma import LMI_MAX_N, GammaData, gamma_candidates
from .inputs import DesignInputs, gather_inputs, trigger_omega_scale
from .printed import printed_chain
from .result import Certificate, ConstantGainDesign, InequalityRow
from .solve import ChainSolver, Search

AT_MU_FACTOR = 1.5       # β bounds at the spec's μ when certifiable, else at 1.5 μ_min
MAX_DENSE_N = 3000       # Γ, Q⁻¹ and ‖Γ^½Q⁻¹Γ^½‖ are computed with dense n x n matrices


def chain_data(inputs: DesignInputs, g: GammaData) -> dict:
    d = {"k_m": inputs.k_m, "k_M": inputs.k_M, "k_C": inputs.k_C, "k_a": inputs.k_a, "k_b": inputs.k_b,
         "omega_bar0": inputs.omega_bar0, "delta": inputs.delta, "lambda_min_Q": g.lambda_min_Q,
         "lambda_max_Q": g.lambda_max_Q, "gamma_min": g.gamma_min, "gamma_max": g.gamma_max,
         "norm_L22": g.norm_L22, "norm_S": g.norm_S}
    assert set(d) == set(DATA)
    return d


def certificate(solver: ChainSolver, gains, choices) -> Certificate:
    gains = tuple(float(x) for x in gains)
    choices = tuple(float(x) for x in choices)
    q = solver.quantities(gains, choices)
    rows = [InequalityRow(r.name, r.label, float(v), float(b), r.sense) for r, v, b in
            solver.chain.rows(solver.data, gains, choices)]
    return Certificate(gains=gains, choices=choices, quantities=q, rows=rows)


def model_rows(inputs: DesignInputs, g: GammaData) -> list[InequalityRow]:
    return [
        InequalityRow("Gamma > 0 diagonal, Q = Gamma L22 + L22' Gamma > 0", "lem:lem5", g.lambda_min_Q, 0.0, ">",
                      f"Gamma from {g.method}"),
        InequalityRow("g(q) = 0 (model-independent controller)", "assm:no_gravity", inputs.k_g, 0.0, "<=",
                      "k_g from P5; use the adaptive controller when gravity is present"),
    ]


def _search_to_cert(solver: ChainSolver, s: Search) -> Certificate | None:
    return certificate(solver, s.gains, s.choices) if s.found else None


def design_constant_gain(spec: Spec, *, gamma: str | None = None, optimize: bool | None = None,
                         rho3: str | None = None, bounds: dict | None = None) -> ConstantGainDesign:
    opt = spec.design_options
    if spec.n > MAX_DENSE_N:
        raise spec.sources.error("network", f"the constant-gain design uses dense n x n matrices: at most "
                                 f"{MAX_DENSE_N} followers (this network has {spec.n})")
    inputs = gather_inputs(spec, bounds)
    method = gamma or opt.gamma
    rho3 = rho3 or opt.rho3
    optimize = opt.optimize if optimize is None else optimize
    default_choices = (opt.split, opt.theta_x, opt.theta_y)
    notes = list(inputs.notes)

    cands = gamma_candidates(spec.network, "auto")
    if method == "lmi" and not any(c.method == "lmi" for c in cands):
        raise spec.sources.error("design.gamma", f"the LMI for Gamma is solved for at most {LMI_MAX_N} followers "
                                 f"(this network has {spec.n}); use gamma = 'mmatrix'")
    results = []
    for g in cands:
        solver = ChainSolver(chain_data(inputs, g), rho3)
        s = solver.mu_min(0.0, 0.0, choices=default_choices, optimize=optimize)
        results.append((g, solver, s))
    comparison = [{"method": g.method, "lmi_floor": g.floor, "lambda_min_Q": g.lambda_min_Q,
                   "gamma_min": g.gamma_min, "norm_S": g.norm_S, "mu_min": s.value} for g, _, s in results]
    pool = [r for r in results if method == "auto" or r[0].method == method]
    g, solver, s_mu = min(pool, key=lambda r: r[2].value)
    mm = [r[2].value for r in results if r[0].method == "mmatrix"]
    lm = [r[2].value for r in results if r[0].method == "lmi"]
    if mm and lm and math.isfinite(min(lm)) and math.isfinite(mm[0]):
        notes.append(f"LMI Gamma certifies mu_min = {min(lm):.6g} vs {mm[0]:.6g} with the M-matrix Gamma "
                     f"(ratio {mm[0] / min(lm):.3g})")

    mu_cert = _search_to_cert(solver, s_mu)
    default_mu = solver.mu_min_fixed(0.0, 0.0, default_choices).value

    mu_spec, b1_spec, b2_spec = inputs.mu, inputs.beta1, inputs.beta2
    s_mu6 = solver.mu_min(b1_spec, b2_spec, choices=s_mu.choices if s_mu.found else default_choices,
                          optimize=optimize) if (b1_spec or b2_spec) else s_mu      # μ*_6 at the spec's β's
    ch_spec, _ = solver.best_choices([mu_spec, b1_spec, b2_spec], choices=default_choices, optimize=optimize)
    spec_cert = certificate(solver, (mu_spec, b1_spec, b2_spec), ch_spec)

    if s_mu.found:
        ch0, m0 = solver.best_choices([mu_spec, 0.0, 0.0], choices=s_mu.choices, optimize=optimize)
        at_mu = mu_spec if m0 > 0 else AT_MU_FACTOR * s_mu.value
        start = ch_spec if spec_cert.holds else (ch0 if m0 > 0 else s_mu.choices)
        betas = {k: solver.beta_max(at_mu, k, choices=start, optimize=optimize)
                 for k in ("beta1", "beta2", "beta_eq")}
    else:
        at_mu = math.nan
        betas = {k: Search(0.0, None, None, False, "none") for k in ("beta1", "beta2", "beta_eq")}
        notes.append("no mu is certified with these data and free choices")

    d = chain_data(inputs, g)
    tr = spec.trigger
    scale = trigger_omega_scale(spec)
    rate = tr.omega_rate if tr.omega_rate is not None else np.ones(spec.n)
    printed = printed_chain(d, mu=mu_spec, beta1=b1_spec, beta2=b2_spec, norm_Gamma_L22=g.norm_Gamma_L22,
                            omega_scale_sum=float(np.sum(scale)))
    if inputs.k_g > 0:
        notes.append(f"k_g = {inputs.k_g:.6g} > 0: Theorem theorem:directed_main_MI assumes g = 0 "
                     "(assm:no_gravity); the numbers below are those the chain would give with g = 0")
    if mu_cert is not None:
        X = mu_cert.quantities["X"]
        rq = spec.agent.range_q
        q0 = spec.initial.leader if spec.initial is not None else rq.mean(axis=1)
        if np.any(q0 - X < rq[:, 0]) or np.any(q0 + X > rq[:, 1]):
            notes.append(f"the certified set ||q_i - q_0|| <= X = {X:.4g} leaves the operating range [agent.range] q "
                         "where k_m, k_M, k_C were found: they must hold there too (true when M and C depend on q "
                         "only through periodic terms, as for the two-link arm)")
    return ConstantGainDesign(
        spec=spec.name, inputs=inputs, gamma=g, gamma_method=method, gamma_comparison=comparison, rho3=rho3,
        optimized=optimize, mu_min=float(s_mu.value), mu_min_certificate=mu_cert, mu6_spec_betas=float(s_mu6.value),
        mu_min_default_choices=float(default_mu), default_choices=default_choices, at_mu=float(at_mu),
        beta1_max=float(betas["beta1"].value), beta2_max=float(betas["beta2"].value),
        beta_equal_max=float(betas["beta_eq"].value),
        beta_certificates={k: _search_to_cert(solver, v) for k, v in betas.items()},
        spec_certificate=spec_cert, model_rows=model_rows(inputs, g), as_printed=printed,
        omega_scale=np.asarray(scale, float), omega_rate=np.asarray(rate, float), notes=notes)


QUANTITY_LABELS = {k: (sym, what) for k, sym, what in QUANTITIES}
