"""The gain design's certificates as proofs: validated rows, the direct criterion re-checked by a dense
evaluation of p on 𝒮 minus 𝒯 (independent of elgen.design.direct and elgen.proof.direct), a certificate
just below μ_min failing, the standing (proven | conditional), the network quantities against mpmath."""
from __future__ import annotations

import json
import math

import mpmath as mp
import numpy as np
import pytest

import elgen
from elgen.design.constant_gain import CHAIN_CERTIFIERS, certificate, chain_data
from elgen.design.solve import ChainSolver
from elgen.proof.network import network_balls

from conftest import PAPER


@pytest.fixture(scope="module")
def sim2():
    spec = elgen.load_spec(PAPER / "sim2_directed.toml")
    return spec, elgen.design(spec, certifiers=CHAIN_CERTIFIERS)     # the chain's certificates


def p_dense(q: dict, n: int = 900) -> tuple[float, tuple]:
    """min of p on a dense grid of the closure of 𝒮 minus 𝒯 (two rectangles), from the certificate's
    coefficients; p written out here (repaired eq. p_uv_def), not taken from elgen."""
    best, arg = math.inf, None
    for xa, xb, ya, yb in ((q["x_T"], q["X"], 0.0, q["y_T"]), (0.0, q["X"], q["y_T"], q["Y"])):
        x, y = np.meshgrid(np.linspace(xa, xb, n), np.linspace(ya, yb, n))
        p = (q["A1"] * x**2 + q["A2"] * y**2 - q["A3"] * x * y**2 - q["A4"] * x * y - q["A5"] * x - q["A6"] * y)
        i = np.unravel_index(np.argmin(p), p.shape)
        if p[i] < best:
            best, arg = float(p[i]), (float(x[i]), float(y[i]))
    return best, arg


def _direct_certificates(res):
    certs = [res.mu_min_certificate, *res.beta_certificates.values(), res.spec_certificate]
    return [c for c in certs if c is not None and c.certifier == "direct" and c.holds]


def test_simulation2_direct_criterion_certifies_mu_below_50(sim2):
    _, res = sim2
    assert res.gamma.method == "lmi"
    cert = res.mu_min_certificate
    assert cert.certifier == "direct" and res.mu_min < 50
    assert res.certifiers["corollary2"]["mu_min"] == pytest.approx(59.181, rel=1e-4)   # as before this issue
    assert res.certifiers["direct"]["mu_min"] == res.mu_min
    # every β bound is from the certifier that certifies more, and says which
    for k, key in (("beta1", "beta1_max"), ("beta2", "beta2_max"), ("beta_eq", "beta_equal_max")):
        c = res.beta_certificates[k]
        best = max(res.certifiers.values(), key=lambda v: v[key])
        assert getattr(res, key) == best[key] and c.certifier in res.certifiers and c.holds


def test_every_direct_certificate_survives_a_dense_evaluation_of_p(sim2):
    _, res = sim2
    certs = _direct_certificates(res)
    assert len(certs) >= 4
    for c in certs:
        q = c.quantities
        pmin, _ = p_dense(q)
        assert pmin > 0, (c.gains, pmin)
        # the coefficients are those of eq. p_uv_def for the certificate's gains (written out independently)
        mu, b1, b2 = c.gains
        g, inp = res.gamma, res.inputs
        assert q["A1"] == pytest.approx(g.lambda_min_Q / 2 - b1 * g.norm_L22 / mu, rel=1e-12)
        assert q["A2"] == pytest.approx(mu**2 * g.lambda_min_Q / 2 - (inp.k_M + inp.delta + mu * b2 * g.norm_L22),
                                        rel=1e-12)
        assert q["A6"] == pytest.approx(mu * inp.omega_bar0, rel=1e-12)
        direct_row = [r for r in c.rows if "direct" in r.name]
        assert len(direct_row) == 1 and direct_row[0].validated is True
        assert all(r.validated is True for r in c.rows)


