"""``elgen sweep SPEC --vary KEY=LO:HI:N ... --out DIR``: parameter grids and Monte Carlo runs on Dask."""
from __future__ import annotations

import contextlib
import math
import signal
import sys
import threading
from pathlib import Path

from ..errors import SpecError
from .common import add_spec_argument, load


def register(sub) -> None:
    p = sub.add_parser("sweep", help="parameter sweeps and Monte Carlo campaigns on Dask",
                       description="Run one simulation per sample of a grid over dotted spec keys and/or random "
                                   "draws, on a local Dask cluster (default) or an existing one (--scheduler). "
                                   "Results are appended to DIR/results.csv as they arrive; a rerun with the "
                                   "same --out runs only the missing samples. Exit 0 when every sample has a "
                                   "result (whatever its status), 2 bad input, 3 samples ended in 'error' (rerun "
                                   "to retry them) or a build/cluster failure, 130 interrupted (rerun to resume).")
    add_spec_argument(p)
    p.add_argument("--vary", action="append", default=[], metavar="KEY=LO:HI:N",
                   help="grid over a dotted key: LO:HI:N (linear), LO:HI:N:log, or [v1,v2,...]; repeat for a "
                        "Cartesian product")
    p.add_argument("--samples", type=int, default=0, metavar="N", help="random samples (per grid point)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="random seed (default 0)")
    p.add_argument("--random", action="append", default=[], metavar="KEY=LO:HI",
                   help="draw KEY uniformly in [LO, HI] for each sample (array keys such as initial.q: every "
                        "entry independently)")
    p.add_argument("--random-graph", type=float, default=None, metavar="DENSITY",
                   help="a random follower digraph per sample: a spanning tree from the leader plus each other "
                        "edge with probability DENSITY")
    p.add_argument("--undirected-graph", action="store_true",
                   help="make the random follower graphs undirected (needed by variable_gain)")
    p.add_argument("--scheduler", default=None, metavar="ADDR", help="existing Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--workers", type=int, default=None, metavar="K",
                   help="local cluster size (default: one worker per core, at most one per sample)")
    p.add_argument("--method", choices=["rk4", "dopri5"], default=None)
    p.add_argument("--t-end", type=float, default=None, metavar="T")
    p.add_argument("--codegen-dir", metavar="DIR",
                   help="root folder of the builds on the workers (default: $ELGEN_CODEGEN_DIR or ./codegen_out; "
                        "with --scheduler, each worker's own)")
    p.add_argument("--max-retries", type=int, default=3, metavar="R",
                   help="resubmissions of a sample whose worker Dask gave up on (KilledWorker); default 3")
    p.add_argument("--out", required=True, metavar="DIR", help="results folder")
    p.add_argument("--no-plots", action="store_true", help="do not draw the summary plots")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


class _Terminated(KeyboardInterrupt):
    pass


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """SIGTERM stops the sweep like Ctrl-C: in-flight samples cancelled, rows kept, cluster closed."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        signal.signal(signal.SIGTERM, signal.SIG_DFL)     # a second SIGTERM ends the process at once
        raise _Terminated()

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _check_args(args) -> None:
    if args.workers is not None and args.workers < 1:
        raise SpecError(f"--workers must be >= 1, got {args.workers}", file="command line", key="--workers")
    if args.t_end is not None and not (math.isfinite(args.t_end) and args.t_end > 0):
        raise SpecError(f"--t-end must be a positive number, got {args.t_end}", file="command line", key="--t-end")
    if args.max_retries < 0:
        raise SpecError(f"--max-retries must be >= 0, got {args.max_retries}", file="command line",
                        key="--max-retries")
    if args.scheduler and args.workers is not None:
        raise SpecError("--workers sizes a local cluster; it cannot be combined with --scheduler",
                        file="command line", key="--workers")


def run(args) -> int:
    from ..sweep import RandomGraph, build_plan, run_and_describe
    from ..sweep.runner import SweepInterrupted
    from ..sweep.summary import format_summary
    _check_args(args)
    spec = load(args)
    graph = None
    if args.random_graph is not None:
        graph = RandomGraph(density=args.random_graph, undirected=args.undirected_graph)
    elif args.undirected_graph:
        raise SpecError("--undirected-graph needs --random-graph DENSITY", file="command line",
                        key="--undirected-graph")
    plan = build_plan(spec, args.vary, args.samples, args.seed, args.random, graph)
    options = {k: v for k, v in (("method", args.method), ("t_end", args.t_end)) if v is not None}
    out = Path(args.out)
    where = args.scheduler or f"a local cluster ({args.workers or 'one worker per core'})"
    print(f"sweep {spec.name}: {len(plan.points)} samples on {where} -> {out}", file=sys.stderr)
    try:
        with _sigterm_as_interrupt():
            outcome, summary, plots = run_and_describe(
                spec, plan, out, plots=not args.no_plots, scheduler=args.scheduler, workers=args.workers,
                options=options, codegen_dir=args.codegen_dir, progress=not args.no_progress,
                max_retries=args.max_retries)
    except SweepInterrupted as exc:
        o = exc.outcome
        left = o.total - len(o.table)
        print(f"elgen sweep: interrupted; {len(o.table)} of {o.total} samples are saved in {o.out / 'results.csv'}. "
              f"Run the same command again to finish the remaining {left}.", file=sys.stderr)
        return 143 if isinstance(exc.cause, _Terminated) else 130
    print(format_summary(summary, spec.name))
    print(f"results: {out / 'results.parquet'}, {out / 'results.csv'}; summary: {out / 'summary.json'}")
    for p in plots:
        print(f"plot: {p}")
    missing = outcome.total - len(outcome.table)
    if missing:
        print(f"elgen sweep: {missing} of {outcome.total} samples have no result; run the same command again "
              "to run them", file=sys.stderr)
        return 3
    errors = summary["status"].get("error", 0)
    if errors:
        print(f"elgen sweep: {errors} samples ended in 'error' (see the message column); run the same command "
              "again to retry them", file=sys.stderr)
        return 3
    return 0
