"""The Lyapunov function of the constant-gain controller (eq. lyapunov_candidate) and its derivative
along the closed loop eq. euler_lagrange_general_system_error (eq. lyapunov_candidate_derivative_b).

Stacked vectors u, v, e have shape (n, p) (one row per follower); M and C are (n, p, p) blocks.
"""
from __future__ import annotations

import numpy as np


def _gm(gamma, blocks):
    return np.asarray(gamma, float)[:, None, None] * np.asarray(blocks, float)


def _apply(blocks, x):
    return np.einsum("ijk,ik->ij", blocks, x)


def _kron_q(Q, x):
    return np.asarray(Q, float) @ np.asarray(x, float)   # (Q ⊗ I_p) x for x of shape (n, p)


def lyapunov_V(u, v, M, gamma, Q, mu) -> float:
    """eq. lyapunov_candidate: V = ½ uᵀQu + ½ vᵀ Γ_p M v + μ⁻¹ uᵀ Γ_p M v."""
    u, v = np.asarray(u, float), np.asarray(v, float)
    GMv = _apply(_gm(gamma, M), v)
    return float(0.5 * np.sum(u * _kron_q(Q, u)) + 0.5 * np.sum(v * GMv) + np.sum(u * GMv) / mu)


def lyapunov_Vdot(u, v, e, M, C, gamma, Q, mu) -> float:
    """eq. lyapunov_candidate_derivative_b:
    V̇ = −½μ vᵀQv − ½μ⁻¹ uᵀQu + μ⁻¹ vᵀΓ_pMv + μ⁻¹ uᵀΓ_pCᵀv − vᵀΓ_p e − μ⁻¹ uᵀΓ_p e."""
    u, v, e = (np.asarray(a, float) for a in (u, v, e))
    g = np.asarray(gamma, float)[:, None]
    CT = np.swapaxes(np.asarray(C, float), 1, 2)
    return float(-0.5 * mu * np.sum(v * _kron_q(Q, v)) - 0.5 / mu * np.sum(u * _kron_q(Q, u))
                 + np.sum(v * _apply(_gm(gamma, M), v)) / mu + np.sum(u * _apply(_gm(gamma, CT), v)) / mu
                 - np.sum(v * g * e) - np.sum(u * g * e) / mu)
