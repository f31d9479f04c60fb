"""The LMI certificate of the constant-gain controller (elgen.design.lmi): the generalised V and its derivative
against the closed loop, the V̇ bound attacked by an optimiser (and broken when a term is removed), the Schur
bounds against exact eigenvalues, every certificate re-checked from its data by an independent exact checker."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import minimize

import elgen
from elgen.design import lmi as lmi_mod
from elgen.design.constant_gain import CHAIN_CERTIFIERS

import certificate_checker as checker
from conftest import PAPER, SPECS, write_spec


@pytest.fixture(scope="module")
def sim2():
    spec = elgen.load_spec(PAPER / "sim2_directed.toml")
    return spec, elgen.design(spec)


def _data(cert) -> dict:
    return json.loads(json.dumps(cert.data))          # as `elgen design --json` gives it


# -- the generalised Lyapunov function ------------------------------------------------------------------
class _Arm:
    """The spec's agent model as NumPy functions over all followers at once (SymPy lambdified, no CasADi)."""

    def __init__(self, spec):
        from elgen.sim.reference import NumpyModel
        self.m = NumpyModel.from_agent(spec.agent)
        self.par = np.asarray(spec.agent.param_table, float)
        self.q0, self.L = np.asarray(spec.initial.leader, float), np.asarray(spec.network.L22, float)

    def M(self, u):
        return self.m.M(self.q0 + u, self.par)

    def C(self, u, v):
        return self.m.C(self.q0 + u, v, self.par)


def _closed_loop(arm, u, v, e, mu):
    """v̇ of eq. euler_lagrange_general_system_error: M v̇ = −C v − L22(u + μv) − e, per follower."""
    rhs = -np.einsum("nij,nj->ni", arm.C(u, v), v) - arm.L @ (u + mu * v) - e
    return np.linalg.solve(arm.M(u), rhs[:, :, None])[:, :, 0]


def _V(arm, gamma, Q, u, v, mu, theta, c):
    Mv = np.einsum("nij,nj->ni", arm.M(u), v)
    return (0.5 * c * np.einsum("ip,ij,jp->", u, Q, u) + 0.5 * np.sum(gamma * np.sum(v * Mv, axis=1))
            + theta / mu * np.sum(gamma * np.sum(u * Mv, axis=1)))


def _mu_vdot_formula(arm, gamma, Q, u, v, e, mu, theta, c):
    """μV̇ = −½μ²vᵀQv − ½θuᵀQu + θvᵀXv + θuᵀΓ_pCᵀv + μuᵀ((c−θ)ΓL22 + (c−1)L22ᵀΓ)v − (θu + μv)ᵀΓ_p e."""
    L = arm.L
    G = np.diag(gamma)
    qf = lambda A, a, b: np.einsum("ip,ij,jp->", a, A, b)
    XvV = np.sum(gamma * np.einsum("ni,nij,nj->n", v, arm.M(u), v))
    uCv = np.sum(gamma * np.einsum("ni,nji,nj->n", u, arm.C(u, v), v))
    return (-0.5 * mu**2 * qf(Q, v, v) - 0.5 * theta * qf(Q, u, u) + theta * XvV + theta * uCv
            + mu * qf((c - theta) * G @ L + (c - 1) * L.T @ G, u, v) - np.sum(gamma[:, None] * (theta * u + mu * v) * e))


def test_generalised_vdot_equals_the_derivative_along_the_closed_loop(sim2):
    spec, res = sim2
    arm = _Arm(spec)
    gamma = res.gamma.choice.gamma
    Q = res.gamma.choice.Q
    rng = np.random.default_rng(3)
    for _ in range(20):
        u, v, e = (rng.normal(scale=s, size=(spec.n, spec.dof)) for s in (0.7, 1.5, 2.0))
        mu, theta, c = rng.uniform(3, 30), rng.uniform(0.05, 1), rng.uniform(0.2, 1.2)
        vd = _closed_loop(arm, u, v, e, mu)
        h = 1e-6              # central difference of V along (u̇, v̇) = (v, v̇): the model's M(q) itself
        dV = (_V(arm, gamma, Q, u + h * v, v + h * vd, mu, theta, c)
              - _V(arm, gamma, Q, u - h * v, v - h * vd, mu, theta, c)) / (2 * h)
        assert mu * dV == pytest.approx(_mu_vdot_formula(arm, gamma, Q, u, v, e, mu, theta, c), rel=1e-6, abs=1e-6)


