"""Proven bounds k_m, k_M, k_C, k_g (elgen.proof.prove_bounds): the paper's two-link arm against closed
forms computed with mpmath, never a bound violated by a sampled point (random two-link models, the
UR5e against an independent random search), division by balls containing 0, periodic coordinates."""
from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import elgen
from elgen.model.properties import estimate_bounds
from elgen.proof import ProofError, prove_bounds
from elgen.proof.periodic import periodic_inputs

from conftest import PAPER, SPECS, write_spec

mp.mp.dps = 40


def two_link_closed_forms(m1=1.0, m2=2.0, d1=1.5, d2=1.0):
    """k_m, k_M, k_C of the paper's two-link arm. M(q2) = [[a + 2b cos q2, c + b cos q2], [c + b cos q2, c]]
    with a = (m1+m2)d1² + m2 d2², b = m2 d1 d2, c = m2 d2²; its eigenvalues are monotone in cos q2, so
    k_m, k_M are at q2 = 0. C(q, d) = b sin q2 [[−d2, −(d1 + d2)], [d1, 0]] (Christoffel), so
    k_C = b max_φ σ_max(N(φ)) with N = [[−sin φ, −(cos φ + sin φ)], [cos φ, 0]]."""
    a, b, c = (m1 + m2) * d1**2 + m2 * d2**2, m2 * d1 * d2, m2 * d2**2
    a, b, c = mp.mpf(a), mp.mpf(b), mp.mpf(c)

    def eig(cq):
        p, r, s = a + 2 * b * cq, c + b * cq, c
        mid, rad = (p + s) / 2, mp.sqrt(((p - s) / 2) ** 2 + r**2)
        return mid - rad, mid + rad
    lo = min(eig(mp.mpf(1))[0], eig(mp.mpf(-1))[0])
    hi = max(eig(mp.mpf(1))[1], eig(mp.mpf(-1))[1])

    def sigma(phi):
        d1_, d2_ = mp.cos(phi), mp.sin(phi)
        fro = d2_**2 + (d1_ + d2_) ** 2 + d1_**2
        det = d1_ * (d1_ + d2_)
        return mp.sqrt((fro + mp.sqrt(fro**2 - 4 * det**2)) / 2)
    grid = [mp.pi * k / 2000 for k in range(2001)]
    k0 = max(range(len(grid)), key=lambda k: sigma(grid[k]))
    phi = mp.findroot(lambda t: mp.diff(sigma, t), grid[k0])
    return lo, hi, b * sigma(phi)


@pytest.fixture(scope="module")
def two_link():
    return elgen.load_spec(PAPER / "sim2_directed.toml").agent


@pytest.fixture(scope="module")
def two_link_proofs(two_link):
    return prove_bounds(two_link, budget=60, estimates=estimate_bounds(two_link))


def test_two_link_closed_forms(two_link_proofs):
    km, kM, kC = two_link_closed_forms()
    assert float(km) == pytest.approx(0.2731098, rel=1e-6) and float(kM) == pytest.approx(16.47689, rel=1e-6)
    assert float(kC) == pytest.approx(4.933472, rel=1e-6)
    p = two_link_proofs
    # the targets, and the enclosures contain the exact values (proven ends rigorously; the
    # attained ends are floating-point values at points, to rounding)
    r = 1 + 1e-14
    assert 0.999 * 0.2731098 <= p["k_m"].proven <= km <= p["k_m"].attained * r
    assert p["k_M"].attained <= kM * r and kM <= p["k_M"].proven <= 1.001 * 16.47689
    assert p["k_C"].attained <= kC * r and kC <= p["k_C"].proven <= 1.001 * 4.933472
    assert p["k_g"].proven == 0.0                     # Simulation 2: g0 = 0
    for b in p.values():
        assert b.status == "converged" and b.gap <= 1e-4