def test_a_certificate_just_below_mu_min_fails(sim2):
    _, res = sim2
    cert = res.mu_min_certificate
    s = res.solvers[cert.certifier]
    below = certificate(s, (res.mu_min * (1 - 1e-6), 0.0, 0.0), cert.choices)
    assert not below.holds
    # and the dense evaluation confirms it: p < 0 somewhere on 𝒮 minus 𝒯 at those gains and choices
    pmin, (x, y) = p_dense(below.quantities, n=1500)
    assert pmin < 0
    # while at μ_min (1 + 1e-6) the proof succeeds
    assert certificate(s, (res.mu_min * (1 + 1e-6), 0.0, 0.0), cert.choices).holds


def test_rounding_cannot_flip_a_row(sim2):
    """At the Corollary's bisection boundary a row holds in floating point by ~1e-13 but is not proven:
    validated arithmetic does not accept it; 1e-9 further inside it is proven."""
    _, res = sim2
    s = ChainSolver(chain_data(res.inputs, res.gamma), res.rho3)
    s.balls = res.data_balls
    opt = s.mu_min(0.0, 0.0)
    c = certificate(s, opt.gains, opt.choices)
    floats = [r.value > r.bound if r.sense == ">" else r.value < r.bound for r in c.rows]
    assert all(floats)                                   # floating point says: certified
    assert not c.holds                                   # the proof does not
    c2 = certificate(s, (opt.value * (1 + 1e-9), 0.0, 0.0), opt.choices)
    assert c2.holds


def test_standing_is_conditional_on_estimates_and_proven_with_proven_bounds(sim2, tmp_path):
    spec, res = sim2
    assert res.standing == "conditional"
    assert set(res.unproven) == {"k_m (estimate)", "k_M (estimate)", "k_C (estimate)", "k_g (estimate)"}
    assert res.mu_min_certificate.standing == "conditional"
    d = res.to_dict()
    assert d["certificate"]["standing"] == "conditional" and len(d["certificate"]["unproven"]) == 4
    assert d["certified"]["at_mu_min"]["certifier"] == "direct"
    assert d["certified"]["at_mu_min"]["safety_margin"] == 1e-6
    proven = elgen.design(spec, prove=True, budget=20, certifiers=CHAIN_CERTIFIERS)
    assert proven.standing == "proven" and proven.unproven == ()
    assert proven.mu_min_certificate.standing == "proven"
    assert all(proven.inputs.sources[k].startswith("proven") for k in ("k_m", "k_M", "k_C", "k_g"))
    # proven bounds are a little wider than the estimates: μ_min moves up by about their gap
    assert res.mu_min < proven.mu_min < res.mu_min * 1.001


def test_loose_proofs_come_with_their_price(sim2, monkeypatch):
    """design --prove whose proof of k_C is further than PRICE_GAP above its attained value reports what the gap
    costs: μ_min with the proven bounds beside μ_min with the attained values, the latter equal to a design given
    those values; tight proofs report no price."""
    import dataclasses
    from elgen.design import api
    spec, _ = sim2
    bounds, sources, proofs = api.proven_bounds(spec, 20)
    assert all(p.gap <= api.PRICE_GAP for p in proofs.values())
    monkeypatch.setattr(api, "proven_bounds", lambda *a, **k: (bounds, sources, proofs))
    tight = elgen.design(spec, prove=True, certifiers=CHAIN_CERTIFIERS)
    assert tight.proof_price is None and not any(n.startswith("the proofs' price") for n in tight.notes)
    loose = dict(proofs, k_C=dataclasses.replace(proofs["k_C"], proven=1.5 * proofs["k_C"].proven))
    monkeypatch.setattr(api, "proven_bounds", lambda *a, **k: ({n: p.proven for n, p in loose.items()}, sources, loose))
    res = elgen.design(spec, prove=True, certifiers=CHAIN_CERTIFIERS)
    price = res.proof_price
    assert set(price["bounds"]) == {"k_C"} and price["bounds"]["k_C"]["proven"] == loose["k_C"].proven
    assert price["mu_min_proven"] == res.mu_min and res.standing == "proven"
    at = elgen.design(spec, bounds={n: p.attained for n, p in proofs.items()}, certifiers=CHAIN_CERTIFIERS)
    assert math.isclose(price["mu_min_attained"], at.mu_min, rel_tol=1e-12)
    assert price["mu_min_attained"] < price["mu_min_proven"]          # a larger k_C needs more damping
    assert math.isclose(price["ratio"], price["mu_min_proven"] / price["mu_min_attained"])
    assert any(n.startswith("the proofs' price: mu_min = ") for n in res.notes)
    assert json.loads(json.dumps(res.to_dict()))["proof_price"] == price


