"""``elgen design SPEC``: gains certified by the paper's theorems, and a verdict on the spec's own gains."""
from __future__ import annotations

import math

from .common import add_spec_argument, load, print_json, print_table


def register(sub) -> None:
    p = sub.add_parser("design", help="certified gains from the paper's inequalities; checks the spec's gains",
                       description="Constant-gain controller: the repaired Appendix-B chain (smallest certified mu, "
                                   "largest certified beta1, beta2, every intermediate quantity). Variable-gain and "
                                   "adaptive controllers: admissibility of the gains and the graph conditions. "
                                   "Exit 1 with --strict when the spec's gains are not certified, 2 on bad input. "
                                   "See docs/gain-design.md.")
    add_spec_argument(p)
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--strict", action="store_true", help="exit 1 when the spec's gains are not certified")
    p.add_argument("--gamma", choices=("auto", "mmatrix", "lmi"), default=None,
                   help="Gamma for the constant-gain certificate (default: [design] gamma, else auto = the one "
                        "giving the smaller mu_min)")
    p.add_argument("--prove", action="store_true",
                   help="use k_m, k_M, k_C, k_g proven by validated branch-and-bound (as elgen check --prove) "
                        "instead of estimates, so that the certificates' standing can be 'proven'")
    p.add_argument("--budget", type=float, default=None, metavar="SECONDS",
                   help="wall time for those proofs (default 120)")
    p.add_argument("--recommend", action="store_true",
                   help="search the certified gains of least price F = max(events/E0, time/T0, peak|tau|/P0) "
                        "against the spec's own gains (network.scale, controller.mu, trigger.beta1/2, "
                        "trigger.omega.scale), each point simulated (dopri5); proves the bounds first unless "
                        "--no-prove. Exit 1 when no certified point fits the torque budget")
    p.add_argument("--tau-max", default=None, metavar="T",
                   help="torque budget for --recommend: a number or one per joint (comma-separated); default "
                        "[agent] tau_max")
    p.add_argument("--horizon", type=float, default=150.0, metavar="T",
                   help="simulated time per --recommend run (default 150)")
    p.add_argument("--evaluations", type=int, default=40, metavar="N",
                   help="points --recommend certifies and simulates (default 40)")
    p.add_argument("--no-prove", action="store_true",
                   help="--recommend with the estimated (or declared) bounds: standing conditional")
    p.add_argument("--certifiers", default=None, metavar="LIST",
                   help="the arguments of Part 2 to search, comma-separated: corollary2, direct, lmi (default: "
                        "[design] certifiers, else all three)")
    p.set_defaults(run=run)


def _f(x, digits: int = 6) -> str:
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, float)):
        if isinstance(x, float) and math.isnan(x):
            return "undefined"
        return f"{x:.{digits}g}"
    return str(x)


def _rows_table(rows) -> list:
    return [(r.name, r.label, _f(r.value), r.sense, _f(r.bound), _f(r.margin, 3), "yes" if r.holds else "NO")
            for r in rows]


HEAD = ["inequality", "label", "value", "", "bound", "margin", "holds"]


