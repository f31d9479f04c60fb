"""``elgen check SPEC``: model properties P1–P6 and graph conditions; exit 1 when one fails."""
from __future__ import annotations

import textwrap

from .common import add_spec_argument, load, print_json, print_table


def register(sub) -> None:
    p = sub.add_parser("check", help="model properties P1-P6 and graph conditions",
                       description="Check the agent model (P1-P6 over the operating range, with estimates of "
                                   "k_m, k_M, k_C, k_g) and the sensing graph (Lemma lem5). Exit 1 when a "
                                   "property fails, 2 on bad input.")
    add_spec_argument(p)
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--starts", type=int, default=8, help="local optimisations per bound (default 8)")
    p.add_argument("--samples", type=int, default=2000, help="random states seeding them (default 2000)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..check import check
    spec = load(args)
    report = check(spec, samples=args.samples, starts=args.starts)
    if args.json:
        print_json(report.to_dict())
    else:
        m = spec.agent
        print(f"spec {spec.name}: agent '{m.name}' (dof {m.dof}, {m.n_params} parameters), "
              f"{spec.n} followers, controller {spec.controller.kind if spec.controller else '-'}")
        rng = ", ".join(f"{c} in [{lo:.4g}, {hi:.4g}]" for c, (lo, hi) in zip(m.coordinates, m.range_q))
        print(f"operating range: {rng}{'  (default: no [agent.range] given)' if m.range_default else ''}\n")
        rows = [(r.label, r.name, r.value, r.status.upper() if r.status == "fail" else r.status,
                 textwrap.shorten(r.detail, 110, placeholder=" ...")) for r in report.rows]
        print_table(rows, ["", "property", "value", "status", "detail"])
        fails = [r for r in report.rows if r.status == "fail"]
        if fails:
            print(f"{len(fails)} check(s) FAILED:")
            for r in fails:
                print(f"  - {r.label} {r.name}: {r.detail}")
        else:
            print("all checks passed")
    return 0 if report.ok else 1
