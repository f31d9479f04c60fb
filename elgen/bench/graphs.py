"""The benchmarks' random sensing graphs: follower digraphs with a spanning tree rooted at the leader."""
from __future__ import annotations


def random_digraph_edges(rng, n: int, extra_edges: int = 2) -> list[list]:
    """Edges [i, j, a_ij] drawn from ``rng``: follower i senses a random earlier vertex (a spanning tree rooted
    at the leader, weight 1) and ``extra_edges`` random other followers (weights in [0.2, 1))."""
    edges = []
    for i in range(1, n + 1):
        parent = int(rng.integers(0, i))
        edges.append([i, parent, 1.0])
        seen = {parent, i}
        for j in rng.integers(1, n + 1, size=extra_edges):
            j = int(j)
            if j not in seen:
                seen.add(j)
                edges.append([i, j, float(rng.uniform(0.2, 1.0))])
    return edges
