"""A case computed by hand: leader -> follower 1 -> follower 2 (unit weights), declared k's, fixed free choices.

Every quantity of the repaired chain is recomputed here from closed forms (no call into elgen.design's
formulas), and μ_min, β1_max, β2_max by an independent bisection on the hand formulas.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import elgen
from elgen.design.constant_gain import CHAIN_CERTIFIERS

from conftest import write_spec

SPEC = """
name = "hand_chain"
[agent]
coordinates = ["q"]
inertia = [["1.5"]]
[agent.bounds]
k_m = 1.0
k_M = 2.0
k_C = 0.5
k_g = 0.0
[network]
edges = [[1, 0, 1.0], [2, 1, 1.0]]
[controller]
kind = "constant_gain"
mu = 20.0
[trigger]
kind = "mixed"
beta1 = 0.1
beta2 = 0.05
omega = { scale = 0.5, rate = 0.3 }
[design]
delta = 0.0
gamma = "mmatrix"
optimize = false
split = 0.5
theta_x = 5.0
theta_y = 0.5
k_a = 1.0
k_b = 1.0
"""

# L22 = [[1, 0], [-1, 1]]: r = L22⁻¹1 = (1, 2), p = L22⁻ᵀ1 = (2, 1), γ = p/r = (2, ½) -> (1, ¼)
GAMMA = (1.0, 0.25)
LMIN = (5 - math.sqrt(10)) / 4          # Q = [[2, -¼], [-¼, ½]]
LMAX = (5 + math.sqrt(10)) / 4
PHI = (1 + math.sqrt(5)) / 2            # ‖L22‖: eigenvalues of L22ᵀL22 are (3 ± √5)/2
NORM_GL = math.sqrt(9 + math.sqrt(65)) / 4   # ‖Γ L22‖
NORM_S = 2 / 3                           # Γ^½ Q⁻¹ Γ^½ = (16/15) [[½, ⅛], [⅛, ½]]
KM, Km, KC, KA, KB, W0 = 2.0, 1.0, 0.5, 1.0, 1.0, 1.0
SPLIT, TX, TY = 0.5, 5.0, 0.5
GL, GU = 0.25, 1.0


def hand(mu, b1, b2):
    h = {}
    h["mu1"] = math.sqrt(GU * KM / (2 * LMAX))
    h["mu2"] = math.sqrt(2 * GL * Km / LMIN)
    h["mu3"] = max(h["mu1"], h["mu2"])
    h["rho1"] = 0.5 * KM - 0.25 * KM**2 / (LMAX * mu**2)
    h["rho2"] = 0.5 * GL * Km - GL**2 * Km**2 / (LMIN * mu**2)
    h["rho3_paper"] = 0.5 * GL * Km - 0.5 * KM**2 / (LMIN * mu**2)
    h["rho3"] = h["rho3_sharp"] = 1 / 8 - 1 / (3 * mu**2)        # ½·¼·1 − ½·¼·4·(2/3)/μ²
    h["rho3_schur"] = 1 / 8 - 1 / (6 * mu**2)                   # ½·¼·1·(1 − 2·(2/3)/μ²): the v-Schur complement
    h["rho3_u"] = LMIN / 2 - 1 / mu**2                          # ½λ_min − ½·1·2/μ²
    h["mu4"] = math.sqrt(8 / 3)                                 # (k_M² ‖S‖ / k_m)^½
    h["mu5"] = math.sqrt(2 / LMIN)
    vb = lambda x, y: 0.5 * LMAX * x * x + y * y + 2 * x * y / mu   # ½λ_max x² + ½·1·2 y² + 2xy/μ
    h["Vbar_star"] = vb(KA, KB)
    h["X1"] = math.sqrt(h["Vbar_star"] / h["rho3_u"])
    h["Y1"] = math.sqrt(h["Vbar_star"] / h["rho3"])
    h["x_T"], h["y_T"] = TX * h["X1"], TY * h["Y1"]
    h["Z"] = vb(h["x_T"], h["y_T"])
    h["Vhat_star"] = max(h["Vbar_star"], h["Z"])
    h["X"] = math.sqrt(h["Vhat_star"] / h["rho3_u"])
    h["Y"] = math.sqrt(h["Vhat_star"] / h["rho3"])
    h["vartheta0"], h["varphi0"] = h["X"] - h["x_T"], h["Y"] - h["y_T"]
    A1 = LMIN / 2 - b1 * PHI / mu
    A2 = mu**2 * LMIN / 2 - (KM + mu * b2 * PHI)
    A3, A4, A5, A6 = KC, PHI * (b1 + b2), W0, mu * W0
    h.update(A1=A1, A2=A2, A3=A3, A4=A4, A5=A5, A6=A6)
    a1, a_star = SPLIT * A1, (1 - SPLIT) * A1
    h["a1"], h["a_star"] = a1, a_star
    h["a_bound"] = A5 / h["x_T"]
    h["b_star"] = A3 * h["X"] + A4**2 / (4 * a_star)
    D = a1 * h["x_T"] ** 2 - A5 * h["x_T"]
    h["b1x"] = A6**2 / (4 * D) if D > 0 else math.inf
    h["b1y"] = A5**2 / (4 * a1 * h["y_T"] ** 2) + A6 / h["y_T"]
    h["b_required"] = h["b_star"] + max(h["b1x"], h["b1y"])
    h["b_lemma"] = A3 * h["X"] + A4**2 / (4 * A1)
    pa, pc, pb = A1, A2 - A3 * h["X"], -A4 / 2                  # 2x2 eigenvalues in closed form
    h["kappa_p"] = (pa + pc) / 2 - math.sqrt(((pa - pc) / 2) ** 2 + pb**2)
    va, vc, vb2 = LMAX / 2, 1.0, 1.0 / mu
    h["c2"] = (va + vc) / 2 + math.sqrt(((va - vc) / 2) ** 2 + vb2**2)
    h["psi"] = h["kappa_p"] / (2 * mu * h["c2"])
    h["beta1_bound"] = mu * LMIN / (2 * PHI)
    h["beta2_bound"] = (mu * LMIN / 2 - KM / mu) / PHI
    return h


def holds(mu, b1, b2):
    if mu <= max(math.sqrt(8 / 3), math.sqrt(2 / LMIN)):
        return False
    h = hand(mu, b1, b2)
    return (b1 < h["beta1_bound"] and b2 < h["beta2_bound"] and h["a1"] > h["a_bound"]
            and h["A2"] > h["b_required"] and h["A2"] > h["b_lemma"])


def min_p_dense(h, n: int = 700) -> float:
    """min of p (hand coefficients) on a dense grid of 𝒮 minus 𝒯: [x_T, 𝒳] x [0, y_T] and [0, 𝒳] x [y_T, 𝒴]."""
    out = math.inf
    for xa, xb, ya, yb in ((h["x_T"], h["X"], 0.0, h["y_T"]), (0.0, h["X"], h["y_T"], h["Y"])):
        if xb < xa:
            continue
        x, y = np.meshgrid(np.linspace(xa, xb, n), np.linspace(ya, yb, n))
        p = (h["A1"] * x**2 + h["A2"] * y**2 - h["A3"] * x * y**2 - h["A4"] * x * y - h["A5"] * x - h["A6"] * y)
        out = min(out, float(p.min()))
    return out


def holds_direct(mu, b1, b2):
    """The direct certifier by hand: the chain's ρ, A_1, A_2 and Lemma rows, and p > 0 on 𝒮 minus 𝒯 densely."""
    if mu <= max(math.sqrt(8 / 3), math.sqrt(2 / LMIN)):
        return False
    h = hand(mu, b1, b2)
    if not (b1 < h["beta1_bound"] and b2 < h["beta2_bound"] and h["A2"] > h["b_lemma"]):
        return False
    return min_p_dense(h) > 0


