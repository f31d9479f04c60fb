"""``elgen tune SPEC --vary KEY=LO:HI ...``: a seeded multi-objective search over gains and trigger parameters,
with the certificate's standing on every point, the Pareto front and a recommended point."""
from __future__ import annotations

import math
import shlex
import sys
from pathlib import Path

from ..errors import SpecError
from .common import add_spec_argument, load, print_json, print_table

OBJECTIVES = "events, consensus_time, min_inter_event_time, peak_input, peak_budget, final_error, final_velocity"


def register(sub) -> None:
    p = sub.add_parser("tune", help="performance-aware gain search: Pareto front, certificate standing, "
                                    "recommended gains",
                       description="Search the controller gains and trigger parameters of SPEC (each --vary an "
                                   "interval) for the trade-off between the objectives, each candidate one "
                                   "simulation on the compiled library, run on Dask as elgen sweep runs (resumable: "
                                   "rerun the same command). Every point gets the certificate's standing from elgen "
                                   "design. Prints the Pareto front and a recommended point under the constraints. "
                                   "Exit 0 with a recommendation, 1 when no point meets the constraints, 2 bad "
                                   "input, 3 runs that ended in 'error' (rerun to retry) or a build/cluster "
                                   "failure, 130 interrupted (rerun to resume). See docs/tune.md.")
    add_spec_argument(p)
    p.add_argument("--vary", action="append", default=[], metavar="KEY=LO:HI",
                   help="an interval of a controller gain or trigger parameter: LO:HI (uniform) or LO:HI:log; "
                        "repeat for several keys")
    p.add_argument("--objective", default="events,consensus_time", metavar="LIST",
                   help=f"comma-separated objectives (default events,consensus_time); any of {OBJECTIVES}")
    p.add_argument("--constraint", action="append", default=[], metavar="KEY<=VALUE",
                   help="a summary quantity's bound, KEY<=VALUE or KEY>=VALUE (repeatable), e.g. consensus_time<=60")
    p.add_argument("--horizon", type=float, default=None, metavar="T",
                   help="simulated time per candidate (default: the spec's simulation.t_end)")
    p.add_argument("--tol", type=float, default=None, metavar="TOL",
                   help="consensus tolerance (default: the spec's simulation.consensus_tol, 1e-3)")
    p.add_argument("--samples", type=int, default=60, metavar="N",
                   help="candidates to simulate (default 60; rounded up to whole batches)")
    p.add_argument("--batch", type=int, default=10, metavar="B",
                   help="candidates asked of the optimiser at a time (default 10; part of the search's identity)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the sampler and of the draws (default 0)")
    p.add_argument("--sampler", choices=["tpe", "nsga2"], default="tpe",
                   help="optuna's multi-objective TPE (default) or NSGA-II (one generation per batch)")
    p.add_argument("--method", choices=["rk4", "dopri5"], default="dopri5", help="integrator (default dopri5)")
    p.add_argument("--random", action="append", default=[], metavar="KEY=LO:HI",
                   help="robustness: run each candidate on --draws random values of KEY (e.g. initial.q=-1:1)")
    p.add_argument("--random-graph", type=float, default=None, metavar="DENSITY",
                   help="robustness: a random follower digraph per draw (spanning tree from the leader plus "
                        "each other edge with probability DENSITY)")
    p.add_argument("--undirected-graph", action="store_true", help="make the random follower graphs undirected")
    p.add_argument("--draws", type=int, default=None, metavar="R",
                   help="random draws per candidate (default 8 with --random/--random-graph); the same draws "
                        "for every candidate")
    p.add_argument("--robust", default=None, metavar="worst|median|Q",
                   help="how a candidate's draws combine into one value per objective: the worst (default), "
                        "the median, or the Q-quantile from best to worst (e.g. 0.9)")
    p.add_argument("--tau-max", default=None, metavar="T",
                   help="torque budget: a number or one per joint (comma-separated); sets [agent] tau_max and adds "
                        "the constraint peak_budget<=1 (max over joints of peak |tau_k| / tau_max_k)")
    p.add_argument("--certified-only", action="store_true",
                   help="simulate only candidates whose gains elgen design certifies")
    p.add_argument("--no-spec-point", action="store_true",
                   help="do not evaluate the spec's own gains as the first candidate")
    p.add_argument("--no-standing", action="store_true", help="skip the certificate's standing")
    p.add_argument("--scheduler", default=None, metavar="ADDR", help="existing Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--workers", type=int, default=None, metavar="K",
                   help="local cluster size (default: one worker per core)")
    p.add_argument("--codegen-dir", metavar="DIR",
                   help="root folder of the builds (default: $ELGEN_CODEGEN_DIR or ./codegen_out)")
    p.add_argument("--max-retries", type=int, default=3, metavar="R",
                   help="resubmissions of a run whose worker Dask gave up on; default 3")
    p.add_argument("--out", default=None, metavar="DIR", help="results folder (default: tune_<spec name>)")
    p.add_argument("--json", action="store_true", help="print summary.json instead of the text report")
    p.add_argument("--no-plots", action="store_true", help="no front plot and no overview of the recommended run")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def _check_args(args) -> None:
    if args.workers is not None and args.workers < 1:
        raise SpecError(f"--workers must be >= 1, got {args.workers}", file="command line", key="--workers")
    if args.scheduler and args.workers is not None:
        raise SpecError("--workers sizes a local cluster; it cannot be combined with --scheduler",
                        file="command line", key="--workers")
    if args.max_retries < 0:
        raise SpecError(f"--max-retries must be >= 0, got {args.max_retries}", file="command line",
                        key="--max-retries")
    if args.horizon is not None and not (math.isfinite(args.horizon) and args.horizon > 0):
        raise SpecError(f"--horizon must be a positive number of seconds, got {args.horizon:g}", file="command line",
                        key="--horizon")
    if args.undirected_graph and args.random_graph is None:
        raise SpecError("--undirected-graph needs --random-graph DENSITY", file="command line",
                        key="--undirected-graph")


