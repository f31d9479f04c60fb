"""k_M and k_m of revolute chains by a quadratic storage of the kinetic energy (elgen.proof.storage): the
certificate's M against the model's, proven bounds never beyond sampled and optimised values (the Panda,
random 7-joint chains), the 1-D check against a hand-made trigonometric polynomial whose remainder decides,
and perturbed storages that must fail."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from flint import arb, arb_mat

import elgen
from elgen.model.properties import estimate_bounds
from elgen.proof import prove_spec_bounds
from elgen.proof.model_bounds import AgentBounds, _storage_bound
from elgen.proof.storage import ChainStorage, chain_storage, interval_positive

from conftest import SPECS
from test_proof_expand import _chain_urdf, _worst
from urdf_cases import urdf_spec


def _storage(spec):
    m = spec.agent
    b = AgentBounds(m, m.distinct_param_rows[0])
    return m, b, chain_storage(spec)(b.params, b.lo, b.hi)


@pytest.fixture(scope="module")
def panda():
    spec = elgen.load_spec(SPECS / "examples" / "panda_constant_gain.toml")
    m, b, cs = _storage(spec)
    return spec, m, b, cs, cs.prove("upper"), cs.prove("lower")


def _extreme(f, lo, hi, rng, n=300):
    """max of f on the box: samples and every corner in q_2..q_p, then Nelder–Mead from the three best."""
    corners = np.array(list(itertools.product(*[(a, b) for a, b in zip(lo[1:], hi[1:])])))
    return _worst(f, lo, hi, rng, n=n, extra=np.c_[np.full(len(corners), 0.5 * (lo[0] + hi[0])), corners],
                  starts=3, maxiter=600)


def _check_chain(m, b, cs, up, low, rng, gap):
    for q in rng.uniform(b.lo, b.hi, (10, b.p)):               # the certificate is about the model's M
        assert np.allclose(cs.M(q), m.M(q, b.params), rtol=0, atol=1e-12 * np.abs(m.M(q, b.params)).max())
    assert up.ok and low.ok
    lam_max = _extreme(lambda q: float(np.linalg.eigvalsh(m.M(q, b.params))[-1]), b.lo, b.hi, rng)
    lam_min = -_extreme(lambda q: -float(np.linalg.eigvalsh(m.M(q, b.params))[0]), b.lo, b.hi, rng)
    w_max, q_max = cs.witness(up)
    w_min, q_min = cs.witness(low)
    assert w_max == pytest.approx(float(np.linalg.eigvalsh(m.M(q_max, b.params))[-1]), rel=1e-12)
    assert w_min == pytest.approx(float(np.linalg.eigvalsh(m.M(q_min, b.params))[0]), rel=1e-12)
    lam_max, lam_min = max(lam_max, w_max), min(lam_min, w_min)
    assert up.proven >= lam_max and low.proven <= lam_min
    assert (up.proven - lam_max) / lam_max <= gap and (lam_min - low.proven) / lam_min <= gap
    return lam_max, lam_min


def test_panda_bounds_contain_sampled_extremes_and_are_within_the_target(panda):
    spec, m, b, cs, up, low = panda
    lam_max, lam_min = _check_chain(m, b, cs, up, low, np.random.default_rng(3), gap=0.02)   # issue 23: 2 %
    assert (up.proven - lam_max) / lam_max < 2e-3            # measured 4–6e-4
    assert lam_max == pytest.approx(3.975569, abs=1e-4)      # elgen check's optimiser reaches about the same maximum


@pytest.mark.slow
@pytest.mark.parametrize("seed, oblique", [(8, False), (21, True)])
def test_random_7_joint_chains(tmp_path, seed, oblique):
    """Not always as tight as the Panda: seed 8's λ_max bound is 10.906 where differential evolution finds
    10.477 (4 %; the samples here reach 10.14); seed 21 (oblique axes): 12.1828 against 12.1779."""
    path = tmp_path / "random7.urdf"
    path.write_text(_chain_urdf(np.random.default_rng(seed), oblique=oblique))
    spec = urdf_spec(path, gravity=0.0, base="l0", tip="l7")
    m, b, cs = _storage(spec)
    _check_chain(m, b, cs, cs.prove("upper"), cs.prove("lower"), np.random.default_rng(seed), gap=0.1)


def test_one_joint_by_hand():
    """One revolute joint about z: M = I_zz + armature, a constant; the bound is that number, both ways."""
    class B:
        kind, R0, p0, axis = "revolute", np.eye(3), np.zeros(3), np.array([0.0, 0.0, 1.0])
    class Chain:
        dof, bodies = 1, (B(),)
    row = np.array([2.0, 0.1, 0.2, 0.0, 0.5, 0.0, 0.4, 0.0, 0.0, 0.3, 0.05])   # π, then the armature
    cs = ChainStorage(Chain(), row, True, np.array([-1.0]), np.array([1.0]))
    assert cs.prove("upper").proven == pytest.approx(0.35, abs=1e-15)
    assert cs.prove("lower").proven == pytest.approx(0.35, abs=1e-15)
    assert cs.M(np.zeros(1))[0, 0] == pytest.approx(0.35)


def _scalar(kappa: float):
    """L(θ) = κ − 2 sin θ + sin 2θ = κ − 2 sin θ (1 − cos θ) as a 1 x 1 polynomial (F0, F1, G1, F2, G2)."""
    one = lambda v: arb_mat([[arb(v)]])
    return one(kappa), one(0.0), one(-2.0), one(0.0), one(1.0)


def test_the_remainder_decides_on_a_hand_made_polynomial():
    """About 0 the affine part is the constant κ (its u- and e-coefficients vanish), the rest is −2ue: on [−½, ½]
    the minimum is κ − 2 sin ½ (1 − cos ½) = κ − 0.1174. κ = 0.05 is negative at ½ and must fail; dropping the
    remainder would pass it. κ = 0.2 is positive, and the remainder (exactly that −2ue) still lets it pass."""
    lo = 0.05 - 2 * math.sin(0.5) * (1 - math.cos(0.5))
    assert lo < 0
    assert not interval_positive(_scalar(0.05), -0.5, 0.5)
    assert interval_positive(_scalar(0.05), -0.5, 0.5, remainder=False)      # what a missing remainder would say
    assert interval_positive(_scalar(0.2), -0.5, 0.5)


def test_the_interval_check_never_accepts_a_negative_sample():
    rng = np.random.default_rng(5)
    negative = accepted = 0
    for _ in range(200):
        A = [rng.normal(size=(4, 4)) for _ in range(5)]
        F = [arb_mat((0.5 * (X + X.T)).tolist()) for X in A]
        F[0] = F[0] + arb_mat((rng.uniform(2, 6) * np.eye(4)).tolist())
        Fn = [np.array([[float(X[i, j].mid()) for j in range(4)] for i in range(4)]) for X in F]
        a = rng.uniform(-3, 3)
        b = a + rng.uniform(0.01, 1.5)
        th = np.linspace(a, b, 400)
        L = (Fn[0][None] + Fn[1][None] * np.cos(th)[:, None, None] + Fn[2][None] * np.sin(th)[:, None, None]
             + Fn[3][None] * np.cos(2 * th)[:, None, None] + Fn[4][None] * np.sin(2 * th)[:, None, None])
        low = np.linalg.eigvalsh(L)[:, 0].min()
        if low < 0:
            assert not interval_positive(F, a, b)
            negative += 1
        elif low > 0.5 and b - a < 0.1:
            accepted += interval_positive(F, a, b)
    assert negative >= 10 and accepted >= 3             # both kinds occur: the test is not vacuous


def test_perturbed_storages_and_a_lower_t_fail(panda):
    spec, m, b, cs, up, low = panda
    t = arb(up.proven)
    for k in range(1, cs.n):
        assert cs._prove_stage(k, t, up.Q, 1)[0]                # the certificate itself passes, joint by joint
    for k in (1, 3, 6):
        Qp = list(up.Q)
        Qp[k] = up.Q[k] * 0.995                                 # a storage 0.5 % too small somewhere
        ok, _, where = cs._prove_stage(k, t, Qp, 1)
        lam = np.linalg.eigvalsh(cs._L(k, np.linspace(cs.lo[k], cs.hi[k], 2001), up.proven, Qp, 1))[:, 0]
        assert not ok and lam.min() < 0
    # t below the maximum attained: the base condition (t >= a_1 + s_1ᵀP_1 s_1) cannot hold with these Q
    s1 = cs.stages[0].s
    assert cs.a[0] + s1 @ (cs.Mk[0] + up.Q[1]) @ s1 > 3.975569 * (1 - 1e-4)
    # k_m: the same storage read as a lower bound is not one
    assert not all(cs._prove_stage(k, arb(low.proven), up.Q, -1)[0] for k in range(1, cs.n))


def test_a_chain_that_is_not_the_model_is_refused(panda):
    """The armature left out: the certificate's M is not the model's, and the bound is not used."""
    spec, m, b, cs, up, low = panda
    chain = spec.agent_spec.chain
    res, note = _storage_bound("k_M", b, lambda row, lo, hi: ChainStorage(chain, row, False, lo, hi), None, None)
    assert res is None and "differs" in note


def test_prismatic_chains_have_no_certificate(tmp_path):
    from urdf_cases import ZOO
    path = tmp_path / "zoo.urdf"
    path.write_text(ZOO)
    spec = urdf_spec(path, gravity=0.0, base="base_link", tip="l4")
    assert chain_storage(spec) is None
    with pytest.raises(ValueError, match="revolute"):
        n = spec.agent.dof
        ChainStorage(spec.agent_spec.chain, spec.agent.distinct_param_rows[0], False, np.zeros(n), np.ones(n))


def test_check_prove_uses_the_certificate_for_the_panda(panda):
    spec, m, *_ = panda
    est = estimate_bounds(m)
    pb = prove_spec_bounds(spec, budget=60.0, estimates=est, names=("k_m", "k_M"))
    for name in ("k_m", "k_M"):
        p = pb[name]
        assert p.method.startswith("quadratic storage") and p.status == "converged"
        assert p.gap <= 0.02 and p.boxes > 0 and p.seconds < 60
        assert p.variables == list(m.coordinates[1:])
    assert pb["k_M"].proven >= pb["k_M"].attained >= 3.975569 - 1e-6     # the witness, or elgen check's point
    q = np.asarray(pb["k_M"].point["q"])
    assert float(np.linalg.eigvalsh(m.M(q, m.distinct_param_rows[0]))[-1]) == pytest.approx(pb["k_M"].attained)
    assert pb["k_m"].proven <= pb["k_m"].attained


@pytest.mark.slow
def test_certificates_on_sub_boxes_close_a_loose_storage(tmp_path):
    """Seed 8's storage over the whole range is 4 % above the maximum (10.4768, by differential evolution);
    certificates on halves of the widest joint's range, best first, bring it down and stay above it (11 boxes reach
    10.487). The whole range's certificate is also checked against sampled values (test_random_7_joint_chains)."""
    root_max = 10.4768
    path = tmp_path / "random7.urdf"
    path.write_text(_chain_urdf(np.random.default_rng(8)))
    spec = urdf_spec(path, gravity=0.0, base="l0", tip="l7")
    m, b, cs = _storage(spec)
    root = cs.prove("upper")
    assert root.proven > root_max * 1.03                         # the loose storage this test is about
    sb, best, q, boxes = cs.prove_split("upper", budget=math.inf, tol=1e-3, max_boxes=3)
    assert boxes == 3 and sb.ok
    assert root_max <= sb.proven < root.proven - 0.2              # measured: 10.906 -> 10.655 on 3 boxes
    assert best == pytest.approx(float(np.linalg.eigvalsh(m.M(q, b.params))[-1]), rel=1e-12) and best <= sb.proven