def _worst_excess(spec, d: dict, starts: int = 10, seed: int = 0) -> float:
    """max of μV̇ + a‖u‖² + b‖v‖² − Σν_iω_i(0) over ‖u_i‖ <= r, any v, e_i at the worst point of the trigger set
    (against θu_i + μv_i, eq. agent_trigger_direct with equality), by L-BFGS-B from random starts: the LMI
    certificate claims it is <= 0. The model is the spec's own (not the bounds k_M, k_C)."""
    n, p = spec.n, spec.dof
    arm = _Arm(spec)
    gamma, L = np.array(d["gamma"]), np.array(d["L22"])
    G = np.diag(gamma)
    Q = G @ L + L.T @ G
    mu, b1, b2, theta, c = (d[k] for k in ("mu", "beta1", "beta2", "theta", "c_u"))
    nu, a, b = np.array(d["nu"]), d["a"], d["b_scaled"] * mu**2
    om = np.array(d["omega0"])
    lv = lmi_mod.level_quantities(lmi_mod.LMIData(L22=L, gamma=gamma, k_m=d["k_m"], k_M=d["k_M"], k_C=d["k_C"],
                                                  delta=d["delta"], omega0=om, omega_rate=np.ones(n),
                                                  initial=lmi_mod.InitialSet("ball", k_a=1.0, k_b=1.0)),
                                  mu, theta, c, d["phi"], d["level"])
    r = math.sqrt(2 * d["Vhat"] * lv["Rinv_diag_max"])
    Y = math.sqrt(d["Vhat"] / lv["rho_v"])
    H = (c - theta) * G @ L + (c - 1) * L.T @ G
    par = arm.par

    def excess(Z):
        """(B,) for B points Z (B, 2np): every follower of every point evaluated in one NumPy call."""
        B = Z.shape[0]
        u = Z[:, :n * p].reshape(B, n, p)
        nrm = np.linalg.norm(u, axis=2)
        u = u * np.minimum(1.0, r / np.maximum(nrm, 1e-300))[:, :, None]              # ‖u_i‖ <= r
        v = Z[:, n * p:].reshape(B, n, p)
        q = (arm.q0 + u).reshape(B * n, p)
        Mm = arm.m.M(q, np.tile(par, (B, 1))).reshape(B, n, p, p)
        Cm = arm.m.C(q, v.reshape(B * n, p), np.tile(par, (B, 1))).reshape(B, n, p, p)
        w = theta * u + mu * v
        Lu, Lv = np.einsum("ij,bjp->bip", L, u), np.einsum("ij,bjp->bip", L, v)
        ri = np.sqrt(b1**2 / mu**2 * np.sum(Lu**2, axis=2) + b2**2 * np.sum(Lv**2, axis=2) + om)
        e = ri[:, :, None] * w / np.maximum(np.linalg.norm(w, axis=2), 1e-300)[:, :, None]
        qf = lambda A, x, y: np.einsum("bip,ij,bjp->b", x, A, y)
        val = (-0.5 * mu**2 * qf(Q, v, v) - 0.5 * theta * qf(Q, u, u)
               + theta * np.einsum("i,bip,bipq,biq->b", gamma, v, Mm, v)
               + theta * np.einsum("i,bip,biqp,biq->b", gamma, u, Cm, v)        # uᵀΓCᵀv
               + mu * qf(H, u, v) - np.einsum("i,bip,bip->b", gamma, w, e))
        return val + a * np.sum(u**2, axis=(1, 2)) + b * np.sum(v**2, axis=(1, 2)) - float(nu @ om)

    dim = 2 * n * p
    scale = np.concatenate([np.full(n * p, r), np.full(n * p, Y)])

    def neg_and_grad(z):                 # central differences, all 2·dim perturbations in one batch
        h = 1e-6 * scale
        Z = np.vstack([z, z + np.diag(h), z - np.diag(h)])
        f = excess(Z)
        return -f[0], -(f[1:dim + 1] - f[dim + 1:]) / (2 * h)

    rng = np.random.default_rng(seed)
    best = -math.inf
    bnd = [(-r, r)] * (n * p) + [(-Y, Y)] * (n * p)
    for _ in range(starts):
        su, sv = r * rng.uniform(0.2, 1.0), Y * 10 ** rng.uniform(-4, 0)
        z0 = np.concatenate([rng.normal(scale=su / math.sqrt(p), size=n * p), rng.normal(scale=sv, size=n * p)])
        z0 = np.clip(z0, -scale, scale)
        out = minimize(neg_and_grad, z0, method="L-BFGS-B", jac=True, bounds=bnd, options={"maxiter": 200})
        best = max(best, -float(out.fun), float(excess(z0[None])[0]))
    return best


