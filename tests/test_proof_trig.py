"""The exact trigonometric form (elgen.proof.trigpoly) and the Taylor bounds on it (elgen.proof.trig_box):
series against CasADi's floats and hand-expanded identities, non-trigonometric expressions refused,
bounds never below sampled or mpmath values, closed-form maxima reached, and the UR5e's bounds."""
from __future__ import annotations

import math

import casadi as ca
import mpmath as mp
import numpy as np
import pytest
from flint import fmpq

import elgen
from elgen.proof.branch_bound import maximise_batched
from elgen.proof.trig_box import TrigMatrix
from elgen.proof.trig_forms import TrigForms, tensor_norm
from elgen.proof.trigpoly import NotTrig, trig_outputs

from conftest import SPECS


def _eval(series: dict, q, d=None) -> complex:
    out = 0j
    for (a, e), (re, im) in series.items():
        v = (float(re) + 1j * float(im)) * np.exp(1j * np.dot(a, q))
        if e:
            v *= np.prod(np.asarray(d, float) ** np.asarray(e))
        out += v
    return out


@pytest.fixture(scope="module")
def ur5e():
    return elgen.load_spec(SPECS / "examples" / "ur5e_constant_gain.toml").agent


def _mcg(m):
    sub = (lambda e: ca.substitute(e, m.p_sx, ca.DM(m.distinct_param_rows[0]))) if m.n_params else (lambda e: e)
    return sub(m.M_sx), sub(m.C_sx), sub(m.g_sx)


def test_series_equal_casadi_on_the_ur5e(ur5e):
    m = ur5e
    M, C, _ = _mcg(m)
    sM = trig_outputs(ca.Function("M", [m.q_sx], [ca.densify(ca.vec(M))]))[0]
    sC = trig_outputs(ca.Function("C", [m.q_sx, m.dq_sx], [ca.densify(ca.vec(C))]), 0, (1,))[0]
    fM = ca.Function("Mn", [m.q_sx], [M])
    fC = ca.Function("Cn", [m.q_sx, m.dq_sx], [C])
    rng = np.random.default_rng(5)
    for _ in range(5):
        q, d = rng.uniform(-4, 4, m.dof), rng.standard_normal(m.dof)
        Mv = np.array([_eval(s, q) for s in sM]).reshape(m.dof, m.dof, order="F")
        Cv = np.array([_eval(s, q, d) for s in sC]).reshape(m.dof, m.dof, order="F")
        assert np.abs(Mv.imag).max() < 1e-14 and np.abs(Cv.imag).max() < 1e-14          # real functions
        assert np.abs(Mv.real - np.array(fM(q))).max() < 1e-13
        assert np.abs(Cv.real - np.array(fC(q, d))).max() < 1e-13
    # C is linear and homogeneous in q̇: every term has degree 1 in the q̇ variables
    assert {sum(e) for s in sC for (_, e) in s} == {1}
    # the real-function symmetry z_{−α} = conj z_α holds exactly (exact rational arithmetic)
    for s in sM:
        for (a, e), (re, im) in s.items():
            assert s[(tuple(-x for x in a), e)] == (re, -im)


def test_hand_expanded_identities():
    q = ca.SX.sym("q", 2)
    f = ca.Function("f", [q], [ca.vertcat(ca.cos(q[0]) ** 2 + ca.sin(q[0]) ** 2, ca.cos(q[0]) ** 3,
                                          ca.sin(2 * q[0] - q[1]) * 3, 0.1 * ca.cos(q[1]) / 4)])
    s1, s2, s3, s4 = trig_outputs(f)[0]
    assert s1 == {((0, 0), ()): (fmpq(1), fmpq(0))}                                  # cos² + sin² = 1 exactly
    # cos³ q = (3 cos q + cos 3q)/4: e^{±iq} with 3/8, e^{±3iq} with 1/8
    assert s2 == {((1, 0), ()): (fmpq(3, 8), fmpq(0)), ((-1, 0), ()): (fmpq(3, 8), fmpq(0)),
                  ((3, 0), ()): (fmpq(1, 8), fmpq(0)), ((-3, 0), ()): (fmpq(1, 8), fmpq(0))}
    # 3 sin(2q1 − q2) = (3/2i)(e^{iθ} − e^{−iθ}): −3/2 i at (2, −1), +3/2 i at (−2, 1)
    assert s3 == {((2, -1), ()): (fmpq(0), fmpq(-3, 2)), ((-2, 1), ()): (fmpq(0), fmpq(3, 2))}
    c = fmpq(*float(0.1).as_integer_ratio()) / 8                                   # the double 0.1, exactly
    assert s4 == {((0, 1), ()): (c, fmpq(0)), ((0, -1), ()): (c, fmpq(0))}


