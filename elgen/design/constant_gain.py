"""Gain design for the constant-gain controller (Theorem theorem:directed_main_MI): Γ choice, the
smallest certified μ, the largest certified β1, β2, and the verdict on the spec's gains.

Two certifiers of Part 2 of the proof are searched: Corollary 2 (cor:bounded_pd_function_2, the
appendix's sufficient conditions) and the direct criterion p > 0 on 𝒮 minus 𝒯 (elgen.design.direct);
μ_min and each β bound come from whichever certifies more, and every certificate names its certifier.
The reported certificates are re-evaluated with validated arithmetic (elgen.design.validated_chain) at gains a
small relative safety margin inside the search's boundary, so that "holds" means proven given the
inputs; the inputs that are estimates or declared make a certificate conditional.
"""
from __future__ import annotations

import math

import numpy as np

from ..spec import Spec
from .chain import DATA, QUANTITIES, ROWS
from .direct_solve import CHAIN_ROWS, DirectSolver
from .gamma import LMI_MAX_N, GammaData, gamma_candidates
from .inputs import DesignInputs, gather_inputs, input_balls, trigger_omega_scale
from .lmi import MAX_N as LMI_CERT_MAX_N
from .lmi import initial_inertia_balls, lmi_data
from .printed import printed_chain
from .result import Certificate, ConstantGainDesign, InequalityRow
from .solve import ChainSolver, Search

AT_MU_FACTOR = 1.5       # β bounds at the spec's μ when certifiable, else at 1.5 μ_min
MAX_DENSE_N = 3000       # Γ, Q⁻¹ and ‖Γ^½Q⁻¹Γ^½‖ are computed with dense n x n matrices
CERTIFIERS = ("corollary2", "direct", "lmi")
CHAIN_CERTIFIERS = ("corollary2", "direct")       # the repaired appendix chain's own arguments
COMPARE_TOL = 1e-3       # the LMI certificate's μ_min for each Γ candidate: to this, the selected one's to 1e-7
SAFETY_MARGIN = 1e-6     # certificate points lie this far (relative) inside the bisection boundary
MARGIN_STEPS = (1e-6, 1e-5, 1e-4, 1e-3)   # ... or the first of these at which the proof succeeds
BOUND_NAMES = ("k_m", "k_M", "k_C", "k_g")
DIRECT_ROW = ("p > 0 on S minus T (direct criterion)", "eq:p_uv_def")


def chain_data(inputs: DesignInputs, g: GammaData) -> dict:
    d = {"k_m": inputs.k_m, "k_M": inputs.k_M, "k_C": inputs.k_C, "k_a": inputs.k_a, "k_b": inputs.k_b,
         "omega_bar0": inputs.omega_bar0, "delta": inputs.delta, "lambda_min_Q": g.lambda_min_Q,
         "lambda_max_Q": g.lambda_max_Q, "gamma_min": g.gamma_min, "gamma_max": g.gamma_max,
         "norm_L22": g.norm_L22, "norm_S": g.norm_S}
    assert set(d) == set(DATA)
    return d


def chain_data_balls(spec: Spec, inputs: DesignInputs, g: GammaData) -> dict:
    """The chain's data as balls containing the true values (elgen.proof.network, design.inputs.input_balls)."""
    from ..proof.network import network_balls
    d = input_balls(spec, inputs)
    d.update(network_balls(spec.network.L22, g.choice.gamma))
    assert set(d) >= set(DATA)
    return d


def make_solver(certifier: str, data: dict, rho3: str, balls: dict | None = None, *, lmi=None, weights="free"):
    """A certifier's solver: the chain's (corollary2, direct) on the data dict, the LMI certificate's on
    ``lmi`` (an elgen.design.lmi.LMIData)."""
    if certifier == "lmi":
        from .lmi import LMISolver
        solver = LMISolver(lmi, weights)
    else:
        solver = (DirectSolver if certifier == "direct" else ChainSolver)(data, rho3)
    solver.balls = balls
    return solver


def chain_certificate_data(solver: ChainSolver, gains, choices) -> dict:
    """The chain's certificate as data: its inputs, gains and free choices (tests/certificate_checker.py)."""
    d = {k: float(v) for k, v in solver.data_dict.items()}
    return dict(d, kind=solver.certifier, rho3=solver.rho3, mu=gains[0], beta1=gains[1], beta2=gains[2],
                split=choices[0], theta_x=choices[1], theta_y=choices[2])


