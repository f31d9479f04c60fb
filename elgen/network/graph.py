"""Sensing graph of the leader (vertex 0) and n followers: Laplacian, L22, the paper's graph conditions, Γ.

Convention (paper Section II-B): a_ij > 0 when follower i senses agent j; l_ii = Σ_j a_ij (the sum
includes the leader: the paper's printed definition stops at k = 1..n, but its example matrices
include the leader weight), l_ij = -a_ij.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

TOL = 1e-9


class GraphError(ValueError):
    """A graph condition fails; ``what`` is a short machine-readable tag."""

    def __init__(self, what: str, message: str):
        self.what = what
        super().__init__(message)


@dataclass(frozen=True)
class GammaChoice:
    """Diagonal Γ > 0 with Q = Γ L22 + L22ᵀ Γ > 0 (Lemma lem5), normalised to max γ_i = 1."""

    gamma: np.ndarray
    method: str
    Q: np.ndarray = field(repr=False)

    @property
    def lambda_min_Q(self) -> float:
        return float(np.linalg.eigvalsh(self.Q)[0])

    @property
    def lambda_max_Q(self) -> float:
        return float(np.linalg.eigvalsh(self.Q)[-1])

    @property
    def gamma_min(self) -> float:
        return float(self.gamma.min())

    @property
    def gamma_max(self) -> float:
        return float(self.gamma.max())


def q_matrix(L22: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    G = np.diag(gamma)
    return G @ L22 + L22.T @ G  # Lemma lem5


class Network:
    """Immutable graph data: the leader is vertex 0, followers 1..n.

    Stored sparse (CSR adjacency), so 10 000 followers on a sparse graph cost O(n + |E|);
    dense matrices (``L``, ``L22``) are built on first use.
    """

    def __init__(self, laplacian):
        if sp.issparse(laplacian):
            L = sp.csr_matrix(laplacian, dtype=float)
        else:
            dense = np.array(laplacian, dtype=float)
            if dense.ndim != 2 or dense.shape[0] != dense.shape[1]:
                raise GraphError("shape", f"the Laplacian must be square, got shape {dense.shape}")
            L = sp.csr_matrix(dense)
            L.eliminate_zeros()
        if L.shape[0] != L.shape[1]:
            raise GraphError("shape", f"the Laplacian must be square, got shape {L.shape}")
        if L.shape[0] < 2:
            raise GraphError("shape", "the Laplacian needs the leader and at least one follower (at least 2x2)")
        if not np.all(np.isfinite(L.data)):
            coo = L.tocoo()
            k = int(np.argmax(~np.isfinite(coo.data)))
            raise GraphError("finite", f"entry [{coo.row[k]}][{coo.col[k]}] is {coo.data[k]}; expected a finite number")
        self._Ls = L
        self.scale = 1.0          # κ of [network] scale: the weights given were multiplied by it
        self._validate()

    def scaled(self, kappa: float) -> "Network":
        """The same graph with every weight a_ij multiplied by κ > 0 (the theorem holds for any weights)."""
        out = Network(self._Ls * float(kappa))
        out.scale = self.scale * float(kappa)
        return out

    # -- construction ------------------------------------------------------------------------
    @classmethod
    def from_edges(cls, edges, n_followers: int | None = None) -> "Network":
        """``edges`` = [(i, j, a_ij), ...]: follower i senses agent j (0 is the leader)."""
        rows = []
        for k, e in enumerate(edges):
            if not isinstance(e, (list, tuple)) or len(e) not in (2, 3):
                raise GraphError("edge", f"edge {k} = {e!r} must be [i, j] or [i, j, weight]")
            i, j = e[0], e[1]
            w = e[2] if len(e) == 3 else 1.0
            for name, v in (("i", i), ("j", j)):
                if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                        or not float(v).is_integer() or v < 0:
                    raise GraphError("edge", f"edge {k} = {list(e)}: vertex {name} must be a non-negative integer")
            if isinstance(w, bool) or not isinstance(w, (int, float, np.integer, np.floating)):
                raise GraphError("edge", f"edge {k} = {list(e)}: the weight must be a number")
            rows.append((int(i), int(j), float(w), k))
        n = n_followers if n_followers is not None else max([max(i, j) for i, j, _, _ in rows] + [0])
        if n < 1:
            raise GraphError("shape", "the edge list names no follower (vertices 1..n)")
        seen = set()
        for i, j, w, k in rows:
            if i > n or j > n:
                raise GraphError("edge", f"edge {k}: vertex {max(i, j)} exceeds the number of followers {n}")
            if i == 0:
                raise GraphError("leader_row", f"edge {k} = [{i}, {j}, {w:g}] is incoming to the leader "
                                 "(vertex 0 must not sense anyone)")
            if i == j:
                raise GraphError("self_loop", f"edge {k} = [{i}, {j}, {w:g}] is a self-loop")
            if not np.isfinite(w):
                raise GraphError("finite", f"edge {k} weight is {w}; expected a finite number")
            if w < 0:
                raise GraphError("negative", f"edge {k} = [{i}, {j}, {w:g}] has a negative weight")
            if (i, j) in seen:
                raise GraphError("edge", f"edge {k}: [{i}, {j}] is listed twice")
            seen.add((i, j))
        keep = [(i, j, w) for i, j, w, _ in rows if w > 0]
        ii = np.array([r[0] for r in keep], dtype=np.int64)
        jj = np.array([r[1] for r in keep], dtype=np.int64)
        ww = np.array([r[2] for r in keep], dtype=float)
        A = sp.csr_matrix((ww, (ii, jj)), shape=(n + 1, n + 1))
        return cls(sp.diags(np.asarray(A.sum(axis=1)).ravel()) - A)

    def _validate(self) -> None:
        L = self._Ls
        n1 = L.shape[0]
        scale = max(1.0, float(np.abs(L.data).max()) if L.nnz else 1.0)
        row0 = L.getrow(0)
        if row0.nnz and np.any(np.abs(row0.data) > TOL * scale):
            k = int(np.argmax(np.abs(row0.data)))
            raise GraphError("leader_row", "row 0 (the leader) must be zero: the leader has no incoming edges, "
                             f"but entry [0][{row0.indices[k]}] = {row0.data[k]:g}")
        coo = L.tocoo()
        off = coo.row != coo.col
        bad = off & (coo.data > TOL * scale)
        if np.any(bad):
            k = int(np.argmax(bad))
            i, j = coo.row[k], coo.col[k]
            raise GraphError("negative", f"off-diagonal entry [{i}][{j}] = {coo.data[k]:g} is positive, i.e. the "
                             f"edge weight a_{i}{j} = {-coo.data[k]:g} is negative; weights must be non-negative")
        sums = np.asarray(L.sum(axis=1)).ravel()
        if np.any(np.abs(sums) > 1e-8 * scale * max(1, n1)):
            i = int(np.argmax(np.abs(sums)))
            raise GraphError("row_sum", f"row {i} sums to {sums[i]:.6g}; every Laplacian row must sum to zero "
                             "(l_ii = sum of the weights a_ij)")
        unreached = self.unreachable_from_leader()
        if unreached:
            shown = unreached if len(unreached) <= 10 else unreached[:10] + ["..."]
            raise GraphError("spanning_tree", "the graph has no directed spanning tree rooted at the leader "
                             f"(Lemma lem5): follower(s) {shown} receive no information from the leader, "
                             "directly or through other followers")

    # -- structure ---------------------------------------------------------------------------
    @property
    def n(self) -> int:
        return self._Ls.shape[0] - 1

    @cached_property
    def adjacency_sparse(self) -> sp.csr_matrix:
        A = -self._Ls
        A.setdiag(0.0)
        A.eliminate_zeros()
        return sp.csr_matrix(A)

    @cached_property
    def L(self) -> np.ndarray:
        out = self._Ls.toarray()
        out.setflags(write=False)
        return out

    @cached_property
    def adjacency(self) -> np.ndarray:
        return self.adjacency_sparse.toarray()

    @cached_property
    def L22(self) -> np.ndarray:
        out = self._Ls[1:, 1:].toarray()
        out.setflags(write=False)
        return out

    @property
    def L22_sparse(self) -> sp.csr_matrix:
        return sp.csr_matrix(self._Ls[1:, 1:])

    @cached_property
    def leader_weights(self) -> np.ndarray:
        """a_i0 for i = 1..n."""
        return self.adjacency_sparse[1:, 0].toarray().ravel()

    @property
    def n_edges(self) -> int:
        return int(self.adjacency_sparse.nnz)

    def unreachable_from_leader(self) -> list[int]:
        # edge j -> i (information flow) whenever a_ij > 0, i.e. column j of row i; BFS over the transpose
        At = sp.csr_matrix((-self._Ls).T)
        n1 = At.shape[0]
        seen = np.zeros(n1, dtype=bool)
        seen[0] = True
        queue = deque([0])
        while queue:
            j = queue.popleft()
            start, stop = At.indptr[j], At.indptr[j + 1]
            for i, w in zip(At.indices[start:stop], At.data[start:stop]):
                if i != j and w > 0 and not seen[i]:
                    seen[i] = True
                    queue.append(int(i))
        return [int(i) for i in np.nonzero(~seen)[0]]

    def follower_asymmetry(self) -> tuple[int, int, float, float] | None:
        """First (i, j, a_ij, a_ji) with a_ij != a_ji among followers (1-based), or None if undirected."""
        L22 = self.L22_sparse
        scale = max(1.0, float(np.abs(L22.data).max()) if L22.nnz else 1.0)
        D = (L22 - L22.T).tocoo()
        bad = np.abs(D.data) > TOL * scale
        if not np.any(bad):
            return None
        k = int(np.argmax(bad))
        i, j = int(D.row[k]), int(D.col[k])
        return i + 1, j + 1, float(-L22[i, j]) + 0.0, float(-L22[j, i]) + 0.0

    @property
    def follower_undirected(self) -> bool:
        return self.follower_asymmetry() is None

    def require_undirected_followers(self) -> None:
        bad = self.follower_asymmetry()
        if bad is not None:
            i, j, aij, aji = bad
            raise GraphError("undirected", "the follower graph must be undirected for this controller "
                             f"(Section III): a_{i}{j} = {aij:g} but a_{j}{i} = {aji:g}")

    # -- spectral quantities -----------------------------------------------------------------
    @cached_property
    def norm_L22(self) -> float:
        return float(np.linalg.norm(self.L22, 2))

    @cached_property
    def eig_L22(self) -> np.ndarray:
        return np.linalg.eigvals(self.L22)

    def gamma_mmatrix(self) -> GammaChoice:
        """Γ = diag(p_i / r_i), p = L22⁻ᵀ1, r = L22⁻¹1 (L22 is a nonsingular M-matrix; Lemma lem5)."""
        ones = np.ones(self.n)
        r = np.linalg.solve(self.L22, ones)
        p = np.linalg.solve(self.L22.T, ones)
        gamma = p / r
        gamma = gamma / gamma.max()
        return GammaChoice(gamma=gamma, method="mmatrix", Q=q_matrix(self.L22, gamma))

    def gamma_identity(self) -> GammaChoice:
        """Γ = I: valid when L22 + L22ᵀ > 0 (always when the follower graph is undirected)."""
        gamma = np.ones(self.n)
        return GammaChoice(gamma=gamma, method="identity", Q=q_matrix(self.L22, gamma))

    def csr(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Adjacency in CSR form over all n+1 vertices: (indptr, indices, weights); row i lists j with a_ij > 0."""
        A = self.adjacency_sparse
        A.sort_indices()
        return (A.indptr.astype(np.int64), A.indices.astype(np.int64), A.data.astype(float))

    def summary(self) -> dict:
        g = self.gamma_mmatrix()
        return {
            "n_followers": self.n,
            "n_edges": self.n_edges,
            "follower_undirected": self.follower_undirected,
            "spanning_tree": True,
            "norm_L22": self.norm_L22,
            "eig_L22_min_real": float(np.min(self.eig_L22.real)),
            "gamma": g.gamma.tolist(),
            "lambda_min_Q": g.lambda_min_Q,
            "lambda_max_Q": g.lambda_max_Q,
        }