def test_the_vdot_bound_survives_an_optimiser(sim2):
    spec, res = sim2
    cert = res.mu_min_certificate
    assert cert.certifier == "lmi" and cert.holds
    for c in (cert, res.beta_certificates["beta_eq"]):
        d = _data(c)
        worst = _worst_excess(spec, d, starts=6)
        scale = d["Vhat"]
        assert worst <= 1e-9 * scale, (c.gains, worst)


def test_removing_the_coriolis_term_breaks_the_bound(sim2, monkeypatch):
    """The k_C r term of 𝕄 is what covers uᵀΓ_pCᵀv: without it the SDP certifies a smaller μ whose bound the
    optimiser breaks on the real two-link arm."""
    spec, res = sim2
    blocks = lmi_mod.lmi_blocks

    def without_coriolis(d, mu, b1, b2, theta, c, r):
        return blocks(d, mu, b1, b2, theta, c, 0.0)

    monkeypatch.setattr(lmi_mod, "lmi_blocks", without_coriolis)
    solver = lmi_mod.LMISolver(res.solvers["lmi"].d)
    s = solver.mu_min(0.0, 0.0)
    assert s.found and s.value < res.mu_min * 0.9
    d = solver.point(s.gains, s.choices).certificate_data(solver.d)
    assert _worst_excess(spec, d, starts=16, seed=1) > 0


# -- the Schur bounds of V -------------------------------------------------------------------------------
@pytest.mark.parametrize("spec_path", [PAPER / "sim2_directed.toml", SPECS / "examples" / "ur5e_constant_gain.toml"])
def test_schur_bounds_against_exact_eigenvalues(spec_path):
    """V's matrix G = [[½cQ⊗I, ½εX], [½εX, ½X]] (X = Γ_pM(q)) at random q: its u- and v-Schur complements are
    above ½(cQ − ε²k̄_MΓ) and ρ_v I (elgen.design.lmi.level_quantities), and V > 0 where those say so."""
    from elgen.design.gamma import gamma_lmi
    spec = elgen.load_spec(spec_path)
    m = spec.agent
    n, p = spec.n, spec.dof
    gamma = gamma_lmi(np.asarray(spec.network.L22)).gamma
    from elgen.model.properties import estimate_bounds
    est = estimate_bounds(m)
    kM, km = est["k_M"].value * 1.001, est["k_m"].value * 0.999       # margins over the estimates
    data = lmi_mod.LMIData(L22=np.asarray(spec.network.L22), gamma=np.asarray(gamma), k_m=km, k_M=kM, k_C=1.0,
                           delta=0.0, omega0=np.zeros(n), omega_rate=np.ones(n),
                           initial=lmi_mod.InitialSet("ball", k_a=1.0, k_b=1.0))
    Q = data.Q
    rng = np.random.default_rng(5)
    lo, hi = m.range_q[:, 0], m.range_q[:, 1]
    checked = 0
    for _ in range(12):
        mu, theta, c = rng.uniform(1, 40), rng.uniform(0.05, 1), rng.uniform(0.3, 1.0)
        lv = lmi_mod.level_quantities(data, mu, theta, c, 0.5, 0.0)
        if lv is None:
            continue
        eps = theta / mu
        Ms = [m.M(rng.uniform(lo, hi)) for _ in range(n)]
        X = np.zeros((n * p, n * p))
        for i in range(n):
            X[i * p:(i + 1) * p, i * p:(i + 1) * p] = gamma[i] * Ms[i]
        Qp = np.kron(c * Q, np.eye(p))
        su = 0.5 * Qp - 0.5 * eps**2 * X                                  # u-Schur complement (eliminate v)
        sv = 0.5 * X - 0.5 * eps**2 * X @ np.linalg.solve(Qp, X)          # v-Schur complement (eliminate u)
        assert np.linalg.eigvalsh(su - 0.5 * np.kron(lv["R"], np.eye(p)))[0] >= -1e-9 * np.abs(su).max()
        assert np.linalg.eigvalsh(sv)[0] >= lv["rho_v"] * (1 - 1e-9)
        G = np.block([[0.5 * Qp, 0.5 * eps * X], [0.5 * eps * X, 0.5 * X]])
        assert np.linalg.eigvalsh(G)[0] > 0
        checked += 1
    assert checked >= 6


