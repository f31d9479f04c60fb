"""Simulation 2's gains against the certificate of Theorem theorem:directed_main_MI (the repaired
Appendix-B chain of ``elgen.design``, docs/gain-design.md): the certified set, and whether the paper's
μ = 4, β1 = β2 = 0.6 (read from the published-values file) lie in it, and by how much they miss."""
from __future__ import annotations

import math


def sim2_gain_design(spec, published_gains: dict) -> dict:
    """``spec``: Simulation 2's spec; the design is evaluated at the published gains (overriding the spec's)."""
    from ..design import design
    g = published_gains
    spec = spec.with_overrides({"controller.mu": g["mu"], "trigger.beta1": g["beta1"], "trigger.beta2": g["beta2"]})
    res = design(spec)
    d = res.to_dict()
    c, sg = d["certified"], d["spec_gains"]
    by_method = {}
    for cand in d["gamma_comparison"]:
        m = cand["method"]
        if m not in by_method or cand["mu_min"] < by_method[m]["mu_min"]:
            by_method[m] = cand
    q = sg["quantities"]
    mu = g["mu"]
    return {
        "published": dict(g),
        "certified_at_published": bool(sg["certified"]),
        "failing_at_published": list(sg["failing"]),
        "mu_min": c["mu_min"], "at_mu": c["at_mu"],
        "beta1_max": c["beta1_max"], "beta2_max": c["beta2_max"], "beta_equal_max": c["beta_equal_max"],
        "mu6_published_betas": c["mu6_spec_betas"],
        "mu_min_default_choices": c["mu_min_default_choices"],
        "gamma_selected": d["network"]["method"], "gamma_floor": d["network"]["lmi_floor"],
        "mu_min_by_gamma": {m: v["mu_min"] for m, v in by_method.items()},
        "mu4": q.get("mu4"), "mu5": q.get("mu5"),
        "ratio_mu_min": c["mu_min"] / mu, "ratio_mu6": c["mu6_spec_betas"] / mu,
        "beta_over_beta_equal_max": g["beta1"] / c["beta_equal_max"] if c["beta_equal_max"] > 0 else math.nan,
        "inputs": d["inputs"], "notes": d["notes"],
        "design": d,
    }
