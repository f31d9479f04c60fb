"""Network: Laplacian and edge-list forms, Lemma lem5 (spanning tree, L22, Γ), specific errors."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from elgen.network import GraphError, Network

SIM2 = [[0, 0, 0, 0, 0, 0], [-1, 2.55, -1.55, 0, 0, 0], [-1, 0, 3.1, -2.1, 0, 0], [0, 0, -2.1, 2.1, 0, 0],
        [0, -1.35, -1.75, -2.35, 5.45, 0], [0, 0, 0, -2.9, -1.25, 4.15]]


def test_sim2_structure():
    net = Network(SIM2)
    assert net.n == 5 and net.n_edges == 10
    assert not net.follower_undirected
    np.testing.assert_allclose(net.L22, np.array(SIM2)[1:, 1:])
    np.testing.assert_allclose(net.leader_weights, [1, 1, 0, 0, 0])
    assert net.norm_L22 == pytest.approx(np.linalg.norm(np.array(SIM2)[1:, 1:], 2))
    assert np.all(np.linalg.eigvals(net.L22).real > 0)      # Lemma lem5


def test_edges_equal_laplacian():
    edges = [[1, 0, 1], [1, 2, 1.55], [2, 0, 1], [2, 3, 2.1], [3, 2, 2.1], [4, 1, 1.35], [4, 2, 1.75],
             [4, 3, 2.35], [5, 3, 2.9], [5, 4, 1.25]]
    np.testing.assert_allclose(Network.from_edges(edges).L, Network(SIM2).L)


def test_mmatrix_gamma_on_sim2_by_hand():
    L22 = np.array(SIM2, float)[1:, 1:]
    r = np.linalg.solve(L22, np.ones(5))
    p = np.linalg.solve(L22.T, np.ones(5))
    gamma = (p / r) / (p / r).max()
    g = Network(SIM2).gamma_mmatrix()
    np.testing.assert_allclose(g.gamma, gamma, rtol=1e-12)
    Q = np.diag(gamma) @ L22 + L22.T @ np.diag(gamma)
    assert g.lambda_min_Q == pytest.approx(np.linalg.eigvalsh(Q)[0], rel=1e-12) and g.lambda_min_Q > 0


def test_csr_matches_adjacency():
    net = Network(SIM2)
    indptr, idx, w = net.csr()
    A = np.zeros((6, 6))
    for i in range(6):
        for k in range(indptr[i], indptr[i + 1]):
            A[i, idx[k]] = w[k]
    np.testing.assert_allclose(A, -np.array(SIM2) + np.diag(np.diag(SIM2)))


@pytest.mark.parametrize("L, what", [
    ([[0, 0], [-1, 1], [0, 0]], "shape"),
    ([[0, 0, 0], [-1, 1, 0], [0, 0, 0]], "spanning_tree"),
    ([[0, 0, 0], [1, -1, 0], [0, -1, 1]], "negative"),
    ([[1, -1, 0], [-1, 1, 0], [0, -1, 1]], "leader_row"),
    ([[0, 0, 0], [-1, 2, 0], [0, -1, 1]], "row_sum"),
    ([[0, 0, 0], [-1, 1, 0], [0, np.nan, 1]], "finite"),
])
def test_graph_errors(L, what):
    with pytest.raises(GraphError) as info:
        Network(L)
    assert info.value.what == what


@pytest.mark.parametrize("edges, what", [
    ([[1, 1, 1]], "self_loop"), ([[0, 1, 1]], "leader_row"), ([[1, 0, -2]], "negative"),
    ([[1, 0, 1], [1, 0, 2]], "edge"), ([[1.5, 0, 1]], "edge"), ([[1, 0, 1], [3, 2, 1]], "spanning_tree"),
])
def test_edge_errors(edges, what):
    with pytest.raises(GraphError) as info:
        Network.from_edges(edges)
    assert info.value.what == what


def _reachable(A: np.ndarray) -> set[int]:
    """Independent reachability from the leader by transitive closure (Warshall) on j -> i when a_ij > 0."""
    n1 = A.shape[0]
    R = (A.T > 0) | np.eye(n1, dtype=bool)     # R[j, i]: j reaches i
    for k in range(n1):
        R = R | (R[:, [k]] & R[[k], :])
    return set(np.nonzero(R[0])[0].tolist())


@st.composite
def digraphs(draw):
    n = draw(st.integers(1, 7))
    A = np.zeros((n + 1, n + 1))
    for i in range(1, n + 1):
        for j in range(n + 1):
            if i != j and draw(st.booleans()):
                A[i, j] = draw(st.floats(0.1, 5.0))
    return A


@settings(max_examples=200, deadline=None)
@given(digraphs())
def test_spanning_tree_check_matches_closure(A):
    L = np.diag(A.sum(axis=1)) - A
    ok = _reachable(A) == set(range(A.shape[0]))
    if ok:
        net = Network(L)
        assert net.unreachable_from_leader() == []
    else:
        with pytest.raises(GraphError) as info:
            Network(L)
        assert info.value.what == "spanning_tree"


@settings(max_examples=200, deadline=None)
@given(digraphs())
def test_lemma_lem5_on_random_digraphs(A):
    """With a spanning tree: eigenvalues of L22 in the right half-plane and the M-matrix Γ gives Q > 0."""
    assume(_reachable(A) == set(range(A.shape[0])))
    net = Network(np.diag(A.sum(axis=1)) - A)
    assert np.all(np.linalg.eigvals(net.L22).real > 0)
    g = net.gamma_mmatrix()
    assert np.all(g.gamma > 0) and g.gamma.max() == pytest.approx(1.0)
    assert g.lambda_min_Q > 0
    if net.follower_undirected:
        assert np.all(np.linalg.eigvalsh(net.L22) > 0)     # Lemma lem5, undirected case


@settings(max_examples=100, deadline=None)
@given(digraphs())
def test_edges_and_laplacian_agree(A):
    assume(_reachable(A) == set(range(A.shape[0])))
    edges = [[int(i), int(j), float(A[i, j])] for i, j in zip(*np.nonzero(A))]
    np.testing.assert_allclose(Network.from_edges(edges, A.shape[0] - 1).L, np.diag(A.sum(axis=1)) - A)


def test_large_sparse_graph_is_cheap():
    rng = np.random.default_rng(0)
    n = 10000
    edges = [[i, int(rng.integers(0, i)), 1.0] for i in range(1, n + 1)]   # random tree from the leader
    edges += [[int(i), int(j), 0.5] for i, j in rng.integers(1, n + 1, size=(3 * n, 2)) if i != j]
    seen, uniq = set(), []
    for e in edges:
        if (e[0], e[1]) not in seen:
            seen.add((e[0], e[1]))
            uniq.append(e)
    net = Network.from_edges(uniq, n)
    indptr, idx, w = net.csr()
    assert net.n == n and indptr[-1] == len(uniq) == net.n_edges
