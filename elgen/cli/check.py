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
    p.add_argument("--prove", action="store_true",
                   help="also prove k_m, k_M, k_C, k_g over the operating range (validated interval "
                        "branch-and-bound; docs/proofs.md)")
    p.add_argument("--budget", type=float, default=None, metavar="SECONDS",
                   help="wall time for the proofs of all four bounds (default 120); on expiry the best "
                        "proven bounds are reported with their gap")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="processes that bound boxes in the proofs (default 1); with --prove")
    p.set_defaults(run=run)


def _check_budget(args) -> None:
    from ..errors import SpecError
    if args.jobs is not None:
        if not args.prove:
            raise SpecError("--jobs applies only with --prove", key="--jobs")
        if args.jobs < 1:
            raise SpecError(f"expected a positive number of processes, got {args.jobs}", key="--jobs")
    if args.budget is None:
        return
    if not args.prove:
        raise SpecError("--budget applies only with --prove", key="--budget")
    if not (args.budget > 0 and args.budget < float("inf")):
        raise SpecError(f"expected a positive number of seconds, got {args.budget:g}", key="--budget")


def _print_proof(report) -> None:
    """The proven bounds' table (a mixed fleet: one per group, then the fleet-wide extremes)."""
    tables = [(None, report.proof)] if not report.proof_groups else list(report.proof_groups)
    jobs = max((pb.jobs for _, pbs in tables for pb in pbs.values()), default=1)
    for g, proof in tables:
        rows = []
        for name, pb in proof.items():
            rows.append((name, "lower" if pb.sense == "lower" else "upper", _g(pb.estimate), _g(pb.attained),
                         _g(pb.proven), f"{pb.gap:.2e}" if pb.gap < float("inf") else "inf", str(pb.boxes),
                         f"{pb.seconds:.2f}", f"{pb.peak_mb:.0f}" if pb.peak_mb else "-", pb.status, pb.how,
                         "-" if pb.declared is None else f"{pb.declared:.7g} ({pb.declared_status})"))
        who = "" if g is None else f"{g.describe()}: "
        print_table(rows, ["bound", "proves", "estimate", "attained", "proven", "gap", "boxes", "time [s]",
                           "peak [MB]", "status", "method", "declared"],
                    title=f"{who}proven bounds (validated over the operating range, budget "
                          f"{report.proof_budget:g} s{' for the fleet' if g is not None else ''}"
                          f"{f', {jobs} processes' if jobs > 1 else ''}):")
    if report.proof_groups:
        from ..proof import fleet_extremes
        ext = fleet_extremes(report.proof_groups)
        print("fleet-wide proven bounds: " + ", ".join(f"{n} = {pb.proven:.7g} ({g.describe()})"
                                                       for n, (pb, g) in ext.items()))


def _g(x) -> str:
    return "-" if x is None else f"{x:.7g}"


def run(args) -> int:
    from ..check import check
    from .common import say
    _check_budget(args)
    spec = load(args)
    report = check(spec, samples=args.samples, starts=args.starts, prove=args.prove, budget=args.budget,
                   progress=None if args.json else say, jobs=args.jobs or 1)
    if args.json:
        print_json(report.to_dict())
    else:
        kind = spec.controller.kind if spec.controller else '-'
        if report.groups:
            print(f"spec {spec.name}: a mixed fleet of {len(report.groups)} follower groups, {spec.n} followers, "
                  f"controller {kind}")
        for g, _ in report.groups or [(None, None)]:
            m = spec.agent if g is None else spec.group_model(g)
            who = "" if g is None else f"{g.describe()}: "
            if g is None:
                print(f"spec {spec.name}: agent '{m.name}' (dof {m.dof}, {m.n_params} parameters), "
                      f"{spec.n} followers, controller {kind}")
            else:
                print(f"{who}agent '{m.name}' (dof {m.dof}, {m.n_params} parameters)")
            rng = ", ".join(f"{c} in [{lo:.4g}, {hi:.4g}]" for c, (lo, hi) in zip(m.coordinates, m.range_q))
            print(f"  operating range: {rng}{'  (default: no [agent.range] given)' if m.range_default else ''}")
        print()
        rows = [(r.label, r.name, r.value, r.status.upper() if r.status == "fail" else r.status,
                 textwrap.shorten(r.detail, 110, placeholder=" ...")) for r in report.rows]
        print_table(rows, ["", "property", "value", "status", "detail"])
        if report.proof is not None:
            _print_proof(report)
        fails = [r for r in report.rows if r.status == "fail"]
        if fails:
            print(f"{len(fails)} check(s) FAILED:")
            for r in fails:
                print(f"  - {r.label} {r.name}: {r.detail}")
        else:
            print("all checks passed")
    return 0 if report.ok else 1
