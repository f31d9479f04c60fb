"""k_C by the lifted relaxation (elgen.proof.lifted): the multiplier vanishes on product vectors, m is never
below (d⊗w)ᵀR⁻¹(d⊗w) sampled, and a multiplier that does not vanish is caught; K R Kᵀ's exact series equals
the floats; on the UR5e the proven k_C is within 1 % of the attained value and never below an independent
search (random states polished by a local optimiser), and claiming m = t for a wrong multiplier breaks it."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize

import elgen
from elgen.model.properties import estimate_bounds
from elgen.proof import lifted, prove_bounds
from elgen.proof.model_bounds import AgentBounds

from conftest import SPECS


def _ur5e_bounds():
    m = elgen.load_spec(SPECS / "examples" / "ur5e_constant_gain.toml").agent
    return m, AgentBounds(m, m.distinct_param_rows[0])


def _unit(rng, n):
    x = rng.standard_normal(n)
    return x / np.linalg.norm(x)


def _product_max(Einv, p, rng, n=4000):
    """max of (d⊗w)ᵀ E (d⊗w) over random unit d, w, polished by alternating eigenvectors."""
    best = -math.inf
    for _ in range(n // 200):
        d, w = _unit(rng, p), _unit(rng, p)
        for _ in range(200):
            Ew = np.einsum("ajbk,j,k->ab", Einv.reshape(p, p, p, p), w, w)
            d = np.linalg.eigh(Ew)[1][:, -1]
            Ed = np.einsum("jakb,j,k->ab", Einv.reshape(p, p, p, p), d, d)
            w = np.linalg.eigh(Ed)[1][:, -1]
        x = np.kron(d, w)
        best = max(best, float(x @ Einv @ x))
    return best


def test_the_multiplier_vanishes_on_product_vectors():
    rng = np.random.default_rng(3)
    for p in (2, 3, 6):
        P = rng.standard_normal((p * p, p * p))
        P = P + P.T
        S = P - lifted.partial_transpose(P, p)
        assert np.abs(S).max() > 0.1                                  # not zero, yet zero on every d ⊗ w
        for _ in range(50):
            x = np.kron(rng.standard_normal(p), rng.standard_normal(p))
            assert abs(x @ S @ x) <= 1e-12 * np.abs(S).sum() * (x @ x)
        # and not on vectors that are not products
        x = rng.standard_normal(p * p)
        assert abs(x @ S @ x) > 1e-6


def test_m_is_never_below_the_sampled_products_and_a_wrong_multiplier_is_caught():
    m, b = _ur5e_bounds()
    rng = np.random.default_rng(5)
    q = rng.uniform(b.lo, b.hi)
    mult = lifted.find_multiplier(b.c_slices(q))
    assert mult is not None and mult.t <= mult.m <= mult.t * (1 + 1e-9)
    p = b.p
    sampled = _product_max(np.linalg.inv(mult.R), p, rng)
    assert sampled <= mult.m and sampled >= mult.t * (1 - 1e-6)       # m is tight: the products reach t
    # R for a multiplier that does not vanish on products (S ∓ ctI): claiming m = t would be wrong for S − ctI
    G = mult.t * np.eye(p * p) - (mult.P - lifted.partial_transpose(mult.P, p))
    for c in (0.02, 0.3, -0.02, -0.3):
        Rbad = np.linalg.inv(G + c * mult.t * np.eye(p * p))
        Rbad = 0.5 * (Rbad + Rbad.T)
        true = _product_max(np.linalg.inv(Rbad), p, rng)
        assert true == pytest.approx(mult.t * (1 + c), rel=1e-6)      # the products see (1 + c) t
        mbad = lifted.product_bound(mult.P, mult.t, Rbad)
        assert mbad == math.inf or mbad >= true                        # never below what is attained
    # a matrix that is not positive definite is refused
    assert lifted.product_bound(mult.P, mult.t, -mult.R) == math.inf


def test_the_weighted_series_equals_the_floats():
    m, b = _ur5e_bounds()
    rng = np.random.default_rng(11)
    N = b.p * b.p
    R = rng.standard_normal((N, N))
    R = R @ R.T / N + np.eye(N)
    W = b.trig.weighted(R)
    for _ in range(5):
        q = rng.uniform(b.lo, b.hi)
        K = lifted.unfolding(b.c_slices(q))
        ref = K @ R @ K.T
        got = W.value(q[W.dep][None])[0]
        assert np.abs(got - ref).max() <= 1e-5 * np.abs(ref).max()   # (the dropped terms: 1e-6 of Σ|w|)


def _tensor_norm_search(b, n=400, seed=17):
    """Independent of elgen.proof's searches: random q and directions, the best polished by Nelder–Mead."""
    rng = np.random.default_rng(seed)
    f = lambda q: max(np.linalg.norm(np.einsum("j,jik->ik", d, b.c_slices(q)), 2) for d in D)
    D = [_unit(rng, b.p) for _ in range(30)]
    Q = rng.uniform(b.lo, b.hi, (n, b.p))
    vals = np.array([f(q) for q in Q])
    best = vals.max()
    for i in np.argsort(vals)[::-1][:3]:
        r = minimize(lambda q: -elgen.proof.model_bounds.tensor_norm(b.c_slices(np.clip(q, b.lo, b.hi)),
                                                                       starts=3, iters=60)[0],
                     Q[i], method="Nelder-Mead", options={"maxiter": 400})
        best = max(best, -r.fun)
    return best