def test_periodic_coordinates_are_found(two_link):
    import casadi as ca
    m = two_link
    f = ca.Function("f", [m.q_sx, m.dq_sx, m.p_sx], [ca.vec(m.M_sx), ca.vec(m.C_sx), m.g_sx])
    assert periodic_inputs(f) == [True, True]
    q = ca.SX.sym("q", 3)
    g = ca.Function("g", [q], [ca.vertcat(ca.sin(q[0] + 2 * q[1]), q[2] * ca.cos(q[0]), ca.cos(0.5 * q[1]))])
    assert periodic_inputs(g) == [True, False, False]


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(m1=st.floats(0.2, 5.0), m2=st.floats(0.2, 5.0), d1=st.floats(0.2, 2.0), d2=st.floats(0.2, 2.0),
       lo=st.floats(-3.0, 0.0), width=st.floats(0.3, 3.0))
def test_no_sampled_point_violates_a_proven_bound(tmp_path_factory, m1, m2, d1, d2, lo, width):
    """Random two-link arms on random boxes of q2 (not periodic there: the range is a part of a turn)."""
    text = (PAPER.parent / "agents" / "two_link.toml").read_text().split("[range]")[0]
    text += f"[range]\nq = [[-1.0, 1.0], [{lo}, {lo + width}]]\n"
    text = text.replace("m1 = 1.0, m2 = 2.0, d1 = 1.5, d2 = 1.0, g0 = 9.8",
                        f"m1 = {m1}, m2 = {m2}, d1 = {d1}, d2 = {d2}, g0 = 9.8")
    d = tmp_path_factory.mktemp("agent")
    (d / "agent.toml").write_text(text)
    spec = elgen.load_spec(write_spec(d, 'agent = "agent.toml"\n[network]\nedges = [[1, 0, 1.0]]\n'))
    m = spec.agent
    p = prove_bounds(m, budget=4.0)
    rng = np.random.default_rng(0)
    Q = rng.uniform(m.range_q[:, 0], m.range_q[:, 1], (400, 2))
    Q[:8] = [[a, b] for a in m.range_q[0] for b in (*m.range_q[1], lo + width / 3, lo + width / 2)]
    D = rng.standard_normal((400, 2))
    tol = 1e-12
    for q, dd in zip(Q, D):
        lam = np.linalg.eigvalsh(m.M(q))
        assert p["k_m"].proven <= lam[0] * (1 + tol) and lam[-1] <= p["k_M"].proven * (1 + tol)
        assert np.linalg.norm(m.C(q, dd), 2) <= p["k_C"].proven * np.linalg.norm(dd) * (1 + tol)
        assert np.linalg.norm(m.g(q)) <= p["k_g"].proven * (1 + tol)
    for b in p.values():
        lo_, hi_ = (b.proven, b.attained) if b.sense == "lower" else (b.attained, b.proven)
        assert lo_ <= hi_


def _random_search(m, n=2500, seed=7):
    """Independent of elgen.proof and of the IPOPT estimates: plain sampling plus coordinate-wise polish."""
    rng = np.random.default_rng(seed)
    lo, hi = m.range_q[:, 0], m.range_q[:, 1]
    Q = rng.uniform(lo, hi, (n, m.dof))
    D = rng.standard_normal((n, m.dof))
    lam = np.array([np.linalg.eigvalsh(m.M(q))[[0, -1]] for q in Q])
    kc = np.array([np.linalg.norm(m.C(q, d), 2) / np.linalg.norm(d) for q, d in zip(Q, D)])
    return lam[:, 0].min(), lam[:, 1].max(), kc.max()


def test_ur5e_proven_bounds_contain_an_independent_random_search():
    m = elgen.load_spec(SPECS / "examples" / "ur5e_constant_gain.toml").agent
    p = prove_bounds(m, budget=10.0, estimates=estimate_bounds(m, starts=2))
    km, kM, kC = _random_search(m)
    assert p["k_m"].proven <= km and kM <= p["k_M"].proven and kC <= p["k_C"].proven
    assert p["k_g"].proven == 0.0                             # gravity = 0 in this spec
    for name in ("k_m", "k_M", "k_C"):
        b = p[name]
        assert math.isfinite(b.proven) and b.boxes >= 1          # a loaded machine may leave k_C only its first box
        assert b.gap == pytest.approx(abs(b.proven - b.attained) / abs(b.attained))
    # the optimiser's estimates are attained values: inside the enclosures as well
    assert p["k_m"].proven <= p["k_m"].attained <= km + 1e-12
    assert kM <= p["k_M"].attained + 1e-12 <= p["k_M"].proven + 1e-12


