"""``elgen sweep SPEC --vary KEY=LO:HI:N ... --out DIR``: parameter grids and Monte Carlo runs on Dask."""
from __future__ import annotations

import sys
from pathlib import Path

from ..errors import SpecError
from .common import add_spec_argument, load, print_table


def register(sub) -> None:
    p = sub.add_parser("sweep", help="parameter sweeps and Monte Carlo campaigns on Dask",
                       description="Run one simulation per sample of a grid over dotted spec keys and/or random "
                                   "draws, on a local Dask cluster (default) or an existing one (--scheduler). "
                                   "Results are appended to DIR/results.csv as they arrive; a rerun with the "
                                   "same --out runs only the missing samples.")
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
    p.add_argument("--workers", type=int, default=None, metavar="K", help="local cluster size (default: all cores)")
    p.add_argument("--method", choices=["rk4", "dopri5"], default=None)
    p.add_argument("--t-end", type=float, default=None, metavar="T")
    p.add_argument("--out", required=True, metavar="DIR", help="results folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..sweep import RandomGraph, build_plan, run_plan, sweep_plots
    spec = load(args)
    if args.workers is not None and args.workers < 1:
        raise SpecError(f"--workers must be >= 1, got {args.workers}", file="command line", key="--workers")
    if args.t_end is not None and not args.t_end > 0:
        raise SpecError(f"--t-end must be positive, got {args.t_end}", file="command line", key="--t-end")
    graph = None
    if args.random_graph is not None:
        if not 0.0 <= args.random_graph <= 1.0:
            raise SpecError(f"--random-graph DENSITY must be in [0, 1], got {args.random_graph}",
                            file="command line", key="--random-graph")
        graph = RandomGraph(density=args.random_graph, undirected=args.undirected_graph)
    plan = build_plan(spec, args.vary, args.samples, args.seed, args.random, graph)
    options = {k: v for k, v in (("method", args.method), ("t_end", args.t_end)) if v is not None}
    out = Path(args.out)
    print(f"sweep {spec.name}: {len(plan.points)} samples -> {out}", file=sys.stderr)
    df = run_plan(spec, plan, out, scheduler=args.scheduler, workers=args.workers, options=options,
                  progress=not args.no_progress)
    plots = sweep_plots(df, [a.key for a in plan.axes], out / "plots")
    counts = df["status"].value_counts().to_dict() if len(df) else {}
    rows = [(k, v) for k, v in sorted(counts.items())]
    print_table(rows, ["status", "samples"], title=f"{len(df)} samples, {int(df['converged'].astype(bool).sum())} "
                                                    "converged")
    print(f"results: {out / 'results.parquet'} (and results.csv)")
    for p in plots:
        print(f"plot: {p}")
    return 0