@pytest.mark.slow
def test_ur5e_k_c_lifted_is_within_one_percent_and_contains_an_independent_search():
    m, b = _ur5e_bounds()
    p = prove_bounds(m, budget=60.0, names=("k_C",), estimates=estimate_bounds(m, starts=2), jobs=1)["k_C"]
    kc = _tensor_norm_search(b)
    assert kc <= p.proven
    assert "lifted relaxation" in p.method
    assert p.proven <= 1.01 * p.attained                              # the unfolding gave 1.17 x
    assert p.attained >= kc * (1 - 1e-3)


def test_a_wrong_m_makes_the_ur5e_bound_fail(monkeypatch):
    """The check above can fail: a multiplier S − 0.1tI with m claimed = t (the margin of product_bound
    removed) gives a 'bound' below the value attained at that very point."""
    m, b = _ur5e_bounds()
    q = b.in_box(np.asarray(estimate_bounds(m, starts=2)["k_C"].point["q"], float))
    Cj = b.c_slices(q)
    mult = lifted.find_multiplier(Cj)
    P, t = mult.P, mult.t
    G = t * np.eye(b.p ** 2) - (P - lifted.partial_transpose(P, b.p))
    Rbad = np.linalg.inv(G + 0.1 * t * np.eye(b.p ** 2))
    Rbad = 0.5 * (Rbad + Rbad.T)
    claimed = t * lifted.weighted_value(Cj, Rbad)                   # m = t: the margin dropped
    attained = elgen.proof.model_bounds.tensor_norm(Cj)[0] ** 2
    assert claimed < attained * (1 - 0.05)
    mbad = lifted.product_bound(P, t, Rbad)                         # what elgen.proof.lifted proves instead
    assert mbad == math.inf or mbad * lifted.weighted_value(Cj, Rbad) >= attained


@pytest.mark.parametrize("seed", [21, pytest.param(22, marks=pytest.mark.slow)])
def test_random_four_joint_chains_lifted_bound_contains_the_sampled_maximum(seed, tmp_path):
    """Random 4-joint arms (joint limits, not full turns): the lifted k_C is never below the tensor norm's
    maximum found by sampling and a local optimiser, and it is not looser than the unfolding's bound. Seed 21
    needs more than one multiplier (one S fixed at the worst point gives 0.41 elsewhere, the unfolding 0.34,
    k_C 0.281)."""
    from test_proof_expand import _chain_urdf, _worst
    from urdf_cases import urdf_spec
    path = tmp_path / "chain4.urdf"
    path.write_text(_chain_urdf(np.random.default_rng(seed), n=4).replace("random7", "chain4"))
    m = urdf_spec(path, gravity=0.0, base="l0", tip="l4").agent
    b = AgentBounds(m, m.distinct_param_rows[0])
    p = prove_bounds(m, budget=40.0, names=("k_C",), estimates=estimate_bounds(m, starts=2))["k_C"]
    assert "lifted relaxation" in p.method, p.method
    rng = np.random.default_rng(seed)
    kc = _worst(lambda q: elgen.proof.model_bounds.tensor_norm(b.c_slices(q), starts=2, iters=40)[0], b.lo, b.hi, rng,
                n=200)
    assert kc <= p.proven
    H = b.trig.matrix("k_C")
    unf = max(np.sqrt(np.linalg.eigvalsh(H.value(rng.uniform(b.lo[H.dep], b.hi[H.dep], (400, len(H.dep)))))[:, -1]))
    assert p.proven <= max(unf, kc) * 1.01                          # the unfolding's sampled maximum, or better
    if p.status in ("converged", "relaxation"):
        assert p.proven <= 1.10 * kc                                  # seed 21: 3 %, the unfolding 20 %