def test_declared_bounds_make_the_standing_conditional(tmp_path):
    text = (PAPER / "sim2_directed.toml").read_text().replace(
        "[network]", "[agent.bounds]\nk_m = 0.27\nk_M = 16.5\nk_C = 4.94\nk_g = 0.0\n\n[network]", 1)
    spec = elgen.load_spec(_write(tmp_path, text))
    res = elgen.design(spec, certifiers=("corollary2",))
    assert res.standing == "conditional" and "k_C (declared)" in res.unproven
    assert res.inputs.k_C == 4.94 and res.mu_min_certificate.holds


def _write(tmp_path, text):
    p = tmp_path / "sim2_declared.toml"
    p.write_text(text.replace('file = "../agents/two_link.toml"', f'file = "{PAPER.parent / "agents" / "two_link.toml"}"'))
    return p


def test_network_balls_contain_the_high_precision_values(sim2):
    spec, res = sim2
    g = res.gamma.choice.gamma
    L = spec.network.L22
    b = network_balls(L, g)
    mp.mp.dps = 50
    Lm = mp.matrix([[mp.mpf(float(v)) for v in r] for r in L])
    G = mp.diag([mp.mpf(float(v)) for v in g])
    Q = G * Lm + Lm.T * G
    ev = sorted(mp.eigsy(Q)[0])
    sv = sorted(mp.eigsy(Lm.T * Lm)[0])
    Gh = mp.diag([mp.sqrt(mp.mpf(float(v))) for v in g])
    S = Gh * mp.inverse(Q) * Gh
    sS = sorted(mp.eigsy((S + S.T) / 2)[0])
    for key, true in (("lambda_min_Q", ev[0]), ("lambda_max_Q", ev[-1]), ("norm_L22", mp.sqrt(sv[-1])),
                      ("norm_S", sS[-1])):
        ball = b[key]
        assert mp.mpf(ball.mid()) - mp.mpf(ball.rad()) <= true <= mp.mpf(ball.mid()) + mp.mpf(ball.rad()), key
        assert float(ball.rad()) < 1e-9 * float(true)


def test_design_json_and_text_state_the_standing_and_certifier(sim2, capsys):
    from elgen.cli.design import _print_constant_gain
    from elgen.files import jsonable
    spec, res = sim2
    d = json.loads(json.dumps(jsonable(res.to_dict())))          # what --json prints
    c = d["certificate"]
    assert c["standing"] == "conditional" and c["mu_min_certifier"] == "direct"
    assert set(c["by_certifier"]) == {"corollary2", "direct"}
    assert d["certified"]["at_mu_min"]["standing"] == "conditional"
    assert d["certified"]["at_mu_min"]["choices"]["split"] is None       # the direct certifier has no split
    assert all(r["validated"] is not None for r in d["inequalities"])
    _print_constant_gain(spec, res)                              # the text report
    out = capsys.readouterr().out
    assert "certifier: direct criterion" in out and "standing: conditional" in out
    assert "safety margin" in out and "Corollary 2: 59.18" in out