@pytest.mark.parametrize("expr", ["q*cos(q)", "exp(q)", "sin(q + 0.5)", "1/cos(q)", "sin(0.5*q)", "sqrt(2 + cos(q))"])
def test_non_trigonometric_expressions_are_refused(expr):
    from elgen.spec.expr import parse, to_casadi
    q = ca.SX.sym("q")
    e = to_casadi(parse(expr), {"q": q})
    with pytest.raises(NotTrig) as err:
        trig_outputs(ca.Function("f", [q], [e]))
    assert "instruction" in str(err.value) or "output" in str(err.value)


def _random_matrix(rng, n=3, nz=2, terms=6):
    entries = {}
    for j in range(n):
        for i in range(j + 1):
            s = {}
            for _ in range(terms):
                a = tuple(int(x) for x in rng.integers(-2, 3, nz))
                re, im = fmpq(int(rng.integers(-40, 41)), 16), fmpq(int(rng.integers(-40, 41)), 16)
                na = tuple(-x for x in a)
                if a == na:
                    im = fmpq(0)
                s[a] = (s.get(a, (fmpq(0), fmpq(0)))[0] + re, s.get(a, (fmpq(0), fmpq(0)))[1] + im)
                s[na] = (s[a][0], -s[a][1])
            entries[(i, j)] = s
    return entries


def test_box_bounds_are_never_below_sampled_values():
    rng = np.random.default_rng(11)
    for trial in range(8):
        n = 1 if trial < 4 else 3                       # 1 x 1: the bound is tight, so a missing term shows
        H = TrigMatrix(n, _random_matrix(rng, n=n), 2, dep=[0, 1], drop=0.0 if trial % 2 else 1e-6)
        lo = rng.uniform(-3, 2, (60, 2))
        hi = lo + rng.uniform(1e-3, 0.8 if n == 1 else 2.5, (60, 2)) ** 2
        ub, score, c, lam_c = H.bound(lo, hi)
        for b in range(60):
            z = rng.uniform(lo[b], hi[b], (300, 2))
            z[:4] = [[lo[b, 0], lo[b, 1]], [lo[b, 0], hi[b, 1]], [hi[b, 0], lo[b, 1]], [hi[b, 0], hi[b, 1]]]
            lam = np.linalg.eigvalsh(H.value(z))[:, -1]
            assert lam.max() <= ub[b]
            assert ub[b] >= lam_c[b] and np.all(score[b] >= 0)


def test_point_boxes_are_tight_and_above_the_mpmath_value(ur5e):
    """On a box of width 0 the bound is λ_max plus the rounding margins: above the 40-digit value, by
    less than 1e-10 relative."""
    M, _, _ = _mcg(ur5e)
    s = trig_outputs(ca.Function("M", [ur5e.q_sx], [ca.densify(ca.vec(M))]))[0]
    p = ur5e.dof
    H = TrigMatrix(p, {(i, j): s[i + p * j] for j in range(p) for i in range(j + 1)}, p, drop=0.0)
    mp.mp.dps = 40
    rng = np.random.default_rng(2)
    for _ in range(3):
        z = rng.uniform(-3, 3, H.nz)
        ub = H.bound(z[None], z[None])[0][0]
        q = np.zeros(p)
        q[H.dep] = z
        Mm = mp.matrix(p, p)
        for i in range(p):
            for j in range(p):
                v = mp.mpf(0)
                for (a, _), (re, im) in s[i + p * j].items():
                    th = sum(mp.mpf(float(x)) * int(k) for x, k in zip(q, a))
                    v += mp.mpf(int(re.p)) / int(re.q) * mp.cos(th) - mp.mpf(int(im.p)) / int(im.q) * mp.sin(th)
                Mm[i, j] = v
        lam = max(mp.eigsy(Mm)[0])
        assert ub >= lam and (ub - lam) / lam < 1e-10


def test_closed_form_maximum_is_reached():
    """f = 2 + cos z1 − ½ cos(z1 + 2 z2) has maximum 3.5 (z1 = 0, z1 + 2z2 = π)."""
    h = {(0, 0): (fmpq(2), fmpq(0)), (1, 0): (fmpq(1, 2), fmpq(0)), (-1, 0): (fmpq(1, 2), fmpq(0)),
         (1, 2): (fmpq(-1, 4), fmpq(0)), (-1, -2): (fmpq(-1, 4), fmpq(0))}
    H = TrigMatrix(1, {(0, 0): h}, 2)

    class P:
        lo, hi = np.full(2, -math.pi), np.full(2, math.pi)

        def bound_batch(self, lo, hi):
            return H.bound(lo, hi)
    res = maximise_batched(P(), budget=20, rel_tol=1e-6)
    assert res.status == "converged"
    assert res.attained <= 3.5 + 1e-15 and 3.5 <= res.proven <= 3.5 * (1 + 1.1e-6)


