"""Sensing graphs: Laplacian, L22, spanning-tree and undirectedness checks, Γ (Lemma lem5)."""
from .graph import GammaChoice, GraphError, Network, q_matrix

__all__ = ["Network", "GraphError", "GammaChoice", "q_matrix"]