AGENT_DIV = """
name = "{name}"
[agent]
coordinates = ["q"]
inertia = [["{m}"]]
[agent.range]
q = [[-3.0, 3.0]]
[network]
edges = [[1, 0, 1.0]]
"""


def test_division_by_a_ball_containing_zero_is_subdivided(tmp_path):
    """4(cos² + sin²) − 2 is 2 everywhere, but on wide boxes its enclosure contains 0: those boxes are
    split until the division is enclosed, and the bound is exact."""
    m = elgen.load_spec(write_spec(tmp_path, AGENT_DIV.format(name="div", m="1 + 1/(4*(cos(q)^2 + sin(q)^2) - 2)"))).agent
    p = prove_bounds(m, budget=10.0, names=("k_m", "k_M"))
    assert p["k_m"].proven == pytest.approx(1.5, rel=2e-4) and p["k_M"].proven == pytest.approx(1.5, rel=2e-4)
    assert p["k_m"].proven <= 1.5 <= p["k_M"].proven
    assert p["k_m"].boxes > 1 and p["k_m"].status == "converged"


def test_a_singular_expression_is_never_given_a_finite_bound(tmp_path):
    """1/(q − 0.3)² is unbounded near q = 0.3: the proven k_M stays +inf (the budget is spent splitting
    the boxes around the pole), never a finite value."""
    m = elgen.load_spec(write_spec(tmp_path, AGENT_DIV.format(name="sing", m="1 + 1/((q - 0.3)^2)"))).agent
    p = prove_bounds(m, budget=1.0, names=("k_M",))
    assert p["k_M"].proven == math.inf and p["k_M"].status in ("budget", "unresolved")
    assert p["k_M"].attained > 1e6 and p["k_M"].boxes > 10


def test_bad_budget_and_unbounded_range(tmp_path):
    m = elgen.load_spec(write_spec(tmp_path, AGENT_DIV.format(name="ok", m="2 + q^2"))).agent
    for b in (0, -1.0, math.nan, math.inf):
        with pytest.raises(ProofError):
            prove_bounds(m, budget=b)
    text = AGENT_DIV.format(name="free", m="2 + q^2").replace("[agent.range]\nq = [[-3.0, 3.0]]\n", "")
    m = elgen.load_spec(write_spec(tmp_path, text, "free.toml")).agent
    with pytest.raises(ProofError) as e:
        prove_bounds(m, budget=1.0)
    assert e.value.key == "agent.range.q" and "'q'" in str(e.value) and "not periodic" in str(e.value)


def test_structural_k_m_of_urdf_arms():
    """M(q) ⪰ diag(armature) for a URDF chain with physically consistent bodies: k_m >= 0.1 for the UR5e and
    Panda examples (sampled λ_min never below it), and an inconsistent body is refused."""
    from elgen.proof.spectral import positive_definite
    from elgen.proof.structure import armature_floor, spatial_inertia
    for name in ("ur5e_constant_gain", "panda_constant_gain"):
        spec = elgen.load_spec(SPECS / "examples" / f"{name}.toml")
        floor, why = armature_floor(spec)
        assert floor == 0.1 and "armature" in why
        m = spec.agent
        rng = np.random.default_rng(3)
        for q in rng.uniform(m.range_q[:, 0], m.range_q[:, 1], (200, m.dof)):
            M = m.M(q)
            assert np.linalg.eigvalsh(M)[0] >= 0.1 - 1e-12
            assert np.linalg.eigvalsh(M - 0.1 * np.eye(m.dof))[0] >= -1e-12
    assert armature_floor(elgen.load_spec(PAPER / "sim2_directed.toml")) is None      # not a URDF agent
    ok = np.array([2.0, 0.1, 0.0, 0.2, 0.05, 0.0, 0.06, 0.0, 0.0, 0.04])
    bad = ok.copy()
    bad[4] = 0.01              # Ixx about the origin below m (c_y² + c_z²) = 0.02: I about the centre of mass < 0
    assert positive_definite(spatial_inertia(ok)) and not positive_definite(spatial_inertia(bad))
