"""The trigger families (mixed | state | time) of the three controllers, as CasADi expressions.

An event of agent i occurs when f_i ≥ 0. The ``state`` and ``time`` variants of the constant-gain
and adaptive triggers keep only the state-dependent term or only the offset term of the mixed one
(the paper states them for the variable-gain controller only, Section III-B).
"""
from __future__ import annotations

import casadi as ca

TRIGGERS = ("mixed", "state", "time")


def _norm(v):
    return ca.sqrt(ca.sumsqr(v))


def _check(kind: str) -> None:
    if kind not in TRIGGERS:
        raise ValueError(f"unknown trigger kind {kind!r} (expected one of {', '.join(TRIGGERS)})")


def variable_gain(kind: str, e, dq, t, beta, kappa, eps):
    """Section III: e_i = z_i(t_k) − z_i(t), offset κ_i e^{−ε_i t}."""
    _check(kind)
    if kind == "mixed":
        # eq. trigger_function_1 / mixed_trigger_function: ‖e‖² − β‖q̇‖² − κ e^{−εt}
        return ca.sumsqr(e) - beta * ca.sumsqr(dq) - kappa * ca.exp(-eps * t)
    if kind == "state":
        # eq. state_trigger_function: ‖e‖ − β‖q̇‖ (not squared)
        return _norm(e) - beta * _norm(dq)
    # eq. time_trigger_function: ‖e‖ − κ e^{−εt} (not squared)
    return _norm(e) - kappa * ca.exp(-eps * t)


def constant_gain(kind: str, e, sq, sv, t, mu, beta1, beta2, a, kappa):
    """Section IV: ω_i(t) = a_i e^{−κ_i t}."""
    _check(kind)
    state_term = mu ** -2 * beta1 ** 2 * ca.sumsqr(sq) + beta2 ** 2 * ca.sumsqr(sv)
    omega = a * ca.exp(-kappa * t)
    if kind == "mixed":
        # eq. agent_trigger_direct: ‖e‖² − μ⁻²β1²‖s_q‖² − β2²‖s_v‖² − ω_i(t)
        return ca.sumsqr(e) - state_term - omega
    if kind == "state":
        return ca.sumsqr(e) - state_term      # eq. agent_trigger_direct without ω_i
    return ca.sumsqr(e) - omega               # eq. agent_trigger_direct without the β terms


def adaptive(kind: str, eps_err, e, s, t, lmin_K, lmax_K, gamma, sigma, kappa):
    """Section V: ω_i(t) = σ_i sqrt(λmin(K_i)) e^{−κ_i t}."""
    _check(kind)
    errors = _norm(eps_err) + lmax_K * _norm(e)
    state_term = gamma / 2 * lmin_K * _norm(s)
    omega = sigma * ca.sqrt(lmin_K) * ca.exp(-kappa * t)
    if kind == "mixed":
        # eq. trigger_function_3: ‖ε‖ + λmax(K)‖e‖ − (γ/2)λmin(K)‖s‖ − σ sqrt(λmin(K)) e^{−κt}
        return errors - state_term - omega
    if kind == "state":
        return errors - state_term            # eq. trigger_function_3 without ω_i
    return errors - omega                     # eq. trigger_function_3 without the s term