def test_unfolding_bounds_k_c_pointwise(ur5e):
    """‖C(q, d)‖ <= ‖d‖ λ_max(Σ_j C_jᵀC_j)^½ at random points, the form's matrix equals NumPy's Σ_j C_jᵀC_j,
    and the tensor norm (attained) lies between a random direction's value and the unfolding."""
    M, C, g = _mcg(ur5e)
    forms = TrigForms(M, C, g, ur5e.q_sx, ur5e.dq_sx)
    P = forms.matrix("k_C")
    Jf = ca.Function("J", [ur5e.q_sx], [ca.jacobian(ca.vec(C), ur5e.dq_sx)])
    rng = np.random.default_rng(4)
    p = ur5e.dof
    for _ in range(5):
        q = rng.uniform(-3, 3, p)
        J = np.array(Jf(q))
        Cj = np.stack([J[:, j].reshape(p, p, order="F") for j in range(p)])
        Pn = sum(c.T @ c for c in Cj)
        assert np.abs(P.value(q[P.dep])[0] - Pn).max() < 1e-6 * np.abs(Pn).max()        # terms below 1e-6 dropped
        unf = math.sqrt(np.linalg.eigvalsh(Pn)[-1])
        tn, d = tensor_norm(Cj)
        assert abs(np.linalg.norm(d) - 1) < 1e-12
        for dd in rng.standard_normal((20, p)):
            v = np.linalg.norm(np.einsum("j,jik->ik", dd, Cj), 2) / np.linalg.norm(dd)
            assert v <= tn * (1 + 1e-9) and v <= unf * (1 + 1e-12)
        assert tn <= unf * (1 + 1e-12)


def test_ur5e_k_M_to_the_issue_goal(ur5e):
    from elgen.proof import prove_bounds
    p = prove_bounds(ur5e, budget=20.0, names=("k_M",))
    b = p["k_M"]
    assert b.status == "converged" and b.gap <= 2e-4 and "trigonometric" in b.method
    rng = np.random.default_rng(8)
    worst = max(np.linalg.eigvalsh(ur5e.M(q))[-1] for q in rng.uniform(-math.pi, math.pi, (1500, ur5e.dof)))
    assert worst <= b.proven and b.attained <= b.proven


def test_high_frequencies_at_points_are_above_mpmath():
    """cos 63z at single points: the sin/cos tables of m·c must be accurate for large m (they are computed
    at 128 bits), so the bound of a width-0 box is never below the 40-digit value."""
    mp.mp.dps = 40
    h = {(63,): (fmpq(1, 2), fmpq(0)), (-63,): (fmpq(1, 2), fmpq(0)), (59,): (fmpq(1, 3), fmpq(1, 5)),
         (-59,): (fmpq(1, 3), fmpq(-1, 5))}
    H = TrigMatrix(1, {(0, 0): h}, 1, drop=0.0)
    rng = np.random.default_rng(9)
    zs = np.concatenate([[-2.469465240024761], rng.uniform(-math.pi, math.pi, 300)])
    ub = H.bound(zs[:, None], zs[:, None])[0]
    for z, u in zip(zs, ub):
        x = mp.mpf(float(z))
        exact = mp.cos(63 * x) + mp.mpf(2) / 3 * mp.cos(59 * x) - mp.mpf(2) / 5 * mp.sin(59 * x)
        assert u >= exact


def test_settled_boxes_are_dropped_but_their_bound_is_kept():
    """A search whose every box settles below best + tol ends with an empty heap and the largest settled
    bound as the proven value (never below the attained maximum)."""
    h = {(0,): (fmpq(1), fmpq(0)), (1,): (fmpq(1, 100), fmpq(0)), (-1,): (fmpq(1, 100), fmpq(0))}
    H = TrigMatrix(1, {(0, 0): h}, 1)

    class P:
        lo, hi = np.array([-math.pi]), np.array([math.pi])

        def bound_batch(self, lo, hi):
            return H.bound(lo, hi)
    res = maximise_batched(P(), budget=10, rel_tol=1e-3)
    assert res.status == "converged" and 1.02 <= res.proven <= 1.02 * (1 + 1e-3) and res.attained <= 1.02
