"""``elgen verify RUN_DIR|SPEC``: the proofs' Lyapunov claims along a trajectory and in state space."""
from __future__ import annotations

import textwrap
from pathlib import Path

from ..errors import SpecError
from .common import print_json, print_table


def register(sub) -> None:
    p = sub.add_parser("verify", help="Lyapunov checks along trajectories and in state space",
                       description="Check what the stability proof of the spec's controller claims (Section III "
                                   "eq. Vdot and its bounds, Appendix B eq. cond_mu_Va and eq. p_uv_def, Section V "
                                   "eq. r6 and r8) along a run (a run folder, or a spec that is simulated first) "
                                   "and by a multi-start search for counterexamples over a box of states with the "
                                   "trigger errors in the trigger set. Exit 1 when a claim fails.")
    p.add_argument("target", metavar="RUN_DIR|SPEC", help="a run folder of elgen simulate, or a spec file")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a spec key for the claims (with a run folder the run's data stay as they are)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--no-search", action="store_true", help="skip the state-space search")
    p.add_argument("--starts", type=int, default=8, help="local searches per claim (default 8)")
    p.add_argument("--box", choices=["auto", "trajectory", "range"], default="auto",
                   help="state-space box: the visited states (widened) or the operating range (default: "
                        "trajectory when there is one)")
    p.add_argument("--method", choices=["rk4", "dopri5"], default=None, help="when simulating a spec")
    p.add_argument("--t-end", type=float, default=None, metavar="T", help="when simulating a spec")
    p.add_argument("--mu-bar", type=float, default=None, help="variable gain: the constant mu_bar in V3")
    p.add_argument("--plots", default=None, metavar="DIR",
                   help="folder for lyapunov.png (default: <run folder>/verify, or none for a spec)")
    p.set_defaults(run=run)


def _at(row) -> str:
    if row.at is None:
        return ""
    if isinstance(row.at, dict):
        return f"t = {row.at['t']:.4g} (state below)"
    return f"t = {row.at:.6g}"


def run(args) -> int:
    import numpy as np

    from ..verify import verify
    if args.starts < 1:
        raise SpecError(f"--starts must be >= 1, got {args.starts}", file="command line", key="--starts")
    target = Path(args.target)
    plots = args.plots
    if plots is None and target.is_dir():
        plots = target / "verify"
    rep = verify(target, overrides=args.overrides, search=not args.no_search, starts=args.starts, box=args.box,
                 method=args.method, t_end=args.t_end, mu_bar=args.mu_bar, plots=plots)
    if args.json:
        print_json(rep.to_dict())
        return 0 if rep.ok else 1
    print(f"spec {rep.spec}: {rep.controller} controller, {rep.trigger} trigger"
          + (f", run {rep.run}" if rep.run else ""))
    consts = ", ".join(f"{k} = {np.round(v, 6).tolist() if isinstance(v, list) else (round(v, 6) if isinstance(v, float) else v)}"
                       for k, v in rep.constants.items() if k in ("mu_bar", "a", "chi", "gamma", "gamma_method",
                                                                  "lambda_min_Q", "omega_integral"))
    if consts:
        print(f"constants: {consts}")
    if rep.box:
        print(f"state-space box: {rep.box['source']}, t in [{rep.box['t'][0]:g}, {rep.box['t'][1]:g}]")
    print()
    rows = []
    for r in rep.rows:
        status = r.status or ("holds" if r.holds else ("fails (as printed)" if r.informational else "FAILS"))
        rows.append((r.where, r.claim, r.label, status, f"{r.margin:.3g}", _at(r),
                     textwrap.shorten(r.note, 60, placeholder=" ...")))
    print_table(rows, ["where", "claim", "equation", "status", "worst margin", "at", "note"])
    for r in rep.failures:
        print(f"FAILED {r.where}: {r.title} (eq. {r.label}), worst relative margin {r.margin:.3g}")
        if isinstance(r.at, dict):
            for k, v in r.at.items():
                print(f"    {k} = {np.round(v, 6).tolist() if not isinstance(v, float) else round(v, 6)}")
        elif r.at is not None:
            print(f"    at t = {r.at:.6g}")
    if rep.failures and rep.controller == "constant_gain" and any(r.claim == "v_positive_definite"
                                                                   for r in rep.failures):
        print("    (eq. cond_mu_Va needs mu large enough for V to be positive definite: see elgen design)")
    for p in rep.plots:
        print(f"plot: {p}")
    print("all claims hold" if rep.ok else f"{len(rep.failures)} claim check(s) failed")
    return 0 if rep.ok else 1
