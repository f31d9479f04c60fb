"""The planar URDF gives exactly the paper's two-link model (Section VI, specs/agents/two_link.toml)."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import AGENTS
from urdf_cases import LEADER_ONLY, urdf_spec

from elgen.spec import spec_from_dict

PAPER = dict(m1=1.0, m2=2.0, d1=1.5, d2=1.0, g=9.8)


@pytest.fixture(scope="module", params=[9.8, 0.0], ids=["gravity", "no_gravity"])
def pair(request):
    g0 = request.param
    paper = spec_from_dict({"agent": {"file": str(AGENTS / "two_link.toml"), "parameters": {"g0": g0}},
                            "network": LEADER_ONLY}).agent
    urdf = urdf_spec(AGENTS / "two_link_planar.urdf", gravity=g0).agent
    return g0, paper, urdf


def test_same_coordinates(pair):
    _, paper, urdf = pair
    assert urdf.coordinates == paper.coordinates == ("q1", "q2")


def test_M_C_g_equal_the_paper(pair):
    g0, paper, urdf = pair
    rng = np.random.default_rng(0)
    for _ in range(50):
        q = rng.uniform(-np.pi, np.pi, 2)
        dq = rng.uniform(-5, 5, 2)
        np.testing.assert_allclose(urdf.M(q), paper.M(q), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(urdf.C(q, dq), paper.C(q, dq), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(urdf.g(q), paper.g(q), rtol=1e-13, atol=1e-13)


def test_closed_form_entries(pair):
    """The printed formulas of Section VI, entry by entry (independent of two_link.toml)."""
    g0, _, urdf = pair
    m1, m2, d1, d2 = PAPER["m1"], PAPER["m2"], PAPER["d1"], PAPER["d2"]
    rng = np.random.default_rng(1)
    for _ in range(20):
        q1, q2 = rng.uniform(-np.pi, np.pi, 2)
        dq1, dq2 = rng.standard_normal(2)
        c2, s2 = np.cos(q2), np.sin(q2)
        M = [[(m1 + m2) * d1**2 + m2 * d2**2 + 2 * m2 * d1 * d2 * c2, m2 * (d2**2 + d1 * d2 * c2)],
             [m2 * (d2**2 + d1 * d2 * c2), m2 * d2**2]]
        h = m2 * d1 * d2 * s2
        C = [[-h * dq2, -h * dq2 - h * dq1], [h * dq1, 0.0]]
        g = [(m1 + m2) * g0 * d1 * np.sin(q1) + m2 * g0 * d2 * np.sin(q1 + q2), m2 * g0 * d2 * np.sin(q1 + q2)]
        np.testing.assert_allclose(urdf.M([q1, q2]), M, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(urdf.C([q1, q2], [dq1, dq2]), C, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(urdf.g([q1, q2]), g, rtol=1e-13, atol=1e-13)


def test_base_parameters_are_the_hand_regrouping(pair):
    """Gautier-Khalil regrouping by hand (joints about y, links along -z): the mass of link 2 folds into
    link 1's inertia (+ d1² m2) and first moment (− d1 m2); link 1's first moments act only through gravity."""
    g0, _, urdf = pair
    text = dict(zip(urdf.theta_names, urdf.theta_text))
    values = dict(zip(urdf.theta_names, urdf.theta))
    if g0:
        assert list(text.values()) == ["Iyy1 + 2.25*m2", "mx1", "mz1 - 1.5*m2", "Iyy2", "mx2", "mz2"]
        expected = [6.75, 0.0, -4.5, 2.0, 0.0, -2.0]   # (m1+m2)d1², 0, −(m1+m2)d1, m2 d2², 0, −m2 d2
    else:
        assert list(text.values()) == ["Iyy1 + 2.25*m2", "Iyy2", "mx2", "mz2"]
        expected = [6.75, 2.0, 0.0, -2.0]
    np.testing.assert_allclose(list(values.values()), expected, rtol=1e-13, atol=1e-13)


def test_paper_theta_is_reproduced(pair):
    """Y Θ (elgen's base parameters) equals the paper's Y_paper Θ_paper for general x, y."""
    g0, paper, urdf = pair
    rng = np.random.default_rng(2)
    for _ in range(20):
        q, dq, x, y = rng.uniform(-np.pi, np.pi, 2), *rng.standard_normal((3, 2))
        np.testing.assert_allclose(urdf.Y(q, dq, x, y) @ urdf.theta, paper.Y(q, dq, x, y) @ paper.theta,
                                   rtol=1e-12, atol=1e-12)
