"""Parameter sweeps and Monte Carlo campaigns on Dask (``elgen sweep``, ``elgen.sweep``).

plan (what runs) -> store (the resumable results folder) -> runner (Dask client loop) -> task (one
sample on a worker); plots and summary describe the finished table. Importing this package is cheap:
pandas, Dask and matplotlib load when a sweep runs.
"""
from __future__ import annotations

import inspect
import os
import sys
import types
from pathlib import Path
from typing import TYPE_CHECKING, Mapping, Sequence

from .plan import Plan, RandomGraph, build_plan

if TYPE_CHECKING:
    import pandas as pd


def sweep(spec, *, out: str | os.PathLike, vary: Sequence[str] = (), samples: int = 0, seed: int = 0,
          random: Sequence[str] = (), graph: RandomGraph | float | None = None, scheduler: str | None = None,
          workers: int | None = None, client=None, method: str | None = None, t_end: float | None = None,
          overrides: Mapping | Sequence[str] | None = None, codegen_dir: str | os.PathLike | None = None,
          progress: bool = False, plots: bool = True, max_retries: int | None = None) -> "pd.DataFrame":
    """Run a sweep and return its table (one row per sample, plan order) as a pandas DataFrame.

    ``spec``: a Spec or a spec file (``overrides`` as with ``--set``). ``vary``: ["KEY=LO:HI:N",
    "KEY=LO:HI:N:log", "KEY=[v1,v2]"] (Cartesian product); ``samples`` random draws per grid point of
    ``random`` = ["KEY=LO:HI"] and/or a random follower ``graph`` (a RandomGraph, or its density).
    Runs on ``client`` (a distributed.Client), else on ``scheduler``, else on a LocalCluster of
    ``workers`` processes. Rows go to ``out``/results.csv as they arrive; calling again with the same
    ``out`` runs only the missing samples. Ctrl-C raises SweepInterrupted (a KeyboardInterrupt) after
    saving; its ``.outcome.table`` has the rows so far. ``df.to_records(index=False)`` gives a NumPy
    structured array."""
    from ..spec import Spec, load_spec
    from .runner import MAX_RETRIES
    if not isinstance(spec, Spec):
        spec = load_spec(Path(spec), overrides)
    elif overrides:
        spec = spec.with_overrides(overrides)
    if isinstance(graph, (int, float)) and not isinstance(graph, bool):
        graph = RandomGraph(density=float(graph))
    plan = build_plan(spec, vary, samples, seed, random, graph)
    options = {k: v for k, v in (("method", method), ("t_end", t_end)) if v is not None}
    outcome, _, _ = run_and_describe(spec, plan, Path(out), plots=plots, scheduler=scheduler, workers=workers,
                                     client=client, options=options, codegen_dir=codegen_dir, progress=progress,
                                     max_retries=MAX_RETRIES if max_retries is None else max_retries)
    return outcome.table


def run_and_describe(spec, plan: Plan, out: Path, *, plots: bool = True, **run_options):
    """run_plan, then summary.json and the summary plots: (Outcome, summary dict, plot paths).
    The one path of both ``elgen sweep`` and :func:`sweep`."""
    from .runner import run_plan
    from .summary import write_summary
    outcome = run_plan(spec, plan, out, **run_options)
    summary = write_summary(outcome, out / "summary.json")
    paths = []
    if plots:
        from .plots import sweep_plots
        paths = sweep_plots(outcome.table, [a.key for a in plan.axes], out / "plots")
    return outcome, summary, paths


def __getattr__(name: str):     # the runner's names without importing Dask up front
    if name in ("run_plan", "SweepInterrupted", "Outcome"):
        from . import runner
        return getattr(runner, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class _CallableModule(types.ModuleType):
    """``elgen.sweep(...)`` calls :func:`sweep` while ``elgen.sweep`` stays this package, so
    ``import elgen.sweep.runner`` and ``elgen.sweep.plan`` keep working."""

    def __call__(self, *args, **kwargs):
        return sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
__signature__ = inspect.signature(sweep)

__all__ = ["sweep", "build_plan", "Plan", "RandomGraph", "run_plan", "SweepInterrupted", "Outcome"]
