"""The Appendix-B quantities exactly as printed, to show where the printed chain breaks.

Each value follows the printed formula (subsec:IC_bound, eq. cond_mu_Vb, eq. p_uv_def, eq. beta2_req);
``failures`` lists the printed statements that are false for the data. 𝒳_1 is not printed
("a similar method"); it is read here as the u-Schur complement of N_μ, ¼λ_min(Q) − ½μ⁻²γ̲(k_m − δ).
"""
from __future__ import annotations

import math

nan = float("nan")


def _sqrt(x: float) -> float:
    return math.sqrt(x) if x >= 0 else nan


def printed_chain(d: dict, *, mu: float, beta1: float, beta2: float, norm_Gamma_L22: float,
                  omega_scale_sum: float) -> dict:
    """``d``: the chain's data (k's, λ(Q), γ̲, γ̄, ‖L22‖, k_a, k_b, ω̄(0), δ); gains are the spec's."""
    lmin, lmax, gl, gu, ell = d["lambda_min_Q"], d["lambda_max_Q"], d["gamma_min"], d["gamma_max"], d["norm_L22"]
    kM, km, kC, dl = d["k_M"], d["k_m"], d["k_C"], d["delta"]
    ka, kb = d["k_a"], d["k_b"]
    q: dict = {}
    q["mu1"] = _sqrt(gu * (kM + dl) / (2 * lmax))
    q["mu2"] = _sqrt(2 * gl * (km - dl) / lmin)
    q["mu3"] = max(q["mu1"], q["mu2"])
    m3 = q["mu3"]
    q["rho1"] = 0.5 * (kM + dl) - 0.25 * (kM + dl) ** 2 / (lmax * m3**2)
    q["rho2"] = 0.5 * (km - dl) - (km - dl) ** 2 / (lmin * m3**2)
    q["rho3"] = 0.5 * (km - dl) - 0.5 * kM**2 / (lmin * m3**2)
    q["rho_order_holds"] = bool(q["rho1"] >= q["rho3"] > q["rho2"])
    # ρ_3 − ρ_2 = μ⁻² ((k_m − δ)² − ½ k_M²)/λ_min(Q): its sign does not depend on μ
    q["rho3_gt_rho2_for_some_mu"] = bool((km - dl) ** 2 > 0.5 * kM**2)
    q["Vbar_star"] = lmax * ka**2 + 0.5 * gu * (kM + dl) * kb**2 + gu * (kM + dl) * ka * kb / m3
    q["Y1"] = _sqrt(q["Vbar_star"] / q["rho2"]) if q["rho2"] > 0 else nan
    rho2u = 0.25 * lmin - 0.5 * gl * (km - dl) / m3**2
    q["X1"] = _sqrt(q["Vbar_star"] / rho2u) if rho2u > 0 else nan
    if math.isnan(q["X1"]) or math.isnan(q["Y1"]):
        q["Vhat_star"] = q["X"] = q["Y"] = nan
    else:
        q["Vhat_star"] = lmax * q["X1"] ** 2 + 0.5 * gu * (kM + dl) * q["Y1"] ** 2 + gu * (kM + dl) * q["X1"] * q["Y1"] / m3
        q["Y"] = _sqrt(q["Vhat_star"] / q["rho2"])
        q["X"] = _sqrt(q["Vhat_star"] / rho2u)
    q["mu5"] = max(_sqrt(gu * kM / lmin), m3)
    m5 = q["mu5"]
    q["beta1_bound"] = m5 * lmin / (2 * gu * ell)
    q["beta2_bound"] = m5 * lmin / 2 - gu * kM / m5                  # eq. beta2_req as printed
    q["A1"] = lmin / 2 - gu * beta1 * ell / mu
    q["A2"] = mu**2 * lmin / 2 - gu * (kM + mu * beta2)             # printed: no ‖L22‖ on μβ2
    q["A3"] = kC * gu
    q["A4"] = norm_Gamma_L22 * gu * (beta1 + beta2)                  # printed: ‖Γ L22‖ γ̄
    q["omega_bar0_root"] = d["omega_bar0"]                           # Section IV: (Σ ω_i)^½
    q["omega_bar0_sum"] = omega_scale_sum                            # Section III: Σ ω_i
    fails = []
    if not q["rho_order_holds"]:
        why = ("and no μ*_4 can fix it: the sign of ρ_3 − ρ_2 does not depend on μ"
               if not q["rho3_gt_rho2_for_some_mu"] else "at μ*_3")
        fails.append(f"ρ_1 >= ρ_3 > ρ_2 fails ({why})")
    if q["rho2"] <= 0:
        fails.append("ρ_2(μ*_3) <= 0: 𝒴_1 = sqrt(V̄*/ρ_2(μ*_3)) is undefined")
    if q["rho3"] <= 0:
        fails.append("ρ_3(μ*_3) <= 0: the lower bound ζ >= ρ_3 of Part 2 is void")
    if q["beta2_bound"] <= 0:
        fails.append("eq. beta2_req gives a negative bound at μ*_5 (at μ = sqrt(γ̄k_M/λ_min) it is −γ̄k_M/(2μ*_5))")
    q["failures"] = fails
    return q
