"""``elgen.simulate``: build (or reuse) the spec's library and run the compiled event-triggered simulator."""
from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np

from .._version import __version__
from ..control import runtime_inputs
from ..errors import SpecError
from .binding import Settings, run
from .execution import summary as execution_summary
from .metrics import event_summary, final_errors
from .result import SimResult

DEFAULT_OUTPUT_STEP = 0.01        # s
MAX_OUTPUT_VALUES = 5_000_000     # doubles kept in the sampled trajectory (x, tau, memory), ~40 MB
DOPRI5_MAX_STEPS = 10_000_000
PROGRESS_AFTER_S = 3.0


def settings_for(spec, law, method: str | None = None, t_end: float | None = None) -> Settings:
    sim = spec.simulation
    method = method or sim.method
    if method not in ("rk4", "dopri5"):
        raise SpecError(f"unknown method {method!r}: expected rk4 or dopri5", key="simulation.method")
    t_end = float(t_end) if t_end is not None else sim.t_end
    if not (math.isfinite(t_end) and t_end > 0):
        raise SpecError(f"t_end must be a positive number, got {t_end}", key="simulation.t_end")
    h = sim.step
    if method == "rk4" and h > t_end:
        raise SpecError(f"the rk4 step {h:g} is longer than t_end {t_end:g}", key="simulation.step")
    laws = law if isinstance(law, (tuple, list)) else (law,)      # one AgentLaw, or one per structure
    width = max(lw.nx for lw in laws) + laws[0].p + laws[0].nm
    dt = sim.output_step if sim.output_step is not None else DEFAULT_OUTPUT_STEP
    if sim.output_step is None:
        dt = max(dt, t_end * spec.n * width / MAX_OUTPUT_VALUES)
    dt = min(dt, t_end)
    if method == "rk4":
        dt = max(1, round(dt / h)) * h
    nsteps = int(math.ceil(t_end / h - 1e-9))
    max_steps = sim.max_steps if sim.max_steps is not None else (nsteps + 10 if method == "rk4" else DOPRI5_MAX_STEPS)
    period = spec.trigger.period if spec.trigger is not None and spec.trigger.period is not None else 0.0
    if period and method == "rk4":
        m = period / h
        if abs(m - round(m)) > 1e-9 * max(1.0, m) or round(m) < 1:
            raise SpecError(f"the trigger period {period:g} must be a multiple of the rk4 step h = {h:g} "
                            f"(it is {m:.6g} steps)", file=spec.path, key="trigger.period")
    link = spec.link
    sensing, sense_period = sensing_for(spec, method, h, period)
    if sensing is not None and method == "dopri5":
        period = sense_period              # dopri5: the triggers are evaluated at the sensing instants
    return Settings(sensing=sensing, sense_period=sense_period, method=method, t_end=t_end, h=h, rtol=sim.rtol, atol=sim.atol, out_dt=dt,
                    trigger_period=period, delay_min=link.delay_min if link else 0.0,
                    delay_max=link.delay_max if link else 0.0, loss=link.loss if link else 0.0,
                    seed=link.seed if link else 0,
                    retry=(link.retry if link and link.retry is not None else h),
                    max_step=sim.max_step, initial_step=sim.initial_step, event_tol=sim.event_tol,
                    event_samples=sim.event_samples, event_resolution=sim.event_resolution,
                    divergence_bound=sim.divergence_bound,
                    zeno_window=sim.zeno_window, zeno_events=sim.zeno_events,
                    zeno_min_interval=sim.zeno_min_interval, max_steps=max_steps,
                    max_events=max(sim.max_events, spec.n + 1), saturate=bool(sim.saturate))


def sensing_for(spec, method: str, h: float, trigger_period: float):
    """(SensingSpec, period) of an active [sensing] table, else (None, 0.0). rk4: the period defaults to h and
    must be a multiple of it; dopri5: the period is required, and a trigger period must equal it."""
    se = getattr(spec, "sensing", None)
    if se is None or not se.active:
        return None, 0.0
    key = "sensing.period"
    if method == "rk4":
        T = se.period if se.period is not None else h
        m = T / h
        if abs(m - round(m)) > 1e-9 * max(1.0, m) or round(m) < 1:
            raise SpecError(f"the sensing period {T:g} must be a multiple of the rk4 step h = {h:g} "
                            f"(it is {m:.6g} steps)", file=spec.path, key=key)
        return se, round(m) * h
    if se.period is None:
        raise SpecError("is required with noise, quantisation or difference velocities under dopri5 (the "
                        "measurements are drawn every period)", file=spec.path, key=key)
    if trigger_period and abs(trigger_period - se.period) > 1e-12 * se.period:
        raise SpecError(f"dopri5 with sensing evaluates the triggers at the sensing instants: trigger.period "
                        f"{trigger_period:g} must equal sensing.period {se.period:g} (or be left out)",
                        file=spec.path, key="trigger.period")
    return se, float(se.period)