def bisect(f, lo, hi, tol=1e-13):
    """f(lo) != f(hi); returns the end of the final bracket where f is True."""
    flo = f(lo)
    while (hi - lo) > tol * hi:
        mid = 0.5 * (lo + hi)
        if f(mid) == flo:
            lo = mid
        else:
            hi = mid
    return lo if flo else hi


@pytest.fixture(scope="module")
def res(tmp_path_factory):
    spec = elgen.load_spec(write_spec(tmp_path_factory.mktemp("hand"), SPEC))
    # the hand calculation is the chain's, with the sharp ρ_3 (the Schur one is checked as a quantity)
    return elgen.design(spec, certifiers=CHAIN_CERTIFIERS, rho3="sharp")


def test_network_quantities(res):
    g = res.gamma
    assert g.method == "mmatrix"
    assert g.choice.gamma.tolist() == pytest.approx(GAMMA, rel=1e-14)
    assert np.allclose(g.choice.Q, [[2.0, -0.25], [-0.25, 0.5]], rtol=1e-14, atol=0)
    assert g.lambda_min_Q == pytest.approx(LMIN, rel=1e-12)
    assert g.lambda_max_Q == pytest.approx(LMAX, rel=1e-12)
    assert (g.gamma_min, g.gamma_max) == pytest.approx((GL, GU))
    assert g.norm_L22 == pytest.approx(PHI, rel=1e-12)
    assert g.norm_Gamma_L22 == pytest.approx(NORM_GL, rel=1e-12)
    assert g.norm_Q_inv == pytest.approx(4 / (5 - math.sqrt(10)), rel=1e-12)
    assert g.norm_S == pytest.approx(NORM_S, rel=1e-12)
    inp = res.inputs
    assert (inp.k_m, inp.k_M, inp.k_C, inp.k_a, inp.k_b, inp.omega_bar0, inp.delta) == \
        pytest.approx((Km, KM, KC, KA, KB, W0, 0.0))


