"""The compiled Taylor bound (elgen.proof.ckernel, csrc/trig_taylor.c) against the NumPy path it replaces:
the same centre values and bounds on the Panda's M, bounds never below sampled values refined by a local
optimiser (the Panda, a random 7-joint chain), point boxes above the 40-digit value, a removed remainder
that makes the bounds fail, and a search that proves the same maximum either way."""
from __future__ import annotations

import mpmath as mp
import numpy as np
import pytest

import elgen
from elgen.proof import ckernel
from elgen.proof.branch_bound import maximise_batched
from elgen.proof.model_bounds import AgentBounds, _TrigProblem
from elgen.proof.trig_box import TrigMatrix

from conftest import SPECS
from test_proof_expand import _boxes, _chain, _random_entries, _worst

pytestmark = pytest.mark.skipif(not ckernel.available(), reason=f"no proof kernel: {ckernel.reason()}")


@pytest.fixture(scope="module")
def panda_M():
    m = elgen.load_spec(SPECS / "examples" / "panda_constant_gain.toml").agent
    b = AgentBounds(m, m.distinct_param_rows[0])
    return b, b.trig.matrix("k_M")


def _lam(H):
    return lambda z: float(np.linalg.eigvalsh(H.value(z[None])[0])[-1])


def test_kernel_agrees_with_numpy(panda_M):
    """Centre eigenvalues to 1e-12, bounds to 1e-3 (the Collatz vector comes from another iteration), and
    the C bound is used: H._taylor goes through the kernel."""
    b, H = panda_M
    assert H.kernel is not None
    rng = np.random.default_rng(3)
    for r in (0.0, 0.05, 0.2, 0.5):
        lo, hi = _boxes(rng, b.lo[H.dep], b.hi[H.dep], 24, r)
        u1, s1, _, l1 = H._taylor_numpy(lo, hi)
        u2, s2, _, l2 = H._taylor(lo, hi)
        assert np.max(np.abs(l1 - l2)) < 1e-12 * np.abs(l1).max()
        assert np.all(np.abs(u1 - u2) <= 1e-3 * np.abs(u1) + 1e-12)
        assert np.all(s2 >= 0) and np.all(np.isfinite(s2))


def _never_below(bnd, H, rng):
    lo, hi = _boxes(rng, bnd.lo[H.dep], bnd.hi[H.dep], 5, 0.35)
    ub = H._taylor(lo, hi)[0]
    for k in range(len(lo)):
        assert _worst(_lam(H), lo[k], hi[k], rng, n=80) <= ub[k]


def test_kernel_bounds_are_never_below_sampled_values(panda_M):
    _never_below(*panda_M, np.random.default_rng(4))


@pytest.mark.slow
def test_kernel_bounds_on_random_chains_are_never_below_sampled_values(tmp_path_factory):
    rng = np.random.default_rng(5)
    for seed in (21, 22):
        _, chain = _chain(tmp_path_factory, seed)
        _never_below(chain, chain.trig.matrix("k_M"), rng)


def test_kernel_point_boxes_are_above_the_mpmath_value(panda_M):
    """On a box of width 0 the C bound is λ_max plus the rounding margins: above the 40-digit value of the
    exact series, by less than 1e-5 relative (the dropped terms, 1e-6 of Σ|w|, are a radius)."""
    b, H = panda_M
    ser = b.trig.matrix("k_M")
    mp.mp.dps = 40
    # the float series at 40 digits plus its exact coefficient errors: an enclosure of the exact value
    alpha = np.concatenate([H.alpha, H.dropped[0]])
    w = np.concatenate([H.w, H.dropped[1]])
    err = np.concatenate([H.ce, H.dropped[2]])
    ent = np.concatenate([H.ent, H.dropped[3]])
    rng = np.random.default_rng(6)
    for _ in range(2):
        z = rng.uniform(b.lo[H.dep], b.hi[H.dep])
        ub = H._taylor(z[None], z[None])[0][0]
        vals = [mp.mpf(0)] * H.ne
        rad = [mp.mpf(0)] * H.ne
        for a, wt, e_t, e in zip(alpha, w, err, ent):
            th = sum(mp.mpf(float(x)) * int(k) for x, k in zip(z, a))
            vals[e] += mp.mpf(wt.real) * mp.cos(th) - mp.mpf(wt.imag) * mp.sin(th)
            rad[e] += mp.mpf(e_t)
        Mm = mp.matrix(H.n, H.n)
        for e, (i, j) in enumerate(H.pairs):
            Mm[i, j] = Mm[j, i] = vals[e]
        lam = max(mp.eigsy(Mm)[0]) + H.n * max(rad)          # Weyl: the coefficient errors move λ by at most this
        assert ub >= lam and (ub - lam) / lam < 1e-5
    assert ser is H