def _print_constant_gain(spec, res) -> None:
    from ..design.constant_gain import QUANTITY_LABELS
    from ..design.lmi import QUANTITIES as LMI_QUANTITIES
    from ..design.result import CERTIFIER_NAMES
    LMI_LABELS = {k: (sym, what) for k, sym, what in LMI_QUANTITIES}
    inp, g = res.inputs, res.gamma
    print(f"spec {spec.name}: constant_gain controller (Theorem theorem:directed_main_MI), {spec.n} followers, "
          f"dof {spec.dof}")
    src = inp.sources
    print("inputs: " + ", ".join(f"{k} = {_f(getattr(inp, k))} ({src.get(k, '')})" for k in
                                 ("k_m", "k_M", "k_C", "k_g", "k_a", "k_b", "omega_bar0", "delta")))
    print(f"Gamma ({g.method}{'' if g.floor is None else f', LMI floor {g.floor:g}'}): "
          f"gamma = [{', '.join(_f(x, 4) for x in g.choice.gamma)}]")
    print(f"  lambda_min(Q) = {_f(g.lambda_min_Q)}, lambda_max(Q) = {_f(g.lambda_max_Q)}, gamma_min = "
          f"{_f(g.gamma_min)}, gamma_max = {_f(g.gamma_max)}, ||L22|| = {_f(g.norm_L22)}, ||Gamma L22|| = "
          f"{_f(g.norm_Gamma_L22)}, ||Q^-1|| = {_f(g.norm_Q_inv)}, ||Gamma^1/2 Q^-1 Gamma^1/2|| = {_f(g.norm_S)}\n")
    certs = list(res.certifiers)
    print_table([(c["method"], "-" if c["lmi_floor"] is None else _f(c["lmi_floor"]), _f(c["lambda_min_Q"]),
                  _f(c["gamma_min"]), *[_f(c["mu_min_by_certifier"][k]) for k in certs], _f(c["mu_min"]))
                 for c in res.gamma_comparison],
                ["Gamma", "LMI floor", "lambda_min(Q)", "gamma_min", *[f"mu_min ({_CERT_SHORT[k]})" for k in certs],
                 "mu_min"],
                title=f"Gamma candidates (mu_min at beta1 = beta2 = 0; selection: {res.gamma_method}):")
    cert = res.mu_min_certificate
    ch = cert.choices if cert else None
    print(f"certified (rho3 = {res.rho3}, free choices {'optimised' if res.optimized else 'fixed'}; certifiers: "
          f"{', '.join(CERTIFIER_NAMES[k] for k in certs)}):")
    if ch is None or not math.isfinite(res.mu_min):
        print("  no mu is certified with these data and free choices\n")
    else:
        ds, dx, dy = res.default_choices
        others = "; ".join(f"{_CERT_SHORT[k]}: {_f(v['mu_min'])}" for k, v in res.certifiers.items()
                           if k != cert.certifier)
        free = _choices_text(cert)
        print(f"  mu_min = {_f(res.mu_min)}  (beta1 = beta2 -> 0; certifier: {CERTIFIER_NAMES[cert.certifier]}"
              f"{'; ' + others if others else ''}; {free})")
        print(f"  certificate at mu = {_f(cert.gains[0], 9)} = mu_min (1 + {cert.margin:g}) (safety margin inside "
              f"the bisection boundary): {_standing_text(cert)}")
        dm = res.mu_min_default_choices
        print(f"  with split = {_f(ds)}, theta_x = {_f(dx)}, theta_y = {_f(dy)}: mu_min = "
              f"{_f(dm) if math.isfinite(dm) else 'none (not certifiable)'}")
        b1s, b2s = res.inputs.beta1, res.inputs.beta2
        m6 = res.mu6_spec_betas
        print(f"  mu*_6 for the spec's beta1 = {_f(b1s)}, beta2 = {_f(b2s)}: "
              f"{_f(m6) if math.isfinite(m6) else 'none (not certifiable)'}")
        print(f"  at mu = {_f(res.at_mu)}: beta1_max = {_f(res.beta1_max)} (beta2 = 0), beta2_max = "
              f"{_f(res.beta2_max)} (beta1 = 0), beta_equal_max = {_f(res.beta_equal_max)} (beta1 = beta2)")
        for k, label in (("beta1", "beta1_max"), ("beta2", "beta2_max"), ("beta_eq", "beta_equal_max")):
            c = res.beta_certificates.get(k)
            if c is not None:
                print(f"    {label}: certifier {_CERT_SHORT[c.certifier]}, certificate at (1 - {c.margin:g}) x the "
                      f"bound: {_standing_text(c)}")
        print()
        q = cert.quantities
        labels = LMI_LABELS if cert.certifier == "lmi" else QUANTITY_LABELS
        what = "the LMI certificate" if cert.certifier == "lmi" else "the chain"
        print_table([(labels[k][0], _f(v), labels[k][1]) for k, v in q.items() if k in labels],
                    ["quantity", "value", "meaning"], title=f"{what} at the certificate mu = {_f(cert.gains[0], 9)}:")
    mu, b1, b2 = res.spec_certificate.gains
    print_table(_rows_table(res.rows), HEAD,
                title=f"inequalities at the spec's gains mu = {_f(mu)}, beta1 = {_f(b1)}, beta2 = {_f(b2)} "
                      f"(best free choices; certifier {CERTIFIER_NAMES[res.spec_certificate.certifier]}; every row "
                      f"decided by validated arithmetic):")
    ap = res.as_printed
    if ap["failures"]:
        print("as printed (Appendix B), the chain breaks for these data:")
        for f in ap["failures"]:
            print(f"  - {f}")
        print()
    for n in res.notes:
        print(f"note: {n}")
    print(f"standing: {res.standing}" + (f" (not proven: {', '.join(res.unproven)}; `elgen design --prove` proves "
                                           "the bounds over [agent.range])" if res.unproven else
                                           " (every input proven, every row proven by validated arithmetic)"))
    if res.certified:
        print(f"verdict: the spec's gains ARE certified (mu = {_f(mu)} >= mu_min = {_f(res.mu_min)}; certifier "
              f"{CERTIFIER_NAMES[res.spec_certificate.certifier]}; {res.spec_certificate.standing})")
    else:
        fails = ", ".join(r.name for r in res.rows if not r.holds)
        miss = f"mu = {_f(mu)} is {_f(res.mu_min / mu, 3)}x below mu_min = {_f(res.mu_min)}" \
            if math.isfinite(res.mu_min) and mu < res.mu_min else f"mu = {_f(mu)}"
        m6 = res.mu6_spec_betas
        if math.isfinite(m6) and mu < m6:
            miss += f"; its beta's need mu >= mu*_6 = {_f(m6)}"
        print(f"verdict: the spec's gains are NOT certified: {miss}; at mu = {_f(res.at_mu)} the certified "
              f"beta's are beta1 <= {_f(res.beta1_max)}, beta2 <= {_f(res.beta2_max)}, beta1 = beta2 <= "
              f"{_f(res.beta_equal_max)} (spec: {_f(b1)}, {_f(b2)}); failing: {fails}")


