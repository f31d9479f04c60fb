"""``elgen.design(spec)``: dispatch on the controller kind; options come from the spec's [design]."""
from __future__ import annotations

import math

from ..spec import Spec
from .admissible import design_adaptive, design_variable_gain
from .constant_gain import design_constant_gain


def proven_bounds(spec: Spec, budget: float | None = None, progress=None) -> tuple[dict, dict, dict]:
    """(bounds, sources, proofs): k_m, k_M, k_C, k_g proven by elgen.proof over [agent.range]."""
    from ..model.properties import estimate_bounds
    from ..proof import DEFAULT_BUDGET, prove_spec_bounds
    budget = DEFAULT_BUDGET if budget is None else budget
    if spec.mixed:
        return _proven_fleet_bounds(spec, budget, progress)
    proofs = prove_spec_bounds(spec, budget=budget, estimates=estimate_bounds(spec.agent), progress=progress)
    bounds = {k: pb.proven for k, pb in proofs.items()}
    sources = {k: f"proven over [agent.range] ({pb.how}, gap {pb.gap:.2g}, {pb.status})"
               for k, pb in proofs.items()}
    return bounds, sources, proofs


def _proven_fleet_bounds(spec: Spec, budget: float, progress=None) -> tuple[dict, dict, dict]:
    """A mixed fleet: each group's k_m, k_M, k_C, k_g proven (the budget shared), the fleet-wide bound the
    extreme over the groups (smallest k_m, largest k_M, k_C, k_g), naming the group that attains it."""
    from ..proof import fleet_extremes, prove_fleet_bounds
    bounds, sources, proofs = {}, {}, {}
    for name, (b, g) in fleet_extremes(prove_fleet_bounds(spec, budget=budget, progress=progress)).items():
        bounds[name], proofs[name] = b.proven, b
        sources[name] = (f"proven over [agent.range] ({b.how}, gap {b.gap:.2g}, {b.status}; fleet-wide: "
                         f"{g.describe()})")
    return bounds, sources, proofs


def design(spec: Spec, *, gamma: str | None = None, optimize: bool | None = None, rho3: str | None = None,
           bounds: dict | None = None, prove: bool = False, budget: float | None = None, progress=None,
           certifiers=None):
    """Gains certified by the paper's theorems for this spec (ConstantGainDesign or AdmissibilityDesign).

    gamma: 'auto' | 'mmatrix' | 'lmi' (constant gain; default [design] gamma or 'auto');
    optimize: optimise the free choices (default [design] optimize or True);
    rho3: 'schur' (default) | 'sharp' | 'paper' lower bound of V in ‖v‖; bounds: k_m, k_M, k_C, k_g overriding the estimates;
    prove: use bounds proven by elgen.proof within ``budget`` seconds (the certificates can then be
    'proven' rather than 'conditional'); certifiers: some of ('corollary2', 'direct', 'lmi') (default:
    [design] certifiers, else all three).
    Raises SpecError (naming the key) for specs the design cannot use.
    """
    if spec.controller is None:
        raise spec.sources.error("controller", "elgen design needs a [controller] table (kind = constant_gain, "
                                 "variable_gain or adaptive, with its gains)")
    kind = spec.controller.kind
    if kind != "constant_gain":
        extra = [k for k in spec.design_options.given] + (["gamma"] if gamma is not None else []) + \
            (["rho3"] if rho3 is not None else [])
        if extra:
            raise spec.sources.error(f"design.{extra[0]}", f"applies only to controller.kind = 'constant_gain' "
                                     f"(this spec's controller is '{kind}')")
    sources, proofs = None, None
    if prove:
        bounds, sources, proofs = proven_bounds(spec, budget, progress)
    res = _design(spec, kind, gamma, optimize, rho3, bounds, sources, proofs, certifiers)
    why = _rule_note(spec)
    if why and hasattr(res, "notes"):
        res.notes = list(res.notes) + [why]
    return res