def test_removing_the_remainder_makes_kernel_bounds_fail():
    """The tests have teeth: a kernel built with the third-order moments (Taylor's remainder) set to 0 gives
    bounds below sampled values of a 1 x 1 series (where the bound is tight); the real kernel does not."""
    rng = np.random.default_rng(12)
    H = TrigMatrix(1, _random_entries(rng, 1, 2, 8, 3), 2, dep=[0, 1], drop=0.0)
    real = H.mom_w[3]
    H.mom_w[3] = np.zeros_like(real)
    try:
        broken = ckernel.TaylorKernel(H)
    finally:
        H.mom_w[3] = real
    lo, hi = _boxes(rng, np.full(2, -3.0), np.full(2, 3.0), 40, 0.06)
    c = 0.5 * (lo + hi)
    r = np.nextafter(np.maximum(hi - c, c - lo), np.inf)
    ub_broken = broken.taylor(c, r)[0]
    ub = H._taylor(lo, hi)[0]
    worst = [_worst(lambda z: H.value(z[None])[0, 0, 0], lo[k], hi[k], rng, n=150) for k in range(len(lo))]
    assert sum(w > u for w, u in zip(worst, ub_broken)) > 0
    assert all(w <= u for w, u in zip(worst, ub))


def test_search_with_the_kernel_proves_what_numpy_proves(panda_M):
    """A small sub-box of the Panda's range: the same maximum proven to 1e-4 with and without the kernel."""
    b, H = panda_M
    z0 = np.array([1.56244257, -0.58568983, -0.54600001, 0.89595288, 2.10151402, 0.36030051])
    lo, hi = z0 - 0.03, z0 + 0.03
    out = []
    for use_c in (True, False):
        H.use_c = use_c
        try:
            res = maximise_batched(_TrigProblem(H, lo, hi), budget=60, rel_tol=1e-4)
        finally:
            H.use_c = True
        assert res.status == "converged"
        out.append(res)
    assert abs(out[0].proven - out[1].proven) <= 2e-4 * out[1].proven
    assert abs(out[0].attained - out[1].attained) <= 2e-4 * out[1].attained


def test_batched_split_choice_is_the_scalar_one():
    """The search picks the split coordinates of a round's boxes in one call (_split_coordinates): the same
    choice as _split_coordinate box by box, with NaN/inf scores, no positive score and unsplittable widths."""
    from elgen.proof.branch_bound import _split_coordinate, _split_coordinates
    rng = np.random.default_rng(0)
    full = np.array([1.0, 2.0, 0.0, 3.0])
    for _ in range(300):
        lo = rng.uniform(-1, 1, (6, 4))
        hi = lo + rng.choice([0.0, 1e-14, 0.1, 1.0], (6, 4))
        sc = rng.choice([0.0, -1.0, 1.0, np.nan, np.inf, 2.0], (6, 4)) * rng.uniform(0, 1, (6, 4))
        ks = _split_coordinates(lo, hi, sc, full)
        for i in range(6):
            k = _split_coordinate(lo[i], hi[i], sc[i], full)
            assert ks[i] == (-1 if k is None else k)
    assert list(_split_coordinates(np.zeros((2, 0)), np.zeros((2, 0)), np.zeros((2, 0)), np.zeros(0))) == [-1, -1]


def test_kernel_gives_no_finite_bound_on_a_nan_or_infinite_box(panda_M):
    """A NaN or infinite half-width (or centre) yields +inf, never a finite number that skipped the NaN."""
    b, H = panda_M
    z = 0.5 * (b.lo[H.dep] + b.hi[H.dep])
    c = np.stack([z, z, z])
    r = np.full((3, H.nz), 0.1)
    r[0, 2] = np.inf
    r[1, 4] = np.nan
    c[2, 1] = np.nan
    ub = H.kernel.taylor(c, r)[0]
    assert np.all(ub == np.inf)
