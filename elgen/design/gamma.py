"""Γ for the constant-gain certificate: the M-matrix construction of Lemma lem5 and an LMI-optimised
diagonal Γ (maximise λ_min(Q)/γ̄ with Q = Γ L22 + L22ᵀ Γ), plus the derived network quantities.

The LMI is solved with cvxpy (Clarabel, SCS as fallback) with γ_i in [floor, 1]; the floors in
``LMI_FLOORS`` trade λ_min(Q) against γ̲, which enters ρ_3, and the design keeps the floor giving
the smallest certified μ (docs/gain-design.md, "Choosing Γ").
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..network import GammaChoice, Network, q_matrix

LMI_FLOORS = (0.0, 0.05, 0.1, 0.2, 0.35, 0.5)
LMI_MAX_N = 300          # dense SDP; beyond this the M-matrix Γ is used


@dataclass(frozen=True)
class GammaData:
    """Γ and the quantities of Q = Γ L22 + L22ᵀ Γ that enter the certificate (γ normalised to max 1)."""

    choice: GammaChoice
    floor: float | None
    lambda_min_Q: float
    lambda_max_Q: float
    gamma_min: float
    gamma_max: float
    norm_L22: float
    norm_Gamma_L22: float
    norm_Q_inv: float
    norm_S: float            # ‖Γ^½ Q⁻¹ Γ^½‖ (sharp ρ_3)

    @property
    def method(self) -> str:
        return self.choice.method

    def to_dict(self) -> dict:
        return {"method": self.method, "lmi_floor": self.floor, "gamma": self.choice.gamma.tolist(),
                "Q": self.choice.Q.tolist(), "lambda_min_Q": self.lambda_min_Q, "lambda_max_Q": self.lambda_max_Q,
                "gamma_min": self.gamma_min, "gamma_max": self.gamma_max, "norm_L22": self.norm_L22,
                "norm_Gamma_L22": self.norm_Gamma_L22, "norm_Q_inv": self.norm_Q_inv, "norm_S": self.norm_S}


def gamma_data(network: Network, choice: GammaChoice, floor: float | None = None) -> GammaData:
    gamma = choice.gamma / choice.gamma.max()
    Q = q_matrix(network.L22, gamma)                          # Lemma lem5
    ev = np.linalg.eigvalsh(Q)
    Qinv = np.linalg.inv(Q)
    sg = np.sqrt(gamma)
    S = sg[:, None] * Qinv * sg[None, :]
    return GammaData(choice=GammaChoice(gamma=gamma, method=choice.method, Q=Q), floor=floor,
                     lambda_min_Q=float(ev[0]), lambda_max_Q=float(ev[-1]), gamma_min=float(gamma.min()),
                     gamma_max=float(gamma.max()), norm_L22=network.norm_L22,
                     norm_Gamma_L22=float(np.linalg.norm(gamma[:, None] * network.L22, 2)),
                     norm_Q_inv=float(1.0 / ev[0]), norm_S=float(np.linalg.eigvalsh(0.5 * (S + S.T))[-1]))


def gamma_lmi(L22: np.ndarray, floor: float = 0.0) -> GammaChoice | None:
    """max t s.t. Γ L22 + L22ᵀ Γ >= t I, floor <= γ_i <= 1 (so t = λ_min(Q)/γ̄ at the optimum); None if Q is not > 0."""
    import cvxpy as cp
    n = L22.shape[0]
    g = cp.Variable(n)
    t = cp.Variable()
    G = cp.diag(g)
    Q = G @ L22 + L22.T @ G
    prob = cp.Problem(cp.Maximize(t), [0.5 * (Q + Q.T) >> t * np.eye(n), g >= floor, g <= 1])
    for solver in ("CLARABEL", "SCS"):
        try:
            prob.solve(solver=solver)
        except (cp.error.SolverError, ValueError):
            continue
        if prob.status in ("optimal", "optimal_inaccurate") and g.value is not None:
            break
    else:
        return None
    gamma = np.clip(np.asarray(g.value, float), max(floor, 1e-12), None)
    gamma = gamma / gamma.max()
    Qn = q_matrix(L22, gamma)
    if np.linalg.eigvalsh(Qn)[0] <= 0:
        return None
    return GammaChoice(gamma=gamma, method="lmi", Q=Qn)


def gamma_candidates(network: Network, method: str) -> list[GammaData]:
    """The Γ's to try: 'mmatrix' → one; 'lmi' → one per LMI floor; 'auto' → both."""
    out = []
    if method in ("mmatrix", "auto"):
        out.append(gamma_data(network, network.gamma_mmatrix()))
    if method in ("lmi", "auto") and network.n <= LMI_MAX_N:
        reached = -1.0          # a floor below the γ̲ already reached gives the same Γ
        for floor in LMI_FLOORS:
            if floor <= reached + 1e-6:
                continue
            ch = gamma_lmi(network.L22, floor)
            if ch is None:
                continue
            reached = ch.gamma.min()
            out.append(gamma_data(network, ch, floor))
    return out