# -- certificates as data ------------------------------------------------------------------------------
def test_every_certificate_rechecks_from_its_data(sim2, cli):
    spec, res = sim2
    certs = [res.mu_min_certificate, *res.beta_certificates.values()]
    assert all(c is not None and c.holds for c in certs)
    for c in certs:
        got = checker.check(_data(c))
        assert all(got.values()), (c.certifier, c.gains, got)
    # the chain's certificates too
    chain = elgen.design(spec, certifiers=CHAIN_CERTIFIERS)
    for c in [chain.mu_min_certificate, *chain.beta_certificates.values()]:
        got = checker.check(_data(c))
        assert all(got.values()), (c.certifier, c.gains, got)
    # and the JSON of the command line carries the same data
    r = cli("design", PAPER / "sim2_directed.toml", "--json")
    assert r.code == 0, r
    d = json.loads(r.out)["certified"]["at_mu_min"]
    assert d["certifier"] == "lmi" and all(checker.check(d["data"]).values())


def test_a_certificate_moved_past_its_bound_fails(sim2):
    _, res = sim2
    d = _data(res.mu_min_certificate)
    assert all(checker.check(d).values())
    for key, factor in (("mu", 1 - 1e-3), ("a", 1.05), ("k_C", 1.05), ("k_M", 1.05), ("Vhat", 0.5)):
        bad = dict(d, **{key: d[key] * factor})
        assert not all(checker.check(bad).values()), key
    b = _data(res.beta_certificates["beta_eq"])
    assert all(checker.check(b).values())
    assert not all(checker.check(dict(b, beta1=b["beta1"] * 1.01, beta2=b["beta2"] * 1.01)).values())


def test_the_lmi_certificate_certifies_far_more_than_the_chain(sim2):
    spec, res = sim2
    by = res.certifiers
    assert by["lmi"]["mu_min"] < 0.6 * min(by["corollary2"]["mu_min"], by["direct"]["mu_min"])
    assert res.mu_min == by["lmi"]["mu_min"] and res.mu_min_certificate.certifier == "lmi"
    assert by["lmi"]["beta_equal_max"] > 5 * by["direct"]["beta_equal_max"]
    assert res.mu_min_certificate.standing == "conditional"       # estimated k's


def test_initial_state_certificate(tmp_path):
    """[design] initial_set = "state": V(0) of the spec's own initial state (M_i(q_i(0)) in ball arithmetic)
    instead of the (k_a, k_b) ball; certified gains differ, and the data re-check exactly."""
    text = (PAPER / "sim2_directed.toml").read_text().replace("[controller]", "[design]\ninitial_set = \"state\"\n\n"
                                                               "[controller]")
    text = text.replace('agent = "', 'agent = "').replace('file = "../agents/two_link.toml"',
                                                            f'file = "{(SPECS / "agents" / "two_link.toml").as_posix()}"')
    text = text.replace("omega = { scale = 1.8, rate = 0.2 }", "omega = { scale = 0.001, rate = 0.2 }")
    spec = elgen.load_spec(write_spec(tmp_path, text))
    res = elgen.design(spec, certifiers=("lmi",))
    cert = res.mu_min_certificate
    assert cert.holds and cert.data["initial_set"]["kind"] == "state"
    assert all(checker.check(_data(cert)).values())
    ball = elgen.design(spec.with_overrides({"design.initial_set": "ball"}), certifiers=("lmi",))
    assert cert.quantities["Vbar_star"] < ball.mu_min_certificate.quantities["Vbar_star"]
    assert res.mu_min < ball.mu_min