_CERT_SHORT = {"corollary2": "Corollary 2", "direct": "direct", "lmi": "LMI"}


def _choices_text(cert) -> str:
    skip = {"direct": ("split",), "lmi": ()}.get(cert.certifier, ())
    return ", ".join(f"{k} = {_f(v, 4)}" for k, v in zip(cert.choice_names, cert.choices) if k not in skip)


def _standing_text(cert) -> str:
    if not cert.holds:
        return "NOT proven (" + ", ".join(cert.failing) + ")"
    if cert.unproven:
        return "every row proven; standing conditional on " + ", ".join(cert.unproven)
    return "every row proven; standing proven"


def _print_admissibility(spec, res) -> None:
    print(f"spec {spec.name}: {res.controller} controller, {spec.n} followers: {res.admissible}\n")
    print_table(_rows_table(res.rows), HEAD)
    for n in res.notes:
        print(f"note: {n}")
    print("verdict: the spec's gains ARE admissible" if res.certified else
          "verdict: the spec's gains are NOT admissible: " + ", ".join(r.name for r in res.rows if not r.holds))


def _tau_max(text: str | None, p: int):
    from ..errors import SpecError
    if text is None:
        return None
    try:
        vals = [float(x) for x in str(text).split(",")]
    except ValueError:
        raise SpecError(f"expected a number or {p} comma-separated numbers, got {text!r}", key="--tau-max") from None
    if len(vals) not in (1, p) or not all(math.isfinite(v) and v > 0 for v in vals):
        raise SpecError(f"expected one positive number or {p} (one per joint), got {text!r}", key="--tau-max")
    return vals if len(vals) > 1 else vals[0]


def _recommend(args, spec) -> int:
    from ..design.api import proven_bounds
    from ..errors import SpecError
    from ..tune.price import recommend
    from .common import say
    if not (math.isfinite(args.horizon) and args.horizon > 0):
        raise SpecError(f"expected a positive horizon, got {args.horizon:g}", key="--horizon")
    if args.evaluations < 1:
        raise SpecError(f"expected at least 1 evaluation, got {args.evaluations}", key="--evaluations")
    kind = spec.controller.kind if spec.controller is not None else None
    if kind != "constant_gain":
        gains = {"controller.kind": kind}
        text = (f"{kind}: the theorem admits every positive gain (elgen design states the conditions); there is no "
                "certificate to pay for, the recommendation is the spec's own gains")
        if args.json:
            print_json({"spec": spec.name, "recommended": {"gains": gains, "standing": "admissible", "price": 1.0},
                        "note": text})
        else:
            print(f"spec {spec.name}: {text}")
        return 0
    tau = _tau_max(args.tau_max, spec.dof)
    if spec.trigger is None or spec.trigger.kind not in ("mixed", "state", "time"):
        raise SpecError("--recommend certifies the paper's triggers (mixed, state, time); this spec's is "
                        f"'{spec.trigger.kind if spec.trigger else None}'", key="trigger.kind")
    bounds = sources = None
    if not args.no_prove and not spec.mixed:
        bounds, sources, _ = proven_bounds(spec, args.budget, progress=None if args.json else say)
    certifier = "lmi"
    if args.certifiers is not None:
        from ..spec.schema import parse_certifiers
        names = parse_certifiers(args.certifiers, lambda m: SpecError(m, key="--certifiers"))
        if len(names) != 1:
            raise SpecError("--recommend searches with one certifier: give one of corollary2, direct, lmi",
                            key="--certifiers")
        certifier = names[0]
    rec = recommend(spec, horizon=args.horizon, tau_max=tau, evaluations=args.evaluations, bounds=bounds,
                    bound_sources=sources, progress=not args.json, certifier=certifier)
    path = str(args.spec)
    if args.json:
        print_json(rec.to_dict(path))
        return 0 if rec.found else 1
    _print_recommendation(spec, rec, path, mixed_note=spec.mixed and not args.no_prove)
    return 0 if rec.found else 1