def _rerun_command(args, summary: dict) -> str:
    rec = summary["recommended"]
    s = summary["search"]
    parts = ["elgen", "simulate", str(args.spec), "--method", s["method"], "--t-end", f"{s['horizon']:g}"]
    for o in args.overrides:
        parts += ["--set", o]
    if args.tol is not None:
        parts += ["--set", f"simulation.consensus_tol={args.tol!r}"]
    for k, v in rec["params"].items():
        parts += ["--set", f"{k}={float(v)!r}"]
    return " ".join(shlex.quote(p) for p in parts)


def run(args) -> int:
    from ..sweep.plan import RandomGraph
    from ..tune.api import finish, make_config
    from ..tune.report import front_rows, lines
    from ..tune.search import TuneInterrupted, run_search
    from .sweep import _sigterm_as_interrupt, _Terminated
    _check_args(args)
    spec = load(args)
    constraints = list(args.constraint)
    if args.tau_max is not None:
        from .design import _tau_max
        tm = _tau_max(args.tau_max, spec.dof)
        if spec.mixed:
            spec = spec.with_overrides({f"followers.{g.index}.agent.tau_max": tm for g in spec.groups})
        else:
            spec = spec.with_overrides({"agent.tau_max": tm})
        constraints.append("peak_budget<=1")
    graph = None
    if args.random_graph is not None:
        graph = RandomGraph(density=args.random_graph, undirected=args.undirected_graph)
    spec, config = make_config(spec, vary=args.vary, objectives=args.objective, constraints=constraints,
                               horizon=args.horizon, samples=args.samples, batch=args.batch, seed=args.seed,
                               sampler=args.sampler, method=args.method, tol=args.tol, random=args.random,
                               graph=graph, draws=args.draws, robust=args.robust,
                               certified_only=args.certified_only, include_spec=not args.no_spec_point,
                               standing=not args.no_standing)
    if args.scheduler:
        from ..sweep.runner import check_scheduler_address
        check_scheduler_address(args.scheduler)
    out = Path(args.out) if args.out else Path(f"tune_{spec.name}")
    where = args.scheduler or f"a local cluster ({args.workers or 'one worker per core'})"
    print(f"tune {spec.name}: {config.n_batches * config.batch} candidates x {len(config.draws)} run(s) on {where} "
          f"-> {out}", file=sys.stderr)
    try:
        with _sigterm_as_interrupt():
            search = run_search(spec, config, out, scheduler=args.scheduler, workers=args.workers,
                                codegen_dir=args.codegen_dir, progress=not args.no_progress,
                                max_retries=args.max_retries,
                                say=lambda m: print(f"tune: {m}", file=sys.stderr, flush=True))
    except TuneInterrupted as exc:
        o = exc.outcome
        print(f"elgen tune: interrupted; the runs so far are saved in {out / 'batches'}. Run the same command "
              "again to resume the search (no run is repeated).", file=sys.stderr)
        return 143 if isinstance(exc.cause, _Terminated) else 130
    result = finish(spec, config, search, out, plots=not args.no_plots, codegen_dir=args.codegen_dir)
    summary = result.summary
    if args.json:
        print_json(summary)
    else:
        rows, head = front_rows(summary)
        print_table(rows, head, title=f"Pareto front of {spec.name} ({len(rows)} of {summary['candidates']} "
                                      f"candidates; objectives {', '.join(summary['search']['objectives'])})")
        rerun = _rerun_command(args, summary) if summary["recommended"] else None
        for line in lines(summary, spec.name, rerun):
            print(line)
        files = summary["files"]
        print(f"files: {files['points']}, {files['front']}, {out / 'summary.json'}"
              + (f", {files['recommended_run']}" if files.get("recommended_run") else ""))
        for pth in files["plots"]:
            print(f"plot: {pth}")
    if result.problem:
        print(f"elgen tune: the search stopped early: {result.problem}", file=sys.stderr)
        return 3
    if summary["recommended"] is None:
        print(f"elgen tune: no recommendation: {summary['reason']}", file=sys.stderr)
        return 1
    return 0
