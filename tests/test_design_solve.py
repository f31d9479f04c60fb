"""Certified gains for the paper's Simulation 2: tightness of μ_min and of the β bounds, Γ choices.

μ_min and each β bound come from whichever certifier (Corollary 2 or the direct criterion) certifies
more; the tightness checks use that certifier's solver, and the certificates sit a relative safety
margin inside the bisection boundary (a certificate just outside it fails)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import elgen
from elgen.design import gamma_lmi
from elgen.design.constant_gain import CHAIN_CERTIFIERS, chain_data, certificate
from elgen.design.solve import ChainSolver

from conftest import PAPER


@pytest.fixture(scope="module")
def sim2():
    spec = elgen.load_spec(PAPER / "sim2_directed.toml")
    return spec, elgen.design(spec, certifiers=CHAIN_CERTIFIERS)     # the chain's own numbers


def _solver(res, certifier: str = "corollary2"):
    """The selected Γ's solver of a certifier (with the validated data balls for certificates)."""
    if certifier == "corollary2":
        s = ChainSolver(chain_data(res.inputs, res.gamma), res.rho3)
        s.balls = res.data_balls
        return s
    return res.solvers[certifier]


def test_simulation2_gains_are_not_certified_and_by_how_much(sim2):
    spec, res = sim2
    assert (res.inputs.mu, res.inputs.beta1, res.inputs.beta2) == (4.0, 0.6, 0.6)
    assert not res.certified
    assert 20 < res.mu_min < 1000
    assert res.inputs.mu / res.mu_min < 0.1                  # μ = 4 misses by more than a factor 10
    failing = [r.label for r in res.rows if not r.holds]
    assert "eq:cond_mu_Vb" in failing and "subsec:IC_bound" in failing
    assert res.at_mu == pytest.approx(1.5 * res.mu_min)      # the spec's μ is not certifiable
    # at 1.5 μ_min the certified β's are below the paper's 0.6 when taken together
    assert 0 < res.beta_equal_max < 0.6 < res.beta1_max
    # μ*_6: the μ that would certify the paper's β1 = β2 = 0.6 (tight as well)
    assert res.mu_min < res.mu6_spec_betas < math.inf
    c6 = min(res.certifiers, key=lambda c: res.certifiers[c]["mu6_spec_betas"])
    s = _solver(res, c6)
    opt = s.mu_min(0.6, 0.6)
    assert opt.value == pytest.approx(res.mu6_spec_betas, rel=1e-3)     # the direct certifier's polish: 0.1 %
    assert s.feasible([opt.value, 0.6, 0.6], opt.choices)
    assert not s.feasible([opt.value * (1 - 1e-6), 0.6, 0.6], opt.choices)


def test_paper_form_of_rho3_with_mmatrix_gamma_needs_mu_in_the_hundreds(sim2):
    spec, _ = sim2
    res = elgen.design(spec, gamma="mmatrix", rho3="paper", certifiers=CHAIN_CERTIFIERS)
    assert res.gamma.method == "mmatrix"
    assert 100 < res.mu_min < 1000
    # there μ*_4 (ρ_3 > 0) binds: μ_min equals it
    assert res.mu_min == pytest.approx(res.mu_min_certificate.quantities["mu4"], rel=1e-9)


def test_mu_min_is_tight(sim2):
    _, res = sim2
    cert = res.mu_min_certificate
    s = _solver(res, cert.certifier)
    assert cert.holds and all(r.holds and r.validated for r in cert.rows)
    assert cert.margin == res.safety_margin == 1e-6
    assert cert.gains[0] == pytest.approx(res.mu_min * (1 + cert.margin), rel=1e-15)
    below = certificate(s, (res.mu_min * (1 - 1e-6), 0.0, 0.0), cert.choices)
    assert not below.holds
    # and it stays certified above (checked on a grid up to 100 μ_min, same free choices)
    for mu in np.geomspace(res.mu_min * (1 + 1e-6), 100 * res.mu_min, 25):
        assert s.feasible([mu, 0.0, 0.0], cert.choices)


@pytest.mark.parametrize("kind,attr", [("beta1", "beta1_max"), ("beta2", "beta2_max"), ("beta_eq", "beta_equal_max")])
def test_beta_bounds_are_tight(sim2, kind, attr):
    _, res = sim2
    cert = res.beta_certificates[kind]
    s = _solver(res, cert.certifier)
    b = getattr(res, attr)
    assert cert.holds and cert.gains[0] == pytest.approx(res.at_mu)
    gains = {"beta1": lambda x: (res.at_mu, x, 0.0), "beta2": lambda x: (res.at_mu, 0.0, x),
             "beta_eq": lambda x: (res.at_mu, x, x)}[kind]
    assert cert.margin == 1e-6
    assert cert.gains == pytest.approx(gains(b * (1 - cert.margin)), rel=1e-15)
    assert not certificate(s, gains(b * (1 + 1e-6)), cert.choices).holds