def test_every_chain_quantity_at_the_spec_gains(res):
    cert = res.spec_certificate
    assert cert.gains == (20.0, 0.1, 0.05)
    assert cert.choices == pytest.approx((SPLIT, TX, TY))
    h = hand(20.0, 0.1, 0.05)
    q = cert.quantities
    for k, v in h.items():
        assert q[k] == pytest.approx(v, rel=1e-11), k
    assert q["kM_delta"] == KM and q["km_delta"] == Km
    assert q["rho_order"] == (1.0 if h["rho1"] >= h["rho3"] > h["rho2"] else 0.0)
    assert res.certified == holds(20.0, 0.1, 0.05)


def test_mu_min_and_beta_bounds_by_independent_bisection(res):
    """Corollary 2's numbers to 1e-9 against the hand formulas, the direct criterion's to 1e-3 against a
    dense evaluation of p (independent of elgen.design.direct); the reported ones are the better of each."""
    mu_lo = max(math.sqrt(8 / 3), math.sqrt(2 / LMIN))
    cor, dirc = res.certifiers["corollary2"], res.certifiers["direct"]
    mu_hand = bisect(lambda m: holds(m, 0.0, 0.0), mu_lo * (1 + 1e-12), 1e4)
    mu_dense = bisect(lambda m: holds_direct(m, 0.0, 0.0), mu_lo * (1 + 1e-12), 1e4, tol=1e-6)
    assert cor["mu_min"] == pytest.approx(mu_hand, rel=1e-9)
    assert dirc["mu_min"] == pytest.approx(mu_dense, rel=1e-3)
    assert res.mu_min == min(cor["mu_min"], dirc["mu_min"])
    assert res.mu_min_default_choices == pytest.approx(mu_hand, rel=1e-9)    # optimize = false
    at = 20.0 if holds(20.0, 0.0, 0.0) or holds_direct(20.0, 0.0, 0.0) else 1.5 * res.mu_min
    assert res.at_mu == pytest.approx(at)
    bb1, bb2 = hand(at, 0, 0)["beta1_bound"], hand(at, 0, 0)["beta2_bound"]
    for key, f, hi in (("beta1_max", lambda b: (at, b, 0.0), bb1), ("beta2_max", lambda b: (at, 0.0, b), bb2),
                       ("beta_equal_max", lambda b: (at, b, b), min(bb1, bb2))):
        b_cor = bisect(lambda b: holds(*f(b)), 0.0, hi)
        b_dir = bisect(lambda b: holds_direct(*f(b)), 0.0, hi, tol=1e-6)
        assert cor[key] == pytest.approx(b_cor, rel=1e-9), key
        assert dirc[key] == pytest.approx(b_dir, rel=1e-3), key
        assert getattr(res, key) == max(cor[key], dirc[key])
    assert 0 < res.beta_equal_max <= min(res.beta1_max, res.beta2_max)
