"""The exact local expansion of trigonometric series on boxes (elgen.proof.trig_expand), the λ_max bounds
built on it (elgen.proof.local_eig, elgen.proof.box_qp), k_C from the Christoffel tensor of M
(elgen.proof.christoffel) and the search in worker processes (elgen.proof.pool): identities against the
series, bounds never below sampled values refined by a local optimiser (the Panda, random 7-joint chains,
random matrices), point boxes against 40-digit evaluation, and tests that fail when a remainder is removed."""
from __future__ import annotations

import math

import casadi as ca
import mpmath as mp
import numpy as np
import pytest
from flint import fmpq
from scipy.optimize import minimize

import elgen
from elgen.proof import box_qp
from elgen.proof.branch_bound import maximise_batched
from elgen.proof.christoffel import Christoffel, christoffel_defect, tensor_norm_batch
from elgen.proof.model_bounds import AgentBounds
from elgen.proof.trig_box import TrigMatrix
from elgen.proof.trig_expand import TermExpansion, chebyshev_in_e, magnitudes, radii
from elgen.proof.trigpoly import laurent_outputs

from conftest import SPECS
from urdf_cases import urdf_spec


# -- material ----------------------------------------------------------------------------------------------
def _random_entries(rng, n, nz, terms, D):
    ent = {}
    for j in range(n):
        for i in range(j + 1):
            s = {}
            for _ in range(terms):
                a = tuple(int(x) for x in rng.integers(-D, D + 1, nz))
                re, im = fmpq(int(rng.integers(-40, 41)), 16), fmpq(int(rng.integers(-40, 41)), 16)
                na = tuple(-x for x in a)
                if a == na:
                    im = fmpq(0)
                s[a] = (s.get(a, (fmpq(0), fmpq(0)))[0] + re, s.get(a, (fmpq(0), fmpq(0)))[1] + im)
                s[na] = (s[a][0], -s[a][1])
            ent[(i, j)] = s
    return ent


def _chain_urdf(rng, n=7, oblique=False):
    """A random serial chain of n revolute joints with physical inertias: like an arm's (joint frames turned by
    multiples of π/2, axes along ±z), or with random rpy and oblique axes (``oblique``; much larger series)."""
    axes = ["1 0 0", "0 1 0", "0 0 1", "0 0 -1", "0.3 -0.5 0.8"] if oblique else ["0 0 1", "0 0 -1"]
    parts = ['<link name="l0"/>']
    for k in range(1, n + 1):
        xyz = " ".join(f"{v:.3f}" for v in rng.uniform(-0.3, 0.3, 3))
        rpy = " ".join(f"{v:.3f}" for v in (rng.uniform(-3.1, 3.1, 3) if oblique else
                                             rng.choice([0.0, math.pi / 2, -math.pi / 2], 3)))
        d = rng.uniform(0.002, 0.05, 3)
        I = d[1] + d[2], d[0] + d[2], d[0] + d[1]
        parts.append(f'<joint name="j{k}" type="revolute"><parent link="l{k - 1}"/><child link="l{k}"/>'
                     f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axes[rng.integers(len(axes))]}"/>'
                     '<limit lower="-2.5" upper="2.5" velocity="1" effort="1"/></joint>')
        c = " ".join(f"{v:.3f}" for v in rng.uniform(-0.1, 0.1, 3))
        parts.append(f'<link name="l{k}"><inertial><origin xyz="{c}" rpy="0.1 0.2 0.3"/>'
                     f'<mass value="{rng.uniform(0.3, 3):.3f}"/><inertia ixx="{I[0]:.6g}" ixy="0" ixz="0" '
                     f'iyy="{I[1]:.6g}" iyz="0" izz="{I[2]:.6g}"/></inertial></link>')
    return '<?xml version="1.0"?>\n<robot name="random7">' + "".join(parts) + "</robot>"


@pytest.fixture(scope="module")
def panda():
    m = elgen.load_spec(SPECS / "examples" / "panda_constant_gain.toml").agent
    return m, AgentBounds(m, m.distinct_param_rows[0])


def _chain(tmp_path_factory, seed, oblique=False):
    path = tmp_path_factory.mktemp("chain") / "random7.urdf"
    path.write_text(_chain_urdf(np.random.default_rng(seed), oblique=oblique))
    m = urdf_spec(path, gravity=0.0, base="l0", tip="l7").agent
    return m, AgentBounds(m, m.distinct_param_rows[0])