def test_optimised_choices_beat_the_papers_choice(sim2):
    _, res = sim2
    # the paper's choice (ϑ0 = 𝒳 − 𝒳1, φ0 = 𝒴 − 𝒴1, split ½) certifies nothing here: its a-condition fails
    assert math.isinf(res.mu_min_default_choices)
    s = _solver(res)
    q = s.quantities([10 * res.mu_min, 0.0, 0.0], res.default_choices)
    assert q["a1"] < q["a_bound"]
    assert res.optimized and math.isfinite(res.mu_min)


def test_lmi_gamma_maximises_lambda_min_over_gamma_max(sim2):
    spec, res = sim2
    L22 = spec.network.L22
    lmi = gamma_lmi(L22)
    mm = spec.network.gamma_mmatrix()
    ratio = lambda ch: np.linalg.eigvalsh(ch.Q)[0] / ch.gamma.max()
    assert ratio(lmi) >= ratio(mm) * (1 - 1e-6)
    rng = np.random.default_rng(3)
    for _ in range(200):                        # no random diagonal Γ does better
        g = rng.uniform(0.01, 1.0, spec.n)
        Q = np.diag(g) @ L22 + L22.T @ np.diag(g)
        assert np.linalg.eigvalsh(Q)[0] / g.max() <= ratio(lmi) * (1 + 1e-6)
    by_method = {c["method"]: c["mu_min"] for c in res.gamma_comparison if c["lmi_floor"] in (None, 0.0)}
    assert by_method["lmi"] < by_method["mmatrix"]          # the improvement this Γ brings
    assert res.gamma.method == "lmi" and res.mu_min == pytest.approx(min(c["mu_min"] for c in res.gamma_comparison))


def test_as_printed_chain_breaks_for_simulation2(sim2):
    _, res = sim2
    ap = res.as_printed
    assert not ap["rho_order_holds"] and not ap["rho3_gt_rho2_for_some_mu"]
    assert ap["rho2"] < 0 and math.isnan(ap["Y1"])
    assert ap["omega_bar0_sum"] == pytest.approx(9.0) and ap["omega_bar0_root"] == pytest.approx(3.0)
    assert any("sign of ρ_3 − ρ_2" in f for f in ap["failures"])


def test_p_bound_matches_the_certificate_coefficients(sim2):
    _, res = sim2
    mu = res.mu_min_certificate.gains[0]
    pb = res.p_bound(mu, 0.0, 0.0)
    q = res.mu_min_certificate.quantities
    c = pb.coefficients(0.0)
    for k in ("A1", "A2", "A3", "A4", "A5", "A6"):
        assert getattr(c, k) == pytest.approx(q[k], rel=1e-12)
    t = np.array([0.0, 5.0, 50.0])
    A5 = pb.coefficients(t).A5
    assert np.all(np.diff(A5) < 0)                           # ω̄(t) decays
    assert pb.vdot_bound(0.0, 0.0, 1.0) == 0.0


def test_part3_rate_quantities(sim2):
    """κ_p (x² + y²) <= p at t -> inf on [0, 𝒳] x [0, inf), and V̄_μ <= c_2 (x² + y²): the repaired Part 3."""
    _, res = sim2
    cert = res.beta_certificates["beta_eq"]                  # β's > 0, so A_4 > 0
    q = cert.quantities
    assert q["kappa_p"] > 0 and q["psi"] > 0
    rng = np.random.default_rng(5)
    x = rng.uniform(0, q["X"], 20000)
    y = 10 ** rng.uniform(-3, 3, 20000)
    p_inf = q["A1"] * x**2 + q["A2"] * y**2 - q["A3"] * x * y**2 - q["A4"] * x * y
    assert np.all(p_inf >= q["kappa_p"] * (x**2 + y**2) * (1 - 1e-12))
    g, inp, mu = res.gamma, res.inputs, cert.gains[0]
    kMd = inp.k_M + inp.delta
    vb = 0.5 * g.lambda_max_Q * x**2 + 0.5 * g.gamma_max * kMd * y**2 + g.gamma_max * kMd * x * y / mu
    assert np.all(vb <= q["c2"] * (x**2 + y**2) * (1 + 1e-12))
    assert q["psi"] == pytest.approx(q["kappa_p"] / (2 * mu * q["c2"]))
