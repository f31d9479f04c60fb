"""Parameter sweeps and Monte Carlo campaigns on Dask (``elgen sweep``, ``elgen.sweep``)."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import pandas as pd

from ..spec import Spec
from .plan import Plan, RandomGraph, build_plan
from .plots import sweep_plots
from .runner import run_plan


def sweep(spec: Spec, *, vary: Sequence[str] = (), samples: int = 0, seed: int = 0,
          random: Sequence[str] = (), graph: RandomGraph | None = None, out: str | Path = "sweep_out",
          scheduler: str | None = None, workers: int | None = None, method: str | None = None,
          t_end: float | None = None, progress: bool = False, plots: bool = True) -> pd.DataFrame:
    """Run a grid (``vary`` = ["KEY=LO:HI:N", ...]) and/or ``samples`` random draws per grid point
    (``random`` = ["KEY=LO:HI", ...], ``graph``); returns the results table (one row per sample)."""
    plan = build_plan(spec, vary, samples, seed, random, graph)
    options = {k: v for k, v in (("method", method), ("t_end", t_end)) if v is not None}
    df = run_plan(spec, plan, Path(out), scheduler=scheduler, workers=workers, options=options, progress=progress)
    if plots:
        sweep_plots(df, [a.key for a in plan.axes], Path(out) / "plots")
    return df


__all__ = ["sweep", "build_plan", "Plan", "RandomGraph", "run_plan"]