def _rule_note(spec) -> str | None:
    """The paper's certificates are for its static rules with updates applied at the event."""
    tr, why = spec.trigger, []
    if tr is None:
        return None
    if tr.kind == "dynamic":
        why.append("a dynamic rule (certified here: its static mixed rule)")
    elif tr.kind == "custom":
        why.append("a custom rule (certified here: none of its own; the figures are the paper's)")
    if tr.period:
        why.append("periodic evaluation")
    if spec.link is not None and (spec.link.delay_max > 0 or spec.link.loss > 0):
        why.append("a delaying or lossy link")
    if not why:
        return None
    return ("this spec has " + ", ".join(why) + ": the paper's certificate assumes continuously monitored "
            "static triggers and updates applied at their events, so the verdict on the spec's gains does not "
            "cover it")


PRICE_GAP = 0.02   # a proven bound further than this above (k_m: below) its attained value: the design gives the price


def _proof_price(spec, gamma, optimize, rho3, proofs, certifiers, res) -> dict | None:
    """What the proofs' gaps cost: μ_min with the proven bounds beside μ_min with the values the proofs attained at
    points (their other end, which a converged proof approaches), when a gap exceeds PRICE_GAP; else None."""
    loose = {n: p for n, p in proofs.items() if p.gap > PRICE_GAP}
    if not loose:
        return None
    attained = {n: p.attained for n, p in proofs.items()}
    sources = {n: f"attained at a point by the proof of {n} (the other end of its enclosure)" for n in attained}
    other = design_constant_gain(spec, gamma=gamma, optimize=optimize, rho3=rho3, bounds=attained,
                                 bound_sources=sources, certifiers=certifiers)
    fin = lambda x: float(x) if math.isfinite(x) else None      # noqa: E731  (JSON: no inf)
    ratio = res.mu_min / other.mu_min if math.isfinite(res.mu_min) and other.mu_min > 0 else math.inf
    return {"mu_min_proven": fin(res.mu_min), "mu_min_attained": fin(other.mu_min), "ratio": fin(ratio),
            "gap_above": PRICE_GAP,
            "bounds": {n: {"proven": fin(p.proven), "attained": p.attained, "gap": fin(p.gap), "status": p.status}
                       for n, p in loose.items()}}


def _price_note(price: dict) -> str:
    f = lambda x: "none" if x is None else f"{x:.6g}"      # noqa: E731
    which = ", ".join(f"{n} {b['attained']:.6g} -> proven {f(b['proven'])} ({b['status']})"
                      for n, b in price["bounds"].items())
    return (f"the proofs' price: mu_min = {f(price['mu_min_proven'])} with the proven bounds, "
            f"{f(price['mu_min_attained'])} with the values attained at points ({which}; ratio "
            f"{f(price['ratio'])}); tighter proofs (a larger --budget, --jobs) move it towards the latter, which "
            "is conditional, not certified")


def _design(spec, kind, gamma, optimize, rho3, bounds, sources, proofs, certifiers):
    if kind == "constant_gain":
        res = design_constant_gain(spec, gamma=gamma, optimize=optimize, rho3=rho3, bounds=bounds,
                                   bound_sources=sources, certifiers=certifiers)
        if proofs is not None:
            res.proof_price = _proof_price(spec, gamma, optimize, rho3, proofs, certifiers, res)
            if res.proof_price is not None:
                res.notes.append(_price_note(res.proof_price))
            if all(proofs[k].every_q for k in ("k_m", "k_M", "k_C")):
                res.notes = [n if not n.startswith("the certified set") else
                             n.split(" leaves the operating range")[0] + " may leave [agent.range]: harmless, the "
                             "proven k_m, k_M, k_C hold for every q (periodic coordinates over a full turn, or "
                             "the structure of M)" for n in res.notes]
            for name, pb in proofs.items():
                if pb.declared_status in ("contradicted", "not proven"):
                    res.notes.append(f"declared {name} = {pb.declared:.7g} is {pb.declared_status} by the proof "
                                     f"(proven bound {pb.proven:.7g}); the proven bound is used")
        return res
    if kind == "variable_gain":
        return design_variable_gain(spec, bounds)
    return design_adaptive(spec)
