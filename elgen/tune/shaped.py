"""``elgen tune --certified-only``: the candidates drawn inside the certified set, not rejected outside it.

The optimiser proposes a point of the search box; the shaper maps it into the certified set of its
context (the spec with the proposed values of the keys that enter the certificate's data: network.scale,
trigger.omega.scale, ...; ``elgen.tune.standing`` names the verdict's own keys), with the context's LMI
certificate (the certifier ``elgen design`` uses, at its selected Γ):

* μ: the box [LO, HI] mapped affinely onto [max(LO, μ_min (1 + MARGIN)), HI], μ_min the certificate's at
  β = 0 (nothing below it is certified);
* β1, β2: the proposed vector scaled along its ray by min(1, ρ*/ρ_box), ρ* the largest certified multiple
  of its direction at the mapped μ (β's smaller than a certified pair are certified, the certified set is
  star-shaped in β), ρ_box the largest inside the box.

The optimiser learns in its own box coordinates (the trial's values are what it is told about); the
points simulated and reported are the mapped ones. Contexts where no μ of the box is certified keep the
proposal (it is then rejected by the standing, as without shaping).
"""
from __future__ import annotations

import math

MARGIN = 1e-3            # μ ≥ μ_min (1 + MARGIN), β ≤ (1 − MARGIN) ρ* along the ray


class Shaper:
    def __init__(self, oracle, space):
        self.oracle = oracle
        self.space = {p.key: p for p in space.parameters}
        self.mapped = 0

    def __call__(self, spec, params: dict) -> dict:
        """The proposal ``params`` mapped into the certified set of its context (a new dict)."""
        if spec.controller is None or spec.controller.kind != "constant_gain":
            return dict(params)
        ctx = self.oracle._context(spec.with_overrides(params))
        solver = getattr(ctx, "solvers", {}).get("lmi") if not isinstance(ctx, Exception) else None
        if solver is None:
            return dict(params)
        out = dict(params)
        mu_key, b_keys = "controller.mu", [k for k in ("trigger.beta1", "trigger.beta2") if k in params]
        mu = float(params.get(mu_key, spec.controller.mu))
        if mu_key in params:
            p = self.space[mu_key]
            lo = max(p.lo, ctx.certifiers["lmi"]["mu_min"] * (1 + MARGIN))
            if not math.isfinite(lo) or lo >= p.hi:
                return out                                     # nothing certified in this context's box
            frac = (mu - p.lo) / (p.hi - p.lo)
            mu = lo * (p.hi / lo) ** frac if p.log else lo + frac * (p.hi - lo)
            out[mu_key] = mu
        if b_keys:
            from ..design.inputs import certificate_gains
            _, b1s, b2s = certificate_gains(spec.with_overrides(out))
            d1, d2 = b1s, b2s
            norm = math.hypot(d1, d2)
            if norm > 0:
                u1, u2 = d1 / norm, d2 / norm
                box = min((self.space[k].hi / u) for k, u in zip(("trigger.beta1", "trigger.beta2"), (u1, u2))
                          if k in self.space and u > 0)
                rho = solver.beta_ray_max(mu, (u1, u2), cap=box)
                factor = min(1.0, (1 - MARGIN) * rho / box) if box > 0 else 0.0
                for k in b_keys:
                    out[k] = float(params[k]) * factor
        self.mapped += 1
        return out
