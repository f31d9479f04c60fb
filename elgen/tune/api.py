"""``elgen.tune(spec, vary=[...], out=...)``: check the inputs, run the search, and write what it found
(points, front, summary, the front plot, the recommended point's run folder)."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import pandas as pd

from ..errors import SpecError
from ..spec import Spec
from .quantities import DEFAULT_OBJECTIVES, parse_constraint, parse_objectives, parse_robust
from .sampler import check_sampler
from .search import SearchOutcome, TuneConfig, run_search
from .space import build_space

CLI = "command line"
DEFAULT_SAMPLES = 60
DEFAULT_BATCH = 10
DEFAULT_DRAWS = 8


@dataclass
class TuneResult:
    """A finished (or stopped) search: ``points`` (one row per candidate), ``front`` (the Pareto front),
    ``recommended`` (the summary record of the recommended point, None when nothing is eligible),
    ``reason``, ``summary`` (what summary.json holds), the files written."""

    points: pd.DataFrame
    front: pd.DataFrame
    summary: dict
    out: Path
    config: TuneConfig
    complete: bool
    problem: str = ""
    plots: list = field(default_factory=list)
    recommended_run: Path | None = None

    @property
    def recommended(self) -> dict | None:
        return self.summary.get("recommended")

    @property
    def reason(self) -> str:
        return self.summary.get("reason", "")


def _int(value, option: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise SpecError(f"{option} must be an integer >= {minimum}, got {value!r}", file=CLI, key=option)
    return int(value)


def make_config(spec: Spec, *, vary: Sequence[str], objectives=DEFAULT_OBJECTIVES, constraints: Sequence[str] = (),
                horizon: float | None = None, samples: int = DEFAULT_SAMPLES, batch: int = DEFAULT_BATCH,
                seed: int = 0, sampler: str = "tpe", method: str = "dopri5", tol: float | None = None,
                random: Sequence[str] = (), graph=None, draws: int | None = None, robust: str | float | None = None,
                certified_only: bool = False, include_spec: bool = True, standing: bool = True
                ) -> tuple[Spec, TuneConfig]:
    """(the base spec, the search): every option checked, SpecError naming the key otherwise."""
    from ..sweep.plan import RandomGraph, build_plan
    if method not in ("rk4", "dopri5"):
        raise SpecError(f"--method {method!r}: expected rk4 or dopri5", file=CLI, key="--method")
    if horizon is None:
        horizon = spec.simulation.t_end
    try:
        horizon = float(horizon)
    except (TypeError, ValueError):
        horizon = math.nan
    if not (math.isfinite(horizon) and horizon > 0):
        raise SpecError(f"--horizon must be a positive number of seconds, got {horizon!r}", file=CLI, key="--horizon")
    if tol is not None:
        if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol > 0):
            raise SpecError(f"--tol must be a positive number, got {tol!r}", file=CLI, key="--tol")
        spec = spec.with_overrides({"simulation.consensus_tol": float(tol)})
    samples = _int(samples, "--samples", 1)
    batch = _int(batch, "--batch", 1)
    seed = _int(seed, "--seed", 0)
    check_sampler(sampler, batch)
    space = build_space(spec, vary)
    objs = parse_objectives(objectives)
    cons = tuple(parse_constraint(c) for c in constraints)
    rob = parse_robust(robust)
    if certified_only and not standing:
        raise SpecError("--certified-only needs the standing of every point: drop --no-standing", file=CLI,
                        key="--certified-only")
    if isinstance(graph, (int, float)) and not isinstance(graph, bool):
        graph = RandomGraph(density=float(graph))
    draw_overrides, draw_plan = ({},), None
    se = getattr(spec, "sensing", None)
    noisy = se is not None and bool(se.noise_q.any() or se.noise_dq.any())    # [sensing] noise: draws over seeds
    if random or graph is not None:
        n = DEFAULT_DRAWS if draws is None else _int(draws, "--draws", 1)
        for r in random:
            key = r.split("=", 1)[0].strip()
            if key in space.keys:
                raise SpecError(f"'{key}' is both tuned (--vary) and drawn at random (--random)", file=CLI, key=key)
        plan = build_plan(spec, (), n, seed, random, graph)
        draw_overrides = tuple(p.overrides for p in plan.points)
        draw_plan = {k: v for k, v in plan.describe().items() if k != "axes"}
        if noisy:                                   # each draw also its own noise stream
            draw_overrides = tuple({**d, "sensing.seed": se.seed + r} for r, d in enumerate(draw_overrides))
            draw_plan["sensing_seeds"] = [se.seed + r for r in range(len(draw_overrides))]
    elif (draws is not None or robust is not None) and noisy:   # the draws are noise streams: seed, seed + 1, ...
        n = DEFAULT_DRAWS if draws is None else _int(draws, "--draws", 1)
        draw_overrides = tuple({"sensing.seed": se.seed + r} for r in range(n))
        draw_plan = {"samples": n, "sensing_seeds": [se.seed + r for r in range(n)]}
    elif draws is not None:
        raise SpecError("--draws N runs each candidate on N random initial states, graphs or noise streams: give "
                        "--random KEY=LO:HI and/or --random-graph DENSITY, or [sensing] noise", file=CLI, key="--draws")
    elif robust is not None and not noisy:
        raise SpecError("--robust combines the runs of a candidate over random draws: give --random and/or "
                        "--random-graph", file=CLI, key="--robust")
    spec.require("controller", "trigger", "initial")
    config = TuneConfig(space=space, objectives=objs, constraints=cons, samples=samples, batch=batch, seed=seed,
                        sampler=sampler, method=method, horizon=horizon, tol=float(spec.simulation.consensus_tol),
                        robust=rob, draws=draw_overrides, draw_plan=draw_plan, certified_only=certified_only,
                        include_spec=include_spec, standing=standing)
    return spec, config


def finish(spec: Spec, config: TuneConfig, search: SearchOutcome, out: Path, *, plots: bool = True,
           codegen_dir=None, extra: dict | None = None) -> TuneResult:
    """Analyse the points, write points.csv, front.csv, summary.json, plots/front.png and, when there is a
    recommendation, the recommended point's run folder OUT/recommended (SimResult.save: summary, trajectory,
    overview plot)."""
    from .results import analyse, summary_dict, write_summary, write_tables
    a = analyse(search.points, config)
    files = {k: str(v) for k, v in write_tables(a, out).items()}
    made = []
    if plots and len(a.points):
        from .plots import front_plot
        n_ok = int((a.points["status"] == "ok").sum())
        title = (f"{spec.name}: {n_ok} points evaluated, {len(a.front)} on the front; {config.method}, "
                 f"horizon {config.horizon:g} s, tol {config.tol:g}")
        made.append(front_plot(a.points, config.objectives, out / "plots" / "front.png", title))
    run_folder = None
    rec = a.recommendation.candidate
    if rec is not None:
        from ..sim import simulate
        row = a.points[a.points["candidate"] == rec].iloc[0]
        overrides = {**{k: float(row[k]) for k in config.space.keys}, **config.draws[0]}
        res = simulate(spec.with_overrides(overrides), method=config.method, t_end=config.horizon,
                       codegen_dir=codegen_dir)
        run_folder = res.save(out / "recommended", plots=plots)
        files["recommended_run"] = str(run_folder)
        if plots:
            made += sorted(str(p) for p in run_folder.glob("*.png"))
    files["plots"] = [str(p) for p in made]
    summary = summary_dict(a, config, search, spec.name, {"files": files, **(extra or {})})
    write_summary(summary, out)
    return TuneResult(points=a.points, front=a.front, summary=summary, out=out, config=config,
                      complete=search.complete, problem=search.problem, plots=[str(p) for p in made],
                      recommended_run=run_folder)


def tune(spec, *, vary: Sequence[str], out: str | os.PathLike, objectives=DEFAULT_OBJECTIVES,
         constraints: Sequence[str] = (), horizon: float | None = None, samples: int = DEFAULT_SAMPLES,
         batch: int = DEFAULT_BATCH, seed: int = 0, sampler: str = "tpe", method: str = "dopri5",
         tol: float | None = None, random: Sequence[str] = (), graph=None, draws: int | None = None,
         robust: str | float | None = None, certified_only: bool = False, include_spec: bool = True,
         standing: bool = True, scheduler: str | None = None, workers: int | None = None, client=None,
         codegen_dir: str | os.PathLike | None = None, overrides: Mapping | Sequence[str] | None = None,
         progress: bool = False, plots: bool = True, max_retries: int | None = None) -> TuneResult:
    """Search the gains and trigger parameters of ``spec`` (a Spec or a spec file, ``overrides`` as with
    ``--set``) for the trade-off between ``objectives``; see docs/tune.md. ``vary``: ["KEY=LO:HI",
    "KEY=LO:HI:log"]; ``constraints``: ["consensus_time<=60", ...]; runs on ``client`` (a
    distributed.Client), else ``scheduler``, else a LocalCluster of ``workers`` processes. Calling again
    with the same ``out`` resumes (or, with a larger ``samples``, extends) the search. Ctrl-C raises
    elgen.tune.TuneInterrupted after saving."""
    from ..spec import load_spec
    if not isinstance(spec, Spec):
        spec = load_spec(Path(spec), overrides)
    elif overrides:
        spec = spec.with_overrides(overrides)
    spec, config = make_config(spec, vary=vary, objectives=objectives, constraints=constraints, horizon=horizon,
                               samples=samples, batch=batch, seed=seed, sampler=sampler, method=method, tol=tol,
                               random=random, graph=graph, draws=draws, robust=robust,
                               certified_only=certified_only, include_spec=include_spec, standing=standing)
    if scheduler:
        from ..sweep.runner import check_scheduler_address
        check_scheduler_address(scheduler)
    out = Path(out)
    search = run_search(spec, config, out, scheduler=scheduler, workers=workers, client=client,
                        codegen_dir=codegen_dir, progress=progress, max_retries=max_retries)
    return finish(spec, config, search, out, plots=plots, codegen_dir=codegen_dir)