@pytest.fixture(scope="module")
def chains(tmp_path_factory):
    return [_chain(tmp_path_factory, 8)]


def _worst(f, lo, hi, rng, n=400, extra=None, starts=2, maxiter=300):
    """The largest value of f on the box found by sampling (corners included, and the points ``extra``) and a
    local optimiser (Nelder–Mead, clipped to the box) started from the ``starts`` best samples."""
    z = rng.uniform(lo, hi, (n, lo.size))
    z[0], z[1] = lo, hi
    if extra is not None:
        z = np.vstack([z, extra])
    v = np.array([f(x) for x in z])
    best = float(v.max())
    for x0 in z[np.argsort(v)[-starts:]]:
        r = minimize(lambda x: -f(np.clip(x, lo, hi)), x0, method="Nelder-Mead",
                     options={"maxiter": maxiter, "xatol": 1e-10, "fatol": 1e-14})
        best = max(best, -float(r.fun))
    return best


def _boxes(rng, lo, hi, count, wmax):
    c = rng.uniform(lo, hi, (count, lo.size))
    w = rng.uniform(0.0, wmax, (count, lo.size)) * rng.uniform(0.2, 1.0, (count, 1))
    return np.maximum(c - w, lo), np.minimum(c + w, hi)


# -- the expansion itself ------------------------------------------------------------------------------------
def test_chebyshev_forms_are_exact():
    """e^{imδ} = T_m(1 − e) + i sgn(m) s U_{m−1}(1 − e) with s = sin δ, e = 1 − cos δ, at 40 digits."""
    mp.mp.dps = 40
    for m in range(0, 9):
        tau, ups = chebyshev_in_e(m)
        for d in (mp.mpf("0.3"), mp.mpf("-2.1"), mp.mpf("1.234567")):
            s, e = mp.sin(d), 1 - mp.cos(d)
            assert abs(sum(t * e ** j for j, t in enumerate(tau)) - mp.cos(m * d)) < mp.mpf(10) ** -35
            assert abs(s * sum(u * e ** j for j, u in enumerate(ups)) - mp.sin(m * d)) < mp.mpf(10) ** -35


