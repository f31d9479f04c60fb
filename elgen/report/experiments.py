"""The runs behind the report: which spec, method, horizon and overrides each uses, and running them.

A run that raises (compiler missing, bad step for the horizon, ...) is recorded as failed with its message
and the report goes on; a run that ends ``zeno_suspected`` or ``diverged`` is a result, not a failure."""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ElgenError
from .published import TRIGGERS

ONE_LINK = {trig: f"one_link_{trig}.toml" for trig in TRIGGERS}
SIMULATIONS = {"sim1": "sim1_undirected.toml", "sim2": "sim2_directed.toml", "sim3": "sim3_adaptive.toml"}
LONG_HORIZON = 150.0           # s: Simulations 1-3 reach consensus (1e-3) at about 94-111 s
LONG_OUTPUT_STEP = 0.05        # s: trajectory sampling of the long runs (only their convergence time is used)
QUICK_HORIZON = 3.0            # s: --quick


@dataclass(frozen=True)
class Horizons:
    section_3b: float          # Section III-B runs (the paper: 30 s)
    simulations: float | None  # Simulations 1-3 (None: the spec's t_end, 30 s like the paper's figures)
    long: float                # the convergence runs of Simulations 1-3

    @classmethod
    def for_mode(cls, quick: bool, published_t_end: float) -> "Horizons":
        if quick:
            return cls(QUICK_HORIZON, QUICK_HORIZON, 2 * QUICK_HORIZON)
        return cls(published_t_end, None, LONG_HORIZON)


@dataclass(frozen=True)
class Experiment:
    key: str                   # unique; also the run folder's name under runs/
    spec: str                  # file name in the paper specs folder
    method: str
    t_end: float | None        # None: the spec's
    overrides: dict = field(default_factory=dict)
    group: str = ""            # section_3b | simulations | long | sensitivity
    save: bool = True          # write the run folder
    plots: bool = False        # with the run's own PNGs (coordinates, velocities, mu, events, overview)

    def to_dict(self) -> dict:
        return {"key": self.key, "spec": self.spec, "method": self.method, "t_end": self.t_end,
                "overrides": dict(self.overrides), "group": self.group}


@dataclass
class Outcome:
    experiment: Experiment
    summary: dict | None = None
    result: object = None      # the SimResult (in memory only)
    error: str | None = None
    folder: str | None = None  # relative to the report folder
    wall_s: float = 0.0

    @property
    def ok(self) -> bool:
        return self.error is None

    def to_dict(self) -> dict:
        return {**self.experiment.to_dict(), "error": self.error, "folder": self.folder,
                "wall_s": self.wall_s, "summary": self.summary}


def section_3b_experiments(horizon: float, step: float) -> list[Experiment]:
    """Section III-B: each trigger with rk4 at the paper's step, and with dopri5 (spec tolerances)."""
    out = []
    for trig in TRIGGERS:
        out.append(Experiment(f"one_link_{trig}_rk4", ONE_LINK[trig], "rk4", horizon,
                              {"simulation.step": step}, group="section_3b"))
        out.append(Experiment(f"one_link_{trig}_dopri5", ONE_LINK[trig], "dopri5", horizon, group="section_3b"))
    return out


def simulation_experiments(h: Horizons) -> list[Experiment]:
    """Simulations 1-3 at the figures' horizon (with the run's PNGs) and at the long horizon."""
    out = [Experiment(sim, file, "rk4", h.simulations, group="simulations", plots=True)
           for sim, file in SIMULATIONS.items()]
    out += [Experiment(f"{sim}_long", file, "rk4", h.long, {"simulation.output_step": LONG_OUTPUT_STEP},
                       group="long") for sim, file in SIMULATIONS.items()]
    return out


def run_experiment(exp: Experiment, specs_dir: Path, runs_dir: Path | None, codegen_dir=None) -> Outcome:
    """Load, simulate and (if ``exp.save``) save one run; ElgenError is recorded, not raised."""
    from ..sim import simulate
    from ..spec import load_spec
    t0 = time.perf_counter()
    out = Outcome(exp)
    try:
        spec = load_spec(specs_dir / exp.spec, exp.overrides)
        res = simulate(spec, method=exp.method, t_end=exp.t_end, codegen_dir=codegen_dir)
        out.result, out.summary = res, res.summary
        if exp.save and runs_dir is not None:
            res.save(runs_dir / exp.key, plots=exp.plots)
            out.folder = f"{runs_dir.name}/{exp.key}"
    except ElgenError as exc:
        out.error = f"{type(exc).__name__}: {exc}"
    out.wall_s = time.perf_counter() - t0
    return out