def unproven_inputs(inputs: DesignInputs) -> tuple:
    """The bounds the certificate rests on that are not proven: 'k_m (estimate)', 'k_C (declared)', ..."""
    out = []
    for k in BOUND_NAMES:
        src = inputs.sources.get(k, "")
        if not src.startswith("proven"):
            kind = "estimate" if src.startswith("estimate") else ("declared" if src.startswith("declared") else src)
            out.append(f"{k} ({kind})")
    return tuple(out)


def certificate(solver: ChainSolver, gains, choices, *, margin: float = 0.0, unproven: tuple = ()) -> Certificate:
    """The chain at the gains and choices, every row decided by validated arithmetic."""
    from .validated_chain import validated_direct, validated_rows
    gains = tuple(float(x) for x in gains)
    choices = tuple(float(x) for x in choices)
    if solver.certifier == "lmi":
        return solver.certificate(gains, choices, margin=margin, unproven=unproven)
    q = solver.quantities(gains, choices)
    balls = getattr(solver, "balls", None) or solver.data_dict
    checked = validated_rows(solver.rho3, balls, gains, choices)
    direct = solver.certifier == "direct" if hasattr(solver, "certifier") else False
    keep = CHAIN_ROWS if direct else range(len(ROWS))
    rows = []
    for i, (r, v, b) in enumerate(solver.chain.rows(solver.data, gains, choices)):
        if i in keep:
            rows.append(InequalityRow(r.name, r.label, float(v), float(b), r.sense, validated=checked[i].proven))
    detail = ""
    if direct:
        from .direct import min_p
        pmin, (x, y) = min_p(q)
        pf = validated_direct(solver.rho3, balls, gains, choices) if all(rw.holds for rw in rows) else None
        ok = bool(pf and pf.proven)
        detail = (f"direct criterion: {'proven' if ok else 'not proven'}"
                  + (f" ({pf.rectangles} rectangles, least lower bound {pf.lower:.3g}; {pf.reason})" if pf else
                     " (an earlier row fails)") + f"; floating-point min p = {pmin:.6g} at (x, y) = ({x:.4g}, {y:.4g})")
        rows.insert(len(rows) - 1, InequalityRow(DIRECT_ROW[0], DIRECT_ROW[1], pmin, 0.0, ">", detail, validated=ok))
    return Certificate(gains=gains, choices=choices, quantities=q, rows=rows,
                       certifier="direct" if direct else "corollary2", margin=margin, unproven=unproven,
                       proof_detail=detail, data=chain_certificate_data(solver, gains, choices))


def _shift(gains, kind: str, m: float) -> tuple:
    mu, b1, b2 = gains
    if kind == "mu":
        return (mu * (1 + m), b1, b2)
    return (mu, b1 * (1 - m), b2 * (1 - m))


def margin_certificate(solver: ChainSolver, s: Search, kind: str, unproven: tuple) -> Certificate | None:
    """The certificate a safety margin inside the boundary the search found (μ up, β down): the first
    of MARGIN_STEPS at which every row is proven."""
    if not s.found:
        return None
    cert = None
    for m in MARGIN_STEPS:
        cert = certificate(solver, _shift(s.gains, kind, m), s.choices, margin=m, unproven=unproven)
        if cert.holds:
            return cert
    return cert


def gains_verdict(solvers: dict, gains, *, default_choices, optimize: bool, unproven: tuple) -> tuple:
    """The verdict on gains (μ, β1, β2) with these solvers (one per certifier, at the selected Γ and data):
    each certifier's best free choices and its validated certificate there. Returns (the certificate that
    holds, the first in the solvers' order, else Corollary 2's; every certifier's certificate)."""
    gains = tuple(float(x) for x in gains)
    certs = {}
    for c, solver in solvers.items():
        start = None if c == "lmi" else default_choices
        ch, _ = solver.best_choices(list(gains), choices=start, optimize=optimize)
        certs[c] = certificate(solver, gains, ch, unproven=unproven)
    holding = [c for c in certs if certs[c].holds]
    names = list(certs)
    return certs[holding[0] if holding else ("corollary2" if "corollary2" in names else names[0])], certs