def peak_input(peak_tau) -> dict:
    """summary.json ``peak_input``: max |τ_ik| over every held input (each hold, not only the samples),
    overall, per joint and per follower."""
    pk = np.asarray(peak_tau, float)
    return {"max": float(pk.max()), "per_joint": pk.max(axis=0).tolist(), "per_follower": pk.max(axis=1).tolist()}


def saturation_summary(raw, tau_max) -> dict:
    """summary.json ``saturation`` ([simulation] saturate = true): the limits, the time each follower's held
    input was clamped, the events whose hold was clamped, and the largest input asked for."""
    st = np.asarray(raw.saturated_time, float)
    evs = raw.ev_saturated if raw.ev_saturated is not None else np.zeros(0, bool)
    demand = np.asarray(raw.peak_demand, float)
    return {"tau_max": np.asarray(tau_max, float)[0].tolist() if np.ptp(tau_max, axis=0).max() == 0
            else np.asarray(tau_max, float).tolist(),
            "time_saturated": st.tolist(), "time_saturated_total": float(st.sum()),
            "fraction_saturated": float(st.sum() / (len(st) * raw.t_final)) if raw.t_final > 0 else 0.0,
            "events_saturated": int(np.count_nonzero(evs)),
            "peak_demand": {"max": float(demand.max()), "per_joint": demand.max(axis=0).tolist()}}


def stderr_progress(t_end: float) -> Callable[[float, float], None]:
    """A progress line on stderr once a run has taken PROGRESS_AFTER_S seconds ($ELGEN_PROGRESS_AFTER
    overrides it), then every 0.5 s on a terminal, every 5 s otherwise."""
    try:
        after = float(os.environ.get("ELGEN_PROGRESS_AFTER", PROGRESS_AFTER_S))
    except ValueError:
        after = PROGRESS_AFTER_S
    state = {"last": None}
    tty = sys.stderr.isatty()

    def show(t: float, wall: float) -> None:
        if wall < after or (state["last"] is not None and wall - state["last"] < (0.5 if tty else 5.0)):
            return
        state["last"] = wall
        frac = min(1.0, t / t_end) if t_end > 0 else 0.0
        eta = f", ~{wall * (1 - frac) / frac:.0f} s left" if frac > 0 else ""
        line = f"simulating: t = {t:.4g} / {t_end:g} s ({100 * frac:.0f}%), {wall:.0f} s elapsed{eta}"
        sys.stderr.write(("\r" + line + "   ") if tty else line + "\n")
        sys.stderr.flush()

    show.tty = tty  # type: ignore[attr-defined]
    show.after = after  # type: ignore[attr-defined]
    return show