def test_the_planar_two_link_arm_by_hand_and_on_sub_boxes():
    """M(q2) = [[a + 2b cos q2, d + b cos q2], [d + b cos q2, d]]: both extreme eigenvalues are at q2 = 0 for
    this arm (docs/proofs.md: k_m and k_M are the eigenvalues of M(0)), so the bounds are those numbers.
    Certificates on sub-boxes keep them: every leaf's bound is between the value attained and the whole range's."""
    from conftest import AGENTS
    spec = urdf_spec(AGENTS / "two_link_planar.urdf", gravity=0.0, base="base", tip="link2")
    m, b, cs = _storage(spec)
    lam_max = float(np.linalg.eigvalsh(m.M(np.zeros(2), b.params))[-1])
    lam_min = float(np.linalg.eigvalsh(m.M(np.zeros(2), b.params))[0])
    up, low = cs.prove("upper"), cs.prove("lower")
    assert lam_max <= up.proven <= lam_max * (1 + 1e-4) and lam_min * (1 - 1e-4) <= low.proven <= lam_min
    sb, best, q, boxes = cs.prove_split("upper", budget=math.inf, tol=0.0, max_boxes=3)
    assert boxes == 3 and best <= lam_max + 1e-12 and lam_max <= sb.proven <= up.proven
    assert abs(best - lam_max) < 1e-9 * lam_max                 # the witness finds q2 = 0


def test_the_ur5e_certificate_and_the_taylor_search_agree():
    """Two independent proofs of the UR5e's k_M: the storage certificate and the branch-and-bound on M's exact
    trigonometric form (prove_bounds without storage). Each proven bound is at least what the other attains, and
    both are within 2·10⁻⁴ of each other (measured 5.335611 and 5.335970)."""
    from elgen.proof import prove_bounds
    spec = elgen.load_spec(SPECS / "examples" / "ur5e_constant_gain.toml")
    m, b, cs = _storage(spec)
    up = cs.prove("upper")
    w, _ = cs.witness(up)
    search = prove_bounds(m, budget=30.0, names=("k_M",), estimates=estimate_bounds(m, starts=2))["k_M"]
    assert search.method.startswith("branch-and-bound on the exact trigonometric form")
    assert up.proven >= search.attained and search.proven >= w
    assert abs(up.proven - search.proven) <= 2e-4 * search.proven