def model_rows(inputs: DesignInputs, g: GammaData, balls: dict | None = None) -> list[InequalityRow]:
    lam_ok = None if balls is None else bool(balls["lambda_min_Q"] > 0)
    kg_ok = None if balls is None else bool(balls["k_g"] <= 0)
    return [
        InequalityRow("Gamma > 0 diagonal, Q = Gamma L22 + L22' Gamma > 0", "lem:lem5", g.lambda_min_Q, 0.0, ">",
                      f"Gamma from {g.method}", validated=lam_ok),
        InequalityRow("g(q) = 0 (model-independent controller)", "assm:no_gravity", inputs.k_g, 0.0, "<=",
                      "k_g from P5; use the adaptive controller when gravity is present", validated=kg_ok),
    ]


def design_constant_gain(spec: Spec, *, gamma: str | None = None, optimize: bool | None = None,
                         rho3: str | None = None, bounds: dict | None = None, bound_sources: dict | None = None,
                         certifiers=None) -> ConstantGainDesign:
    """``bounds``: k_m, k_M, k_C, k_g overriding the estimates; ``bound_sources``: what each given bound
    is (e.g. 'proven (...)'), for the certificates' standing; ``certifiers``: which to search."""
    opt = spec.design_options
    if spec.n > MAX_DENSE_N:
        raise spec.sources.error("network", f"the constant-gain design uses dense n x n matrices: at most "
                                 f"{MAX_DENSE_N} followers (this network has {spec.n})")
    inputs = gather_inputs(spec, bounds)
    if bound_sources:
        inputs.sources.update({k: v for k, v in bound_sources.items() if k in inputs.sources})
    unproven = unproven_inputs(inputs)
    method = gamma or opt.gamma
    rho3 = rho3 or opt.rho3
    optimize = opt.optimize if optimize is None else optimize
    default_choices = (opt.split, opt.theta_x, opt.theta_y)
    notes = list(inputs.notes)
    certifiers = tuple(certifiers or opt.certifiers)
    if "lmi" in certifiers and spec.n > LMI_CERT_MAX_N:
        certifiers = tuple(c for c in certifiers if c != "lmi")
        notes.append(f"the LMI certificate runs for at most {LMI_CERT_MAX_N} followers (this network has {spec.n}): "
                     "the chain's certifiers only")
    initial_set = opt.initial_set

    cands = gamma_candidates(spec.network, "auto")
    if method == "lmi" and not any(c.method == "lmi" for c in cands):
        raise spec.sources.error("design.gamma", f"the LMI for Gamma is solved for at most {LMI_MAX_N} followers "
                                 f"(this network has {spec.n}); use gamma = 'mmatrix'")
    # every Γ candidate: μ_min by each certifier
    results = []
    for g in cands:
        d = chain_data(inputs, g)
        lmi = lmi_data(spec, inputs, g, initial_set) if "lmi" in certifiers else None
        solvers = {c: make_solver(c, d, rho3, lmi=lmi, weights=opt.lmi_weights) for c in certifiers}
        found = {c: solvers[c].mu_min(0.0, 0.0, choices=None if c == "lmi" else default_choices, optimize=optimize,
                                      **({"tol": COMPARE_TOL} if c == "lmi" else {}))
                 for c in certifiers}
        results.append([g, solvers, found])
    pool = [r for r in results if method == "auto" or r[0].method == method]
    best = min(pool, key=lambda r: min(s.value for s in r[2].values()))
    comparison = [{"method": g.method, "lmi_floor": g.floor, "lambda_min_Q": g.lambda_min_Q,
                   "gamma_min": g.gamma_min, "norm_S": g.norm_S, "mu_min": min(s.value for s in f.values()),
                   "mu_min_by_certifier": {c: s.value for c, s in f.items()}} for g, _, f in results]
    g, solvers, found = best
    if "lmi" in found and found["lmi"].found:          # the comparison's value to COMPARE_TOL: now to the end
        found["lmi"] = solvers["lmi"].mu_min(0.0, 0.0, choices=found["lmi"].choices, optimize=optimize)
    balls = chain_data_balls(spec, inputs, g)
    for s in solvers.values():
        s.balls = balls
    if "lmi" in solvers and initial_set == "state":
        solvers["lmi"].M0_balls = initial_inertia_balls(spec)
    mm = [c["mu_min"] for c in comparison if c["method"] == "mmatrix"]
    lm = [c["mu_min"] for c in comparison if c["method"] == "lmi"]
    if mm and lm and math.isfinite(min(lm)) and math.isfinite(mm[0]):
        notes.append(f"LMI Gamma certifies mu_min = {min(lm):.6g} vs {mm[0]:.6g} with the M-matrix Gamma "
                     f"(ratio {mm[0] / min(lm):.3g})")

    c_mu = min(certifiers, key=lambda c: found[c].value)
    s_mu = found[c_mu]
    mu_cert = margin_certificate(solvers[c_mu], s_mu, "mu", unproven)
    cor = solvers.get("corollary2") or make_solver("corollary2", chain_data(inputs, g), rho3)
    default_mu = cor.mu_min_fixed(0.0, 0.0, default_choices).value          # the paper's own free choices

    mu_spec, b1_spec, b2_spec = inputs.mu, inputs.beta1, inputs.beta2
    if b1_spec or b2_spec:                                                      # μ*_6 at the spec's β's
        mu6 = {c: solvers[c].mu_min(b1_spec, b2_spec, choices=found[c].choices if found[c].found
                                    else (None if c == "lmi" else default_choices), optimize=optimize)
               for c in certifiers}
    else:
        mu6 = dict(found)
    # the verdict on the spec's gains: each certifier's best free choices, the one that certifies
    spec_cert, spec_certs = gains_verdict(solvers, (mu_spec, b1_spec, b2_spec), default_choices=default_choices,
                                          optimize=optimize, unproven=unproven)

    betas = {k: Search(0.0, None, None, False, "none") for k in ("beta1", "beta2", "beta_eq")}
    beta_by = {c: dict(betas) for c in certifiers}
    beta_cert = {k: None for k in betas}
    if s_mu.found:
        certifiable_at_spec = False
        for c in certifiers:
            if found[c].found:
                _, m0 = solvers[c].best_choices([mu_spec, 0.0, 0.0], choices=found[c].choices, optimize=optimize)
                certifiable_at_spec |= m0 > 0
        at_mu = mu_spec if certifiable_at_spec else AT_MU_FACTOR * s_mu.value
        for c in certifiers:
            if not found[c].found:
                continue
            start = spec_certs[c].choices if spec_certs[c].holds else found[c].choices
            for k in betas:
                beta_by[c][k] = solvers[c].beta_max(at_mu, k, choices=start, optimize=optimize)
        for k in betas:
            c_b = max(certifiers, key=lambda c: beta_by[c][k].value)
            betas[k] = beta_by[c_b][k]
            beta_cert[k] = margin_certificate(solvers[c_b], betas[k], "beta", unproven)
    else:
        at_mu = math.nan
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
        ranges = [spec.group_model(g).range_q for g in spec.groups]     # every group's operating range
        rq = np.array([[max(r[c, 0] for r in ranges), min(r[c, 1] for r in ranges)] for c in range(spec.dof)])
        q0 = spec.initial.leader if spec.initial is not None else rq.mean(axis=1)
        if np.any(q0 - X < rq[:, 0]) or np.any(q0 + X > rq[:, 1]):
            notes.append(f"the certified set ||q_i - q_0|| <= X = {X:.4g} leaves the operating range [agent.range] q "
                         "where k_m, k_M, k_C were found: they must hold there too (true when M and C depend on q "
                         "only through periodic terms, as for the two-link arm)")
    by_certifier = {c: {"mu_min": float(found[c].value), "mu6_spec_betas": float(mu6[c].value),
                        "beta1_max": float(beta_by[c]["beta1"].value), "beta2_max": float(beta_by[c]["beta2"].value),
                        "beta_equal_max": float(beta_by[c]["beta_eq"].value),
                        "spec_gains_certified": spec_certs[c].holds} for c in certifiers}
    return ConstantGainDesign(
        spec=spec.name, inputs=inputs, gamma=g, gamma_method=method, gamma_comparison=comparison, rho3=rho3,
        optimized=optimize, mu_min=float(s_mu.value), mu_min_certificate=mu_cert,
        mu6_spec_betas=float(min(s.value for s in mu6.values())),
        mu_min_default_choices=float(default_mu), default_choices=default_choices, at_mu=float(at_mu),
        beta1_max=float(betas["beta1"].value), beta2_max=float(betas["beta2"].value),
        beta_equal_max=float(betas["beta_eq"].value), beta_certificates=beta_cert,
        spec_certificate=spec_cert, model_rows=model_rows(inputs, g, balls), as_printed=printed,
        omega_scale=np.asarray(scale, float), omega_rate=np.asarray(rate, float), notes=notes,
        certifiers=by_certifier, unproven=unproven, safety_margin=SAFETY_MARGIN, data_balls=balls,
        solvers=solvers, judge=gains_verdict)


QUANTITY_LABELS = {k: (sym, what) for k, sym, what in QUANTITIES}