def simulate(spec, method: str | None = None, t_end: float | None = None, *,
             codegen_dir: str | os.PathLike | None = None, overrides=None,
             progress: bool | Callable[[float, float], None] | None = None, build=None, simd: str | None = None,
             threads: int | str | None = None, math: str | None = None) -> SimResult:
    """Simulate ``spec`` (a Spec or a path to one) with the compiled driver.

    ``method`` / ``t_end`` override the spec's; ``overrides`` are ``--set``-style dotted keys;
    ``codegen_dir`` is the root folder of the builds (default $ELGEN_CODEGEN_DIR or ./codegen_out);
    ``build`` reuses an ``elgen.codegen`` result; ``progress=True`` prints a progress line on stderr for
    runs longer than a few seconds (or pass a callable ``f(t, wall_s)``). The result's ``status`` says how
    the run ended (it does not raise for diverged / zeno_suspected / limits); save it with ``.save(dir)``.
    ``simd`` ("auto", "avx2", "off"; $ELGEN_SIMD) and ``threads`` (a number or "auto"; $ELGEN_THREADS) say how
    the driver executes it (elgen/sim/execution.py); the run is the same bit for bit either way. ``math="vector"``
    ($ELGEN_MATH) lets the SIMD form take elgen's vector sin and cos: faster, not bit-identical."""
    from .execution import Execution
    how = Execution.resolve(simd, threads, math, simd_key="simd", threads_key="threads", math_key="math")
    from ..codegen import codegen
    from ..spec import Spec, load_spec
    if not isinstance(spec, Spec):
        spec = load_spec(Path(spec), overrides)
    elif overrides:
        spec = spec.with_overrides(overrides)
    spec.require("controller", "trigger", "initial")
    say = (lambda m: print(f"elgen: {m}", file=sys.stderr, flush=True)) if progress is True else None
    b = build if build is not None else codegen(spec, out=codegen_dir, say=say, with_law=False)
    from ..control.inputs import LawSizes, fleet_inputs
    fleet = None
    if spec.mixed:                          # follower groups of different structure: one law per structure
        laws = b.laws or tuple(LawSizes.from_layout(lay) for lay in b.layout["structures"])
        law = laws[0]
        ri = fleet = fleet_inputs(spec, laws)
        sizes = dict(law.sizes(), nx=ri.x0.shape[1])
        s = settings_for(spec, laws, method, t_end)
    else:
        law = b.law if b.law is not None else LawSizes.from_layout(b.layout)
        s = settings_for(spec, law, method, t_end)
        ri = runtime_inputs(spec, law)
        sizes = law.sizes()
    lib = b.load()
    show = stderr_progress(s.t_end) if progress is True else (progress or None)
    raw = run(lib, sizes, spec.network.csr(), ri.q0, ri.x0, ri.par, ri.gains, s, progress=show, fleet=fleet,
              tau_max=spec.tau_max if s.saturate else None, simd=how.simd, threads=how.threads,
              min_agents=how.min_agents, math=1 if how.math == "vector" else 0)
    if progress is True and getattr(show, "tty", False) and raw.wall_time_s >= show.after:
        sys.stderr.write("\n")
    p = law.p
    ev = event_summary(raw.ev_agent, raw.ev_time, raw.ev_step, spec.n, h=s.h if s.method == "rk4" else None)
    pos, vel = final_errors(raw.x_final, ri.q0, p)
    tol = spec.simulation.consensus_tol
    summary = {
        "spec": spec.name, "controller": law.controller, "trigger": law.trigger_kind, "method": s.method,
        "step": s.h if s.method == "rk4" else None, "t_end": s.t_end, "n_agents": spec.n, "dof": p,
        "events": ev,
        "final": {"max_position_error": pos, "max_velocity": vel},
        "status": raw.status, "converged": bool(raw.status == "ok" and pos < tol and vel < tol),
        "steps": raw.steps, "wall_time_s": raw.wall_time_s, "build_time_s": b.build_time_s,
        "elgen_version": __version__,
        # extras
        "message": raw.message, "t_final": raw.t_final,
        "status_agent": raw.status_agent + 1 if raw.status_agent >= 0 else None,
        "status_time": raw.status_time if raw.status != "ok" else None,
        "rejected_steps": raw.rejected, "output_step": s.out_dt, "consensus_tol": tol,
        "rtol": s.rtol if s.method == "dopri5" else None, "atol": s.atol if s.method == "dopri5" else None,
        "build": {"hash": b.hash, "folder": str(b.folder), "cached": b.cached},
        "fast_path": raw.fast_path,
        "execution": execution_summary(raw, how),
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    from .metrics import consensus_time
    p_ = law.p
    tc = consensus_time(raw.t, raw.x[:, :, :p_], raw.x[:, :, p_:2 * p_], ri.q0, tol)
    summary["consensus_time"] = tc
    ev_t = raw.ev_time
    summary["events_to_consensus"] = None if tc is None else int(((ev_t > 0) & (ev_t <= tc)).sum())
    summary["peak_input"] = peak_input(raw.peak_tau)
    if s.saturate:
        summary["saturation"] = saturation_summary(raw, spec.tau_max)
    if spec.network.scale != 1.0:
        summary["network_scale"] = spec.network.scale
    if s.trigger_period:
        summary["trigger_period"] = s.trigger_period
    if s.sensing is not None:
        summary["sensing"] = s.sensing.to_json(s.sense_period)
        summary["sensing"]["instants"] = int(np.floor(s.t_end / s.sense_period + 1e-9)) + 1
    if s.link:
        lost = int(raw.n_lost)
        summary["link"] = {"delay": [s.delay_min, s.delay_max], "loss": s.loss, "seed": int(s.seed),
                           "updates": int(len(raw.ev_agent)), "lost": lost, "delivered": int(len(raw.ev_agent)) - lost}
    layout = dict(b.layout)
    if len(spec.groups) > 1:
        layout["groups"] = [spec.groups[g].name for g in spec.group_of]
        layout["group_of"] = [int(g) + 1 for g in spec.group_of]
        layout["structure_of"] = [int(k) for k in spec.structure_of]
        summary["groups"] = [{"group": g.index, "name": g.name, "followers": [g.first + 1, g.first + g.count],
                              "structure": int(spec.structure_of[g.first])} for g in spec.groups]
    return SimResult(layout=layout, t=raw.t, x=raw.x, tau=raw.tau, memory=raw.mem, events_agent=raw.ev_agent,
                     events_delivery=raw.ev_delivery, events_saturated=raw.ev_saturated, events_sample=raw.ev_sample,
                     events_time=raw.ev_time, events_step=raw.ev_step, q0=ri.q0, par=ri.par, gains=ri.gains,
                     csr=spec.network.csr(), x_final=raw.x_final, tau_final=raw.tau_final,
                     memory_final=raw.mem_final, summary=summary, spec_data=spec.data,
                     agent_dir=str(spec.agent_dir))