def test_full_expansion_equals_the_series_and_the_tail_bounds_the_rest():
    """With every order formed the expansion is the series itself at any offset; truncated, the difference
    is within the tail bound (plus the rounding radius)."""
    rng = np.random.default_rng(5)
    for trial in range(6):
        nz, D = 2 + trial % 2, 1 + trial % 3
        H = TrigMatrix(1, _random_entries(rng, 1, nz, 7, D), nz, dep=list(range(nz)), drop=0.0)
        full = 2 * D * nz
        for K in (full, 2, 3):
            X = TermExpansion(H.alpha, H.w, H.ce, H.ent, H.ne, K)
            c = rng.uniform(-3, 3, (1, nz))
            r = rng.uniform(0.05, 1.2, (1, nz))
            sig, eps = radii(r)
            C = X.coefficients(H.expi(c) * H.w)[0, 0]
            mag = magnitudes(X.mons, sig, eps)
            slack = X.tail(sig, eps)[0, 0] + X.error(mag)[0, 0]
            if K == full:
                assert X.tail(sig, eps)[0, 0] <= 1e-9 * max(1.0, float(np.abs(H.w).sum()))
            for _ in range(20):
                d = rng.uniform(-r[0], r[0])
                s, e = np.sin(d), 1 - np.cos(d)
                mon = np.prod(np.where(X.mons % 2 == 1, s, 1.0) * e ** (X.mons // 2), axis=1)
                exact = H.value((c[0] + d)[None])[0, 0, 0]
                assert abs(C @ mon - exact) <= slack + 1e-12 * max(1.0, abs(exact))


def test_box_qp_bounds_sampled_maxima_and_sees_a_ridge():
    rng = np.random.default_rng(7)
    for _ in range(30):
        nz = int(rng.integers(1, 6))
        a = rng.standard_normal((1, nz))
        A = rng.standard_normal((nz, nz))
        W = (A + A.T)[None] * rng.uniform(-2, 1)
        sig = rng.uniform(0.01, 1.0, (1, nz))
        ub = box_qp.maximum_bound(a, W, sig)[0]
        s = rng.uniform(-sig[0], sig[0], (4000, nz))
        s[:2] = [sig[0], -sig[0]]
        vals = s @ a[0] + 0.5 * np.einsum("bi,ij,bj->b", s, W[0], s)
        assert vals.max() <= ub
    # −(s1 − s2)²: the separable bound pays 2σ1σ2, the Lagrangian one (μ = 0... shifted) almost nothing
    a = np.zeros((1, 2))
    W = np.array([[[-2.0, 2.0], [2.0, -2.0]]])
    sig = np.array([[0.5, 0.5]])
    assert box_qp.separable(a, W, sig)[0] >= 0.49
    assert box_qp.maximum_bound(a, W, sig)[0] <= 0.05


# -- λ_max on boxes ------------------------------------------------------------------------------------------
def test_refined_bounds_on_random_matrices_are_never_below_samples():
    rng = np.random.default_rng(11)
    for trial in range(16):
        n, nz, D = 1 + trial % 3, 1 + trial % 4, 1 + trial % 3
        H = TrigMatrix(n, _random_entries(rng, n, nz, 6, D), nz, dep=list(range(nz)),
                       drop=0.0 if trial % 2 else 1e-6, order=2 + trial % 4)
        lo, hi = _boxes(rng, np.full(nz, -3.0), np.full(nz, 3.0), 6, 1.2)
        ub, _, lam_c = H.refine(lo, hi)
        for b in range(len(lo)):
            worst = _worst(lambda z: np.linalg.eigvalsh(H.value(z[None])[0])[-1], lo[b], hi[b], rng, n=150)
            assert worst <= ub[b] and lam_c[b] <= ub[b]


@pytest.mark.parametrize("name,count", [("k_M", 3), pytest.param("k_m", 6, marks=pytest.mark.slow),
                                        pytest.param("k_M", 12, marks=pytest.mark.slow)])
def test_panda_refined_bounds_are_never_below_sampled_values(panda, name, count):
    m, bnd = panda
    H = bnd.trig.matrix(name)
    rng = np.random.default_rng(2 if name == "k_M" else 3)
    lo, hi = _boxes(rng, bnd.lo[H.dep], bnd.hi[H.dep], count, 0.4)
    ub, _, _ = H.refine(lo, hi)
    f = (lambda z: np.linalg.eigvalsh(m.M(bnd.full_q(H.dep, z)))[-1]) if name == "k_M" else \
        (lambda z: -np.linalg.eigvalsh(m.M(bnd.full_q(H.dep, z)))[0])        # CasADi's M: independent of the series
    for b in range(len(lo)):
        assert _worst(f, lo[b], hi[b], rng, n=200) <= ub[b]


def test_panda_point_boxes_are_above_the_40_digit_value_and_tight(panda):
    m, bnd = panda
    H = bnd.trig.matrix("k_M")
    w, outs = laurent_outputs(ca.Function("M", [m.q_sx], [ca.densify(ca.vec(bnd.M))]))
    from elgen.proof.trigpoly import series_of
    ser = [series_of(v, w.p) for v in outs[0]]
    mp.mp.dps = 40
    p = m.dof
    rng = np.random.default_rng(4)
    for _ in range(1):
        z = rng.uniform(bnd.lo[H.dep], bnd.hi[H.dep])
        ub = H.refine(z[None], z[None])[0][0]
        q = bnd.full_q(H.dep, z)
        Mm = mp.matrix(p, p)
        for i in range(p):
            for j in range(p):
                v = mp.mpf(0)
                for (a, _), (re, im) in ser[i + p * j].items():
                    th = sum(mp.mpf(float(x)) * int(k) for x, k in zip(q, a))
                    v += mp.mpf(int(re.p)) / int(re.q) * mp.cos(th) - mp.mpf(int(im.p)) / int(im.q) * mp.sin(th)
                Mm[i, j] = v
        lam = max(mp.eigsy(Mm)[0])
        assert ub >= lam and (ub - lam) / lam < 1e-5          # the dropped terms (1e-6 of Σ|w|) are a radius


def test_removing_the_tail_makes_bounds_fail():
    """The sampling tests have teeth: with the tail bound (the orders beyond K) set to 0, a bound on a
    large box of a high-frequency entry falls below sampled values."""
    rng = np.random.default_rng(12)
    H = TrigMatrix(1, _random_entries(rng, 1, 2, 8, 3), 2, dep=[0, 1], drop=0.0, order=2)
    lo, hi = _boxes(rng, np.full(2, -3.0), np.full(2, 3.0), 12, 1.5)
    X = H.expansion
    real_tail = X.tail
    X.tail = lambda sig, eps: 0.0 * real_tail(sig, eps)
    try:
        ub = H.refine(lo, hi)[0]
    finally:
        X.tail = real_tail
    below = 0
    for b in range(len(lo)):
        worst = _worst(lambda z: H.value(z[None])[0, 0, 0], lo[b], hi[b], rng, n=150)
        below += worst > ub[b]
    assert below > 0
    ub = H.refine(lo, hi)[0]
    assert all(_worst(lambda z: H.value(z[None])[0, 0, 0], lo[b], hi[b], rng, n=150) <= ub[b] for b in range(len(lo)))


# -- k_C from the Christoffel tensor ------------------------------------------------------------------------
def _unfolding_at(m, bnd, fCj, q):
    p = m.dof
    J = np.array(fCj(q), float)
    Cj = np.stack([J[:, j].reshape(p, p, order="F") for j in range(p)])     # Cj[j][i, k] = c_ijk
    return np.linalg.svd(np.transpose(Cj, (1, 0, 2)).reshape(p * p, p), compute_uv=False)[0] ** 2


def _tensor_checks(m, bnd, boxes: int):
    H = bnd.trig.matrix("k_M")
    ch, delta = bnd.christoffel()
    assert ch is not None and delta < 1e-12
    fCj = ca.Function("Cj", [m.q_sx], [ca.densify(ca.jacobian(ca.vec(bnd.C), m.dq_sx))])
    rng = np.random.default_rng(6)
    lo0, hi0 = bnd.lo[H.dep], bnd.hi[H.dep]
    z = rng.uniform(lo0, hi0, (3, H.nz))
    _, T, _, _ = ch.local(z, z)
    p = m.dof
    index = {ijk: n for n, ijk in enumerate(ch.entries)}
    rad = np.array([[[ch.drop_c[index[(i, min(j, k), max(j, k))]] for k in range(p)] for j in range(p)]
                    for i in range(p)])
    for r in range(3):
        J = np.array(fCj(bnd.full_q(H.dep, z[r])), float)
        Tc = np.transpose(np.stack([J[:, j].reshape(p, p, order="F") for j in range(p)]), (1, 0, 2))
        # M's dropped terms (1e-6 of Σ|w|) are the proven radius drop_c of each entry; CasADi's floats add 1e-12
        assert np.all(np.abs(T[r] - Tc) <= rad + 1e-12 * max(1.0, np.abs(Tc).max()))
    lo, hi = _boxes(rng, lo0, hi0, boxes, 0.25)
    ub = ch.bound(lo, hi)[0]
    for b in range(len(lo)):
        worst = _worst(lambda x: _unfolding_at(m, bnd, fCj, bnd.full_q(H.dep, x)), lo[b], hi[b], rng, n=60)
        assert worst <= ub[b]
    # the unfolding bounds the tensor norm (what k_C is) at the centres
    tn, _, _ = tensor_norm_batch(T)
    assert np.all(tn ** 2 <= np.linalg.svd(T.reshape(3, p * p, p), compute_uv=False)[:, 0] ** 2 * (1 + 1e-12))


def test_christoffel_tensor_and_its_bounds_on_the_panda(panda):
    _tensor_checks(*panda, boxes=3)


def test_christoffel_tensor_and_its_bounds_on_a_random_7_joint_chain(chains):
    _tensor_checks(*chains[0], boxes=2)


@pytest.mark.slow
@pytest.mark.parametrize("seed,oblique", [(3, False), (5, False), (3, True)])
def test_christoffel_and_M_bounds_on_more_random_7_joint_chains(tmp_path_factory, seed, oblique):
    m, bnd = _chain(tmp_path_factory, seed, oblique)
    _tensor_checks(m, bnd, boxes=4)
    H = bnd.trig.matrix("k_M")
    rng = np.random.default_rng(seed)
    lo, hi = _boxes(rng, bnd.lo[H.dep], bnd.hi[H.dep], 4, 0.4)
    ub = H.refine(lo, hi)[0]
    for b in range(len(lo)):
        assert _worst(lambda z: np.linalg.eigvalsh(m.M(bnd.full_q(H.dep, z)))[-1], lo[b], hi[b], rng, n=150) <= ub[b]


@pytest.mark.parametrize("which", ["panda", "chain"])
def test_the_coefficient_bound_of_k_C_contains_the_unfolding_maximised(panda, chains, which):
    """Christoffel.coefficient_bound() >= the unfolding's maximum (>= k_C²) found by sampling q over the whole range
    and polishing with Nelder–Mead, C from CasADi (not from M's series)."""
    m, bnd = panda if which == "panda" else chains[0]
    ch, _ = bnd.christoffel()
    H = bnd.trig.matrix("k_M")
    fCj = ca.Function("Cj", [m.q_sx], [ca.densify(ca.jacobian(ca.vec(bnd.C), m.dq_sx))])
    worst = _worst(lambda z: _unfolding_at(m, bnd, fCj, bnd.full_q(H.dep, z)), bnd.lo[H.dep], bnd.hi[H.dep],
                   np.random.default_rng(11), n=150)
    cap = ch.coefficient_bound()
    assert math.sqrt(worst) <= cap
    if which == "panda":
        assert cap < 13.0                      # 12.71: below the 33.7 its Christoffel search reaches in 60 s


def test_the_coefficient_bound_of_k_C_by_hand_on_the_two_link_arm():
    """Two-link arm: C = b sin q2 [[-q̇2, -(q̇1 + q̇2)], [q̇1, 0]], so the slices of |c|'s coefficient sums are
    A_1 = b [[0, 1], [1, 0]] and A_2 = b [[1, 1], [0, 0]], Σ_j A_jᵀA_j = b² [[2, 1], [1, 2]] and the bound is √3 b.
    (c_212 = ½(∂_2 M_12 + ∂_1 M_22 − ∂_2 M_12) = 0: summing |.| over the three parts instead of per frequency
    would give b there, and √5 b.)"""
    m = elgen.load_spec(SPECS / "paper" / "sim2_directed.toml").agent
    bnd = AgentBounds(m, m.distinct_param_rows[0])
    ch, delta = bnd.christoffel()
    assert delta == 0.0
    b = abs(float(np.array(ca.Function("C", [m.q_sx, m.dq_sx], [bnd.C])([0.0, math.pi / 2], [0.0, 1.0]))[0, 0]))
    assert math.isclose(ch.coefficient_bound(), math.sqrt(3) * b, rel_tol=1e-9)
    assert ch.coefficient_bound() >= math.sqrt(3) * b


def test_removing_a_part_of_c_makes_the_coefficient_bound_fail(monkeypatch):
    """On the two-link arm the coefficient bound equals the unfolding's maximum (at q2 = π/2, |C_j| = A_j), so
    dropping the −½ ∂_i M_jk part of c = ½(∂_k M_ij + ∂_j M_ik − ∂_i M_jk) must put it below that maximum."""
    from elgen.proof import christoffel
    m = elgen.load_spec(SPECS / "paper" / "sim2_directed.toml").agent
    bnd = AgentBounds(m, m.distinct_param_rows[0])
    ch, _ = bnd.christoffel()
    H = bnd.trig.matrix("k_M")
    fCj = ca.Function("Cj", [m.q_sx], [ca.densify(ca.jacobian(ca.vec(bnd.C), m.dq_sx))])
    worst = _worst(lambda z: _unfolding_at(m, bnd, fCj, bnd.full_q(H.dep, z)), bnd.lo[H.dep], bnd.hi[H.dep],
                   np.random.default_rng(12), n=100)
    assert math.sqrt(worst) <= ch.coefficient_bound()
    real = christoffel.contributions
    monkeypatch.setattr(christoffel, "contributions", lambda i, j, k: real(i, j, k)[:2])
    assert ch.coefficient_bound() < math.sqrt(worst)


def test_removing_the_tensor_tail_makes_its_bounds_fail(panda):
    m, bnd = panda
    ch, _ = bnd.christoffel()
    H = bnd.trig.matrix("k_M")
    fCj = ca.Function("Cj", [m.q_sx], [ca.densify(ca.jacobian(ca.vec(bnd.C), m.dq_sx))])
    rng = np.random.default_rng(8)
    lo, hi = _boxes(rng, bnd.lo[H.dep], bnd.hi[H.dep], 6, 0.35)
    real = ch.pat_w
    ch.pat_w = 0 * real
    real_nat = ch.nat0
    ch.nat0 = 0 * real_nat                                 # the natural form would otherwise cover it on big boxes
    try:
        ub = ch.bound(lo, hi)[0]
    finally:
        ch.pat_w, ch.nat0 = real, real_nat
    below = sum(_worst(lambda x: _unfolding_at(m, bnd, fCj, bnd.full_q(H.dep, x)), lo[b], hi[b], rng, n=40) > ub[b]
                for b in range(len(lo)))
    assert below > 0


def test_a_c_that_is_not_christoffel_is_measured():
    """C = Christoffel + 0.25·[[0, q̇2], [0, 0]] sin q2: the defect is found (and is >= the added term's size)."""
    q, dq = ca.SX.sym("q", 2), ca.SX.sym("dq", 2)
    M = ca.vertcat(ca.horzcat(3 + 2 * ca.cos(q[1]), 1 + ca.cos(q[1])), ca.horzcat(1 + ca.cos(q[1]), 1))
    Mdq = ca.mtimes(M, dq)
    J = ca.jacobian(Mdq, q)
    C = 0.5 * (ca.jtimes(M, q, dq) + J - J.T)
    wk, outs = laurent_outputs(ca.Function("MC", [q, dq], [ca.vec(M), ca.vec(C)]), 0, (1,))
    assert christoffel_defect(wk, outs[0], outs[1]) == 0.0
    C2 = C + ca.vertcat(ca.horzcat(0, 0.25 * ca.sin(q[1]) * dq[1]), ca.horzcat(0, 0))
    wk, outs = laurent_outputs(ca.Function("MC", [q, dq], [ca.vec(M), ca.densify(ca.vec(C2))]), 0, (1,))
    assert christoffel_defect(wk, outs[0], outs[1]) >= 0.25


# -- the search ------------------------------------------------------------------------------------------------
class _Closed:
    """2 + cos z1 − ½ cos(z1 + 2 z2), maximum 3.5."""
    def __init__(self):
        h = {(0, 0): (fmpq(2), fmpq(0)), (1, 0): (fmpq(1, 2), fmpq(0)), (-1, 0): (fmpq(1, 2), fmpq(0)),
             (1, 2): (fmpq(-1, 4), fmpq(0)), (-1, -2): (fmpq(-1, 4), fmpq(0))}
        self.H = TrigMatrix(1, {(0, 0): h}, 2)
        self.lo, self.hi = np.full(2, -math.pi), np.full(2, math.pi)

    def bound_batch(self, lo, hi):
        return self.H.bound(lo, hi)


def test_two_processes_prove_the_same_maximum(monkeypatch):
    import elgen.proof.branch_bound as bb
    monkeypatch.setattr(bb, "POOL_AFTER", 0)                 # the workers from the first round
    one = maximise_batched(_Closed(), budget=20, rel_tol=1e-6, jobs=1)
    two = maximise_batched(_Closed(), budget=20, rel_tol=1e-6, jobs=2)
    for res in (one, two):
        assert res.status == "converged" and res.attained <= 3.5 + 1e-15 <= res.proven <= 3.5 * (1 + 1.1e-6)
        assert res.peak_mb > 0 and res.open_max >= 1
    assert two.jobs == 2


def test_a_failing_worker_is_reported(monkeypatch):
    import os

    import elgen.proof.branch_bound as bb
    monkeypatch.setattr(bb, "POOL_AFTER", 0)
    parent = os.getpid()

    class Broken(_Closed):
        def bound_batch(self, lo, hi):
            if os.getpid() != parent:
                raise ValueError("bad box")
            return super().bound_batch(lo, hi)
    with pytest.raises(RuntimeError, match="bad box"):
        maximise_batched(Broken(), budget=5, rel_tol=1e-6, jobs=2)


def test_too_many_open_boxes_end_the_search_with_a_proven_bound():
    res = maximise_batched(_Closed(), budget=20, rel_tol=1e-12, abs_tol=0.0, max_open=5, batch=4)
    assert res.status == "memory" and res.proven >= 3.5