def _print_recommendation(spec, rec, path, mixed_note=False) -> None:
    ref = rec.reference
    g = ", ".join(f"{k} = {_f(v)}" for k, v in ref.gains.items())
    from ..design.result import CERTIFIER_NAMES
    print(f"spec {spec.name}: the certified gains of least price ({CERTIFIER_NAMES[rec.certifier]}; dopri5 over "
          f"{rec.horizon:g} s, "
          f"consensus tolerance {_f(spec.simulation.consensus_tol)}"
          + (f"; torque budget {', '.join(_f(x) for x in rec.tau_max)}" if rec.tau_max else "") + ")")
    print(f"  reference, the spec's gains ({g}): {ref.events:.0f} events to consensus, consensus at "
          f"{_f(ref.consensus_time)} s, peak |tau| {_f(ref.peak)}" + ("" if ref.reached else " (no consensus)"))
    ok = [c for c in rec.evaluations if c.certified and c.status == "ok" and math.isfinite(c.price)]
    rows = sorted(ok, key=lambda c: c.price)[:8]
    print_table([(_f(c.kappa, 4), _f(c.mu, 4), _f(c.mu_factor, 3), _f(c.beta, 4), _f(c.omega_scale, 3), c.gamma,
                  _f(c.events), _f(c.consensus_time, 5), _f(c.peak, 4), _f(c.price, 3),
                  "yes" if c.over_budget else "") for c in rows],
                ["kappa", "mu", "mu/mu_min", "beta", "omega scale", "Gamma", "events", "t_consensus", "peak |tau|",
                 "F", "over budget"],
                title=f"best certified points ({len(rec.evaluations)} evaluated, {len(ok)} certified and run to "
                      f"consensus, {rec.wall_time_s:.0f} s):")
    for n in rec.notes:
        print(f"note: {n}")
    if mixed_note:
        print("note: a mixed fleet's bounds are not proven here (declared or estimated per group): standing "
              "conditional")
    b = rec.best
    if b is None:
        close = rec.to_dict(path)["closest"]
        why = close["why"] if close else "nothing evaluated"
        print(f"no certified point within the budget: the closest is {close['gains'] if close else '-'} ({why})")
        return
    r = b.ratios
    print(f"recommended ({b.standing}; Gamma {b.gamma}, mu_min = {_f(b.mu_min)} at this scale and offset):")
    print("  " + ", ".join(f"{k} = {_f(v)}" for k, v in b.gains().items()))
    print(f"  events to consensus {_f(b.events)} (x{_f(r['events'], 3)}), consensus at {_f(b.consensus_time)} s "
          f"(x{_f(r['time'], 3)}), peak |tau| {_f(b.peak, 4)} (x{_f(r['torque'], 3)}): price F = {_f(b.price, 3)}")
    print(f"  binding (beta just past it): {'; '.join(b.binding)}")
    if b.standing != "proven":
        print(f"  standing {b.standing}: not proven: {', '.join(rec.unproven)}")
    print(f"run it:\n  {rec.command(path)}")


def run(args) -> int:
    from ..design import ConstantGainDesign, design
    from ..errors import SpecError
    from .common import say
    if args.recommend:
        if args.budget is not None and not (0 < args.budget < float("inf")):
            raise SpecError(f"expected a positive number of seconds, got {args.budget:g}", key="--budget")
        return _recommend(args, load(args))
    if args.tau_max is not None or args.no_prove:
        raise SpecError("--tau-max and --no-prove apply only with --recommend",
                        key="--tau-max" if args.tau_max is not None else "--no-prove")
    if args.budget is not None and not args.prove:
        raise SpecError("--budget applies only with --prove", key="--budget")
    if args.budget is not None and not (0 < args.budget < float("inf")):
        raise SpecError(f"expected a positive number of seconds, got {args.budget:g}", key="--budget")
    certifiers = None
    if args.certifiers is not None:
        from ..spec.schema import parse_certifiers
        certifiers = parse_certifiers(args.certifiers, lambda m: SpecError(m, key="--certifiers"))
    spec = load(args)
    res = design(spec, gamma=args.gamma, prove=args.prove, budget=args.budget, progress=None if args.json else say,
                 certifiers=certifiers)
    if args.json:
        print_json(res.to_dict())
    elif isinstance(res, ConstantGainDesign):
        _print_constant_gain(spec, res)
    else:
        _print_admissibility(spec, res)
    return 1 if args.strict and not res.certified else 0
