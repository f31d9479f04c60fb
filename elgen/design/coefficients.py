"""The repaired coefficients of eq. p_uv_def: V̇ <= −μ⁻¹ p(‖u‖, ‖v‖) for the constant-gain controller.

    p(x, y) = A1 x² + A2 y² − A3 x y² − A4 x y − A5 x − A6 y

derived from eq. lyapunov_candidate_derivative_b with the trigger bound eq. e_norm_bound
(docs/gain-design.md, "The bound on V̇"). Public: the verification of eq. p_uv_def along
trajectories calls ``p_coefficients`` (or ``DesignResult.p_bound``) and ``omega_bar``.
The arithmetic works on floats, NumPy arrays (e.g. ω̄ over time) and CasADi SX alike.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PCoefficients:
    mu: float
    A1: object
    A2: object
    A3: object
    A4: object
    A5: object
    A6: object

    def p(self, x, y):
        """eq. p_uv_def with x = ‖u‖, y = ‖v‖ (broadcasts over arrays)."""
        return (self.A1 * x**2 + self.A2 * y**2 - self.A3 * x * y**2 - self.A4 * x * y
                - self.A5 * x - self.A6 * y)

    def vdot_bound(self, x, y):
        """The upper bound −μ⁻¹ p(‖u‖, ‖v‖) on V̇ (eq. Vdot_derivative_boundb)."""
        return -self.p(x, y) / self.mu

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in ("A1", "A2", "A3", "A4", "A5", "A6")}


def p_coefficients(mu, beta1, beta2, *, lambda_min_Q, gamma_max, norm_L22, k_M, k_C, omega_bar) -> PCoefficients:
    """A1..A6 of the repaired eq. p_uv_def.

    beta1, beta2: the trigger's β's (the largest over followers); gamma_max = γ̄ of the Γ in V;
    omega_bar = ω̄(t) = (Σ_i ω_i(t))^½ (eq. e_norm_bound; scalar or array over t).
    """
    A1 = lambda_min_Q / 2 - gamma_max * beta1 * norm_L22 / mu       # as printed
    A2 = mu**2 * lambda_min_Q / 2 - gamma_max * (k_M + mu * beta2 * norm_L22)  # printed lacks ‖L22‖
    A3 = k_C * gamma_max                                              # as printed
    A4 = gamma_max * norm_L22 * (beta1 + beta2)                      # printed: ‖Γ L22‖ γ̄ (β1 + β2)
    A5 = gamma_max * omega_bar                                        # as printed
    A6 = mu * gamma_max * omega_bar                                   # as printed
    return PCoefficients(mu, A1, A2, A3, A4, A5, A6)


def omega_bar(t, scale, rate):
    """ω̄(t) = (Σ_i a_i exp(−κ_i t))^½ with ω_i(t) = a_i exp(−κ_i t) (eq. agent_trigger_direct, e_norm_bound)."""
    t = np.asarray(t, dtype=float)
    scale = np.atleast_1d(np.asarray(scale, dtype=float))
    rate = np.atleast_1d(np.asarray(rate, dtype=float))
    total = np.sum(scale[:, None] * np.exp(-np.outer(rate, np.atleast_1d(t))), axis=0)
    out = np.sqrt(total)
    return out.reshape(t.shape) if t.ndim else float(out[0])
