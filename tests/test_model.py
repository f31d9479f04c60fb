"""AgentModel against the paper's closed forms (Section VI), the Lagrangian route, P1–P6."""
from __future__ import annotations

import numpy as np
import pytest

import elgen
from elgen.cli import main
from elgen.model.properties import check_properties, estimate_bounds

from conftest import AGENTS

M1, M2, D1, D2, G = 1.0, 2.0, 1.5, 1.0, 9.8


def spec_for(tmp_path, agent_file: str, extra: str = ""):
    p = tmp_path / "s.toml"
    p.write_text(f'agent = "{AGENTS / agent_file}"\n{extra}\n[network]\nedges = [[1, 0, 1], [2, 1, 1]]\n')
    return elgen.load_spec(p)


# ---- the paper's printed formulas (Section VI), written independently in NumPy ---------------------
def paper_M(q):
    c2 = np.cos(q[1])
    return np.array([[(M1 + M2) * D1**2 + M2 * D2**2 + 2 * M2 * D1 * D2 * c2, M2 * (D2**2 + D1 * D2 * c2)],
                     [M2 * (D2**2 + D1 * D2 * c2), M2 * D2**2]])


def paper_C(q, dq):
    h = M2 * D1 * D2 * np.sin(q[1])
    return np.array([[-h * dq[1], -h * dq[1] - h * dq[0]], [h * dq[0], 0.0]])


def paper_g(q):
    return np.array([(M1 + M2) * G * D1 * np.sin(q[0]) + M2 * G * D2 * np.sin(q[0] + q[1]),
                     M2 * G * D2 * np.sin(q[0] + q[1])])


def paper_theta():
    return np.array([(M1 + M2) * D1**2 + M2 * D2**2, M2 * D1 * D2, M2 * D2**2, (M1 + M2) * G * D1, M2 * G * D2])


def paper_Y(q, dq, x, y):
    s2, c2 = np.sin(q[1]), np.cos(q[1])
    s12 = np.sin(q[0] + q[1])
    YT = np.array([
        [x[0], 0.0],
        [2 * x[0] * c2 + x[1] * c2 - y[0] * s2 * dq[1] - y[1] * s2 * dq[1] - y[1] * s2 * dq[0],
         x[0] * c2 + y[0] * s2 * dq[0]],
        [x[1], x[0] + x[1]],
        [np.sin(q[0]), 0.0],
        [s12, s12],
    ])
    return YT.T


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    d = tmp_path_factory.mktemp("models")
    return {f: spec_for(d, f + ".toml").agent for f in ("two_link", "two_link_lagrangian", "one_link",
                                                          "three_link_planar")}


def random_states(rng, n=50, p=2):
    for _ in range(n):
        yield (rng.uniform(-np.pi, np.pi, p), rng.normal(size=p) * 2, rng.normal(size=p), rng.normal(size=p))


@pytest.mark.parametrize("name", ["two_link", "two_link_lagrangian"])
def test_two_link_matches_paper_closed_forms(models, name):
    m = models[name]
    rng = np.random.default_rng(3)
    for q, dq, x, y in random_states(rng):
        np.testing.assert_allclose(m.M(q), paper_M(q), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(m.C(q, dq), paper_C(q, dq), rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(m.g(q), paper_g(q), rtol=1e-13, atol=1e-12)
        h = paper_M(q) @ x + paper_C(q, dq) @ y + paper_g(q)
        np.testing.assert_allclose(m.Y(q, dq, x, y) @ m.theta, h, rtol=1e-12, atol=1e-11)


def test_paper_Y_reproduces_h_and_equals_elgen_Y(models):
    """The printed Y with the printed Theta reproduces M x + C y + g, and elgen derives exactly that Y."""
    m = models["two_link"]
    np.testing.assert_allclose(m.theta, paper_theta(), rtol=1e-14)
    rng = np.random.default_rng(4)
    for q, dq, x, y in random_states(rng):
        h = paper_M(q) @ x + paper_C(q, dq) @ y + paper_g(q)
        np.testing.assert_allclose(paper_Y(q, dq, x, y) @ paper_theta(), h, rtol=1e-12, atol=1e-11)
        np.testing.assert_allclose(m.Y(q, dq, x, y), paper_Y(q, dq, x, y), rtol=1e-13, atol=1e-13)


def test_derived_theta_spans_paper_theta(models):
    """Base parameters derived from the Lagrangian span the same space of functions of (m1, m2, d1, d2, g)."""
    m = models["two_link_lagrangian"]
    assert m.theta_source == "derived" and m.n_theta == 5
    rng = np.random.default_rng(5)
    names = m.param_names
    rows_d, rows_p = [], []
    for _ in range(40):
        v = dict(zip(names, rng.uniform(0.5, 2.0, len(names))))
        pv = np.array([v[k] for k in names])
        rows_d.append(m.theta_of(pv))
        m1, m2, d1, d2, g = (v[k] for k in ("m1", "m2", "d1", "d2", "g0"))
        rows_p.append([(m1 + m2) * d1**2 + m2 * d2**2, m2 * d1 * d2, m2 * d2**2, (m1 + m2) * g * d1, m2 * g * d2])
    D, P = np.array(rows_d), np.array(rows_p)
    # same span: Theta_derived = T Theta_paper for one invertible T (fit on samples, check it is exact)
    T, *_ = np.linalg.lstsq(P, D, rcond=None)
    np.testing.assert_allclose(P @ T, D, rtol=1e-10, atol=1e-10)
    assert abs(np.linalg.det(T)) > 1e-6
    assert np.linalg.matrix_rank(np.hstack([D, P]), tol=1e-8) == 5


def test_heterogeneous_parameters(tmp_path):
    p = tmp_path / "h.toml"
    p.write_text(f'[agent]\nfile = "{AGENTS / "two_link.toml"}"\nparameters = {{ m2 = [2.0, 3.0] }}\n'
                 '[network]\nedges = [[1, 0, 1], [2, 1, 1]]\n')
    m = elgen.load_spec(p).agent
    q = np.array([0.3, 0.4])
    assert m.M(q, m.params_for(2))[1, 1] == pytest.approx(3.0 * D2**2)
    assert m.M(q)[1, 1] == pytest.approx(2.0 * D2**2)
    np.testing.assert_allclose(m.theta_of(m.params_for(2))[2], 3.0 * D2**2)


@pytest.mark.parametrize("name", ["two_link", "two_link_lagrangian", "one_link", "three_link_planar"])
def test_catalogue_skew_symmetry_and_regressor(models, name):
    m = models[name]
    rng = np.random.default_rng(6)
    p = m.dof
    eps = 1e-6
    for q, dq, x, y in random_states(rng, 20, p):
        # Ṁ by central differences along dq, independent of the CasADi derivative
        Mdot = (m.M(q + eps * dq) - m.M(q - eps * dq)) / (2 * eps)
        N = Mdot - 2 * m.C(q, dq)
        assert np.abs(N + N.T).max() < 1e-6 * max(1.0, np.abs(N).max())
        np.testing.assert_allclose(m.Y(q, dq, x, y) @ m.theta, m.h(q, dq, x, y), rtol=1e-11, atol=1e-11)


def test_three_link_lagrangian_matches_hand_inertia(models):
    """Three-link M at a random q against M = Σ m_k J_vkᵀ J_vk + I_k J_wkᵀ J_wk built by hand in NumPy."""
    m = models["three_link_planar"]
    v = dict(zip(m.param_names, m.param_values))
    rng = np.random.default_rng(7)
    for _ in range(10):
        q = rng.uniform(-2, 2, 3)
        th = np.cumsum(q)
        M = np.zeros((3, 3))
        L = [v["l1"], v["l2"]]
        for k in range(3):
            a, b = v[f"a{k + 1}"], v[f"b{k + 1}"]
            J = np.zeros((2, 3))
            for j in range(k + 1):
                # d(com_k)/d(q_j): links j..k-1 full lengths plus the com offset of link k, all rotate with q_j
                for i in range(j, k):
                    J[:, j] += L[i] * np.array([-np.sin(th[i]), np.cos(th[i])])
                J[:, j] += np.array([-a * np.sin(th[k]) - b * np.cos(th[k]), a * np.cos(th[k]) - b * np.sin(th[k])])
            Jw = np.array([1.0 if j <= k else 0.0 for j in range(3)])
            M += v[f"m{k + 1}"] * J.T @ J + v[f"I{k + 1}"] * np.outer(Jw, Jw)
        np.testing.assert_allclose(m.M(q), M, rtol=1e-12, atol=1e-14)


def test_km_kM_match_exact_eigen_extremes(models):
    m = models["two_link"]
    b = estimate_bounds(m)
    grid = np.linspace(-np.pi, np.pi, 20001)
    lam = np.array([np.linalg.eigvalsh(paper_M(np.array([0.0, t]))) for t in grid])
    assert b["k_m"].estimate == pytest.approx(lam[:, 0].min(), rel=1e-7)
    assert b["k_M"].estimate == pytest.approx(lam[:, 1].max(), rel=1e-7)
    # the optimiser's point really attains the value
    q = np.array(b["k_m"].point["q"])
    assert np.linalg.eigvalsh(paper_M(q))[0] == pytest.approx(b["k_m"].estimate, rel=1e-9)


def test_kC_and_kg_are_true_bounds(models):
    rng = np.random.default_rng(8)
    for name in ("two_link", "three_link_planar"):
        m = models[name]
        b = estimate_bounds(m)
        kC, kg = b["k_C"].estimate, b["k_g"].estimate
        worst_C = worst_g = 0.0
        for _ in range(3000):
            q = rng.uniform(m.range_q[:, 0], m.range_q[:, 1])
            dq = rng.normal(size=m.dof) * rng.uniform(0.01, 10)
            worst_C = max(worst_C, np.linalg.norm(m.C(q, dq), 2) / np.linalg.norm(dq))
            worst_g = max(worst_g, np.linalg.norm(m.g(q)))
        assert worst_C <= kC * (1 + 1e-9)
        assert worst_g <= kg * (1 + 1e-9)
        assert b["k_C"].estimate >= b["k_C"].sampled - 1e-12   # optimisation never worse than its seeds
    # two-link: ||C(q, d)|| is largest at |sin q2| = 1; maximise over unit d by a fine sweep
    b = estimate_bounds(models["two_link"])
    best = 0.0
    for t in np.linspace(0, 2 * np.pi, 20001):
        d = np.array([np.cos(t), np.sin(t)])
        best = max(best, np.linalg.norm(paper_C(np.array([0, np.pi / 2]), d), 2))
    assert b["k_C"].estimate == pytest.approx(best, rel=1e-8)
    assert b["k_g"].estimate == pytest.approx(np.linalg.norm(paper_g(np.array([np.pi / 2, 0.0]))), rel=1e-9)


def test_declared_bounds_are_used_and_checked(tmp_path):
    p = tmp_path / "b.toml"
    p.write_text(f'[agent]\nfile = "{AGENTS / "two_link.toml"}"\n[agent.bounds]\nk_m = 0.2\nk_M = 10.0\n'
                 '[network]\nedges = [[1, 0, 1]]\n')
    rep = check_properties(elgen.load_spec(p).agent)
    assert rep.bounds["k_m"].value == 0.2 and rep.bounds["k_m"].declared_consistent
    assert rep.bounds["k_M"].value == 10.0 and not rep.bounds["k_M"].declared_consistent   # true max is 16.48
    assert not rep.ok


def test_not_positive_definite_is_a_failed_property(tmp_path, capsys):
    p = tmp_path / "npd.toml"
    p.write_text('[agent]\ncoordinates = ["q"]\ninertia = [["1 + 2*cos(q)"]]\n'
                 '[agent.range]\nq = [[-3, 3]]\n[network]\nedges = [[1, 0, 1]]\n')
    code = main(["check", str(p)])
    out = capsys.readouterr().out
    assert code == 1
    assert "NOT positive definite" in out
    rep = check_properties(elgen.load_spec(p).agent)
    q = rep.bounds["k_m"].point["q"][0]
    assert abs(q) == pytest.approx(3.0)        # the worst point is the edge of the range
    assert rep.bounds["k_m"].estimate == pytest.approx(1 + 2 * np.cos(3.0))


def test_symbolic_checks_are_exact(models):
    rep = check_properties(models["two_link_lagrangian"])
    details = {r.label: r.detail for r in rep.rows}
    assert details["P4"].startswith("symbolic: exact") and details["P6"].startswith("symbolic: exact")
    assert rep.ok


def test_check_json(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text(f'agent = "{AGENTS / "two_link.toml"}"\n[network]\nedges = [[1, 0, 1], [2, 1, 1]]\n')
    assert main(["check", str(p), "--json"]) == 0
    import json
    data = json.loads(capsys.readouterr().out)
    assert data["ok"] is True
    assert set(data["model"]["bounds"]) == {"k_m", "k_M", "k_C", "k_g"}
    assert data["model"]["bounds"]["k_M"]["value"] == pytest.approx(16.4768, rel=1e-4)
    assert any("spanning tree" in r["name"] for r in data["network"])


def test_gravity_assumption_flagged(tmp_path, capsys):
    from conftest import PAPER
    code = main(["check", str(PAPER / "sim2_directed.toml"), "--set", "agent.parameters.g0=9.8"])
    out = capsys.readouterr().out
    assert code == 1 and "assm:no_gravity" in out
