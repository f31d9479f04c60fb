"""``elgen.cosim(spec, plant="mujoco")``: the spec's followers simulated by another simulator, each driven by
elgen's per-agent controller API (elgen_controller.h) at every step of the plant.

MuJoCo steps all followers with its RK4 integrator at the spec's step h with τ_i held over the step
(``qfrc_applied``); after each step every follower's controller is stepped at the new state (the
trigger evaluated, an event holds a new τ_i), which is the event semantics of ``elgen simulate
--method rk4``. Controller states (μ_i, Θ̂_i) are integrated by the controller API's sampled rule
(Heun over each step). The result is a SimResult (``summary["plant"] = "mujoco"``) saved as the same
run folder as ``elgen simulate``, so ``elgen verify`` reads it.
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from .._version import __version__
from ..errors import SpecError
from .controller import ControllerError, Fleet
from .mujoco_plant import DEFAULT_REGULARIZE, build_plant, require_mujoco

PLANTS = ("mujoco",)


def _m_change(spec, plant, x0_q, ri) -> dict:
    """How far MuJoCo's M(q) is from elgen's, relative to ‖M‖, at the followers' initial poses and at
    random poses in the operating range (the effect of the inertia regularisation, else rounding)."""
    import mujoco
    rng = np.random.default_rng(0)
    ranges = np.array([np.asarray(spec.follower_model(i)[0].range_q, float) for i in range(spec.n)])   # (n, p, 2)
    qs = [x0_q] + [rng.uniform(ranges[:, :, 0], ranges[:, :, 1]) for _ in range(4)]
    saved = plant.data.qpos.copy()
    worst, worst_abs = 0.0, 0.0
    for qv in qs:
        plant.data.qpos[:] = qv.reshape(-1)
        mujoco.mj_forward(plant.model, plant.data)
        for i in range(spec.n):
            model, row = spec.follower_model(i)
            Me = np.array(model.f_M(qv[i], row))
            d = np.abs(plant.mass_matrix(i) - Me).max()
            worst_abs = max(worst_abs, d)
            worst = max(worst, d / np.abs(Me).max())
    plant.data.qpos[:] = saved
    mujoco.mj_forward(plant.model, plant.data)
    return {"max_abs": float(worst_abs), "max_rel": float(worst), "poses": len(qs)}


LOOPS = ("auto", "c", "python")


def _say(message: str) -> None:
    print(f"elgen: {message}", file=sys.stderr, flush=True)


def cosim(spec, plant: str = "mujoco", t_end: float | None = None, *, codegen_dir=None, overrides=None,
          regularize: float = DEFAULT_REGULARIZE, progress: bool = False, build=None, loop: str = "auto"):
    """Run the spec with ``plant`` as the plant; returns a SimResult (``.save(dir)`` writes the run folder, with
    the MuJoCo model as plant.xml). ``loop``: "c" steps MuJoCo and the controllers in C (elgen_mjloop.c against
    the mujoco package's library), "python" from Python, "auto" (default) in C when its headers and library
    are found, else from Python after one line on stderr saying why."""
    from ..codegen import codegen
    from ..control import runtime_inputs
    from ..sim.metrics import event_summary, final_errors
    from ..sim.result import SimResult
    from ..sim.simulate import settings_for
    from ..spec import Spec, load_spec
    if plant not in PLANTS:
        raise SpecError(f"unknown plant {plant!r}: expected one of {', '.join(PLANTS)}", key="--plant")
    if loop not in LOOPS:
        raise SpecError(f"unknown loop {loop!r}: expected one of {', '.join(LOOPS)}", key="--loop")
    if not isinstance(spec, Spec):
        spec = load_spec(Path(spec), overrides)
    elif overrides:
        spec = spec.with_overrides(overrides)
    spec.require("controller", "trigger", "initial")
    if not (math.isfinite(regularize) and regularize > 0):
        raise SpecError(f"the inertia regularisation must be a positive number, got {regularize}", key="--regularize")
    mujoco = require_mujoco()
    if spec.link is not None and (spec.link.delay_max > 0 or spec.link.loss > 0):
        raise SpecError("the MuJoCo co-simulation applies each update at its event; a delaying or lossy "
                        "[network.link] is simulated by elgen simulate only", file=spec.path, key="network.link")
    s = settings_for(spec, _laws(spec, build), "rk4", t_end)
    every = max(1, int(round(s.trigger_period / s.h))) if s.trigger_period else 1   # periodic evaluation
    h, T = s.h, s.t_end
    pl = build_plant(spec, h, regularize)
    say = _say if progress else None
    b = build if build is not None else codegen(spec, out=codegen_dir, say=say)
    lib, why = None, None
    if s.sensing is not None:
        if loop == "c":
            raise SpecError("the MuJoCo C loop has no sensing model: a spec with an active [sensing] table runs "
                            "with --loop python (or auto)", key="--loop")
        loop, why = "python", "the sensing model ([sensing]) is applied in the Python loop"
    if loop != "python":
        from .mujoco_loop import LoopUnavailable, loop_library
        try:
            lib = loop_library(codegen_dir, mujoco)
        except LoopUnavailable as exc:
            if loop == "c":
                raise SpecError(f"the MuJoCo C loop is not available: {exc}", key="--loop") from None
            why = str(exc)
            _say(f"the MuJoCo C loop is not available ({why}); stepping MuJoCo from Python instead")
    if spec.mixed:
        from ..control.inputs import fleet_inputs
        ri = fleet_inputs(spec, b.laws)
        law = b.laws[0]
    else:
        law = b.law
        ri = runtime_inputs(spec, law)
    nx_max = ri.x0.shape[1]
    n, p = spec.n, law.p
    fleet = Fleet(b, ri, spec.network.csr(), mode="sampled")
    saturate = bool(spec.simulation.saturate)
    tau_max = np.ascontiguousarray(np.broadcast_to(np.asarray(spec.tau_max, float), (n, p))) if saturate else None
    if saturate:
        fleet.set_saturation(tau_max)
    held = HeldInputs(n, p, tau_max)
    m_change = _m_change(spec, pl, ri.x0[:, :p], ri)
    d = pl.data
    d.qpos[:] = ri.x0[:, :p].reshape(-1)
    d.qvel[:] = ri.x0[:, p:2 * p].reshape(-1)
    d.time = 0.0
    mujoco.mj_forward(pl.model, d)
    nsteps = int(math.ceil(T / h - 1e-9))
    stride = max(1, int(round(s.out_dt / h)))
    args = dict(nsteps=nsteps, stride=stride, every=every, h=h, t_end=T, bound=s.divergence_bound,
                zeno_events=s.zeno_events, max_events=s.max_events, nx=nx_max, held=held)
    if s.sensing is not None:
        from ..sim.sensing import Sensor
        args.update(sensor=Sensor(s.sensing, n, p, s.sense_period, ri.q0),
                    sense_every=max(1, int(round(s.sense_period / h))))
    report = (lambda t: _say(f"cosim t = {t:.4g} / {T:g} s")) if progress else None
    if lib is not None:
        from .mujoco_loop import run_c
        r = run_c(lib, pl, fleet, progress=report, **args)
    else:
        r = _python_loop(mujoco, pl, fleet, progress=report, **args)
    nc = nx_max - 2 * p
    X_final = np.empty((n, nx_max))
    X_final[:, :p], X_final[:, p:2 * p] = pl.q, pl.dq
    if nc:
        X_final[:, 2 * p:] = fleet.internal()
    evs = event_summary(r.ev_agent, r.ev_time, r.ev_step, n, h=h)
    pos, vel = final_errors(X_final, ri.q0, p)
    tol = spec.simulation.consensus_tol
    from ..sim.metrics import consensus_time
    summary = {
        "spec": spec.name, "controller": law.controller, "trigger": law.trigger_kind, "method": "rk4", "step": h,
        "t_end": T, "n_agents": n, "dof": p, "events": evs,
        "final": {"max_position_error": pos, "max_velocity": vel},
        "status": r.status, "converged": bool(r.status == "ok" and pos < tol and vel < tol),
        "steps": r.steps, "wall_time_s": r.wall_s, "build_time_s": b.build_time_s, "elgen_version": __version__,
        "plant": "mujoco", "mujoco_version": mujoco.__version__,
        "loop": "c" if lib is not None else "python",
        "loop_note": ("MuJoCo and the controller API stepped in C (elgen_mjloop.c against the mujoco package's "
                      "libmujoco)") if lib is not None else (f"stepped from Python: {why}" if why else
                                                             "stepped from Python (as asked)"),
        "plant_settings": {"integrator": "RK4", "timestep": h,
                           "gravity": [0.0, 0.0, -float(spec.groups[0].agent_spec.gravity)],
                           "constraints": "off (no contacts, no joint limits)",
                           "armature": "from the spec" if any(nm_.startswith("armature") for g in spec.groups
                                                               for nm_ in spec.group_model(g).param_names) else "none",
                           "model": "plant.xml"},
        "inertia_regularization": {"added": regularize if pl.regularized else 0.0, "bodies": pl.regularized,
                                   "M_difference": m_change},
        "controller_states": "Heun over each step (elgen_controller.h, sampled mode)" if nc else "none",
        "consensus_time": consensus_time(r.t, r.x[:, :, :p], r.x[:, :, p:2 * p], ri.q0, tol),
        "message": r.message, "t_final": r.t_final, "status_agent": r.status_agent, "status_time": r.status_time,
        "rejected_steps": 0, "output_step": stride * h, "consensus_tol": tol, "rtol": None, "atol": None,
        "build": {"hash": b.hash, "folder": str(b.folder), "cached": b.cached},
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "peak_input": {"max": float(held.peak.max()), "per_joint": held.peak.max(axis=0).tolist(),
                       "per_follower": held.peak.max(axis=1).tolist()},
    }
    if s.sensing is not None:
        summary["sensing"] = s.sensing.to_json(s.sense_period)
    if saturate:
        t = r.t_final
        sat_on, sat_time = held.sat_on.astype(bool), held.sat_time
        sat_time[sat_on] += t - held.sat_since[sat_on]
        summary["saturation"] = {"tau_max": np.asarray(tau_max, float).tolist(), "time_saturated": sat_time.tolist(),
                                 "time_saturated_total": float(sat_time.sum()),
                                 "fraction_saturated": float(sat_time.sum() / (n * t)) if t > 0 else 0.0}
    mem_final = fleet.memory() if law.nm else np.zeros((n, 0))
    return SimResult(layout=dict(b.layout), t=r.t, x=r.x, tau=r.tau, memory=r.mem, events_agent=r.ev_agent,
                     events_time=r.ev_time, events_step=r.ev_step, q0=ri.q0, par=ri.par, gains=ri.gains,
                     csr=spec.network.csr(), x_final=X_final, tau_final=fleet.tau.copy(), memory_final=mem_final,
                     summary=summary, spec_data=spec.data, agent_dir=str(spec.agent_dir),
                     extra_files={"plant.xml": pl.xml})


class HeldInputs:
    """The peaks of the held inputs and, with saturation (tau_max (n, p)), the time each follower's held input was
    clamped, updated after every controllers' step with events (the C loop updates the same arrays)."""

    def __init__(self, n: int, p: int, tau_max):
        self.tau_max = tau_max
        self.peak = np.zeros((n, p))
        self.sat_on, self.sat_since, self.sat_time = np.zeros(n, np.uint8), np.zeros(n), np.zeros(n)

    def update(self, t: float, tau: np.ndarray, ev_mask) -> None:
        np.maximum(self.peak, np.abs(tau), out=self.peak)
        if self.tau_max is not None:
            for i in np.nonzero(ev_mask)[0]:
                if self.sat_on[i]:
                    self.sat_time[i] += t - self.sat_since[i]
                self.sat_on[i] = bool(np.any(np.abs(tau[i]) >= self.tau_max[i]))
                self.sat_since[i] = t


def _python_loop(mujoco, pl, fleet, *, nsteps, stride, every, h, t_end, bound, zeno_events, max_events, nx,
                 held, progress=None, sensor=None, sense_every=1):
    """MuJoCo's mj_step and the controllers' step from Python (the arithmetic of elgen_mjloop.c). ``sensor``
    (elgen.sim.sensing.Sensor): the controllers step on its measurement, drawn every ``sense_every`` steps and
    held (the leader's measured q replaces q0)."""
    from .mujoco_loop import LoopRun
    n, p, nm, nc = fleet.n, fleet.p, fleet.nm, nx - 2 * fleet.p
    d, model, T = pl.data, pl.model, t_end
    cap = nsteps // stride + 3
    t_buf, x_buf = np.empty(cap), np.empty((cap, n, nx))
    tau_buf, mem_buf = np.empty((cap, n, p)), np.empty((cap, n, nm))
    ev_agent, ev_time, ev_step = [], [], []
    status, message, status_agent, status_time = "ok", "", None, None
    run_len, last_step = np.zeros(n, int), np.full(n, -10)
    rows = [0]

    def record(t):
        r = rows[0]
        if r >= cap:
            return
        t_buf[r], tau_buf[r] = t, fleet.tau
        x_buf[r, :, :p], x_buf[r, :, p:2 * p] = pl.q, pl.dq
        if nc:
            x_buf[r, :, 2 * p:] = fleet.internal()
        if nm:
            mem_buf[r] = fleet.memory()
        rows[0] += 1

    if sensor is None:
        step_all = fleet.bind(d.qpos, d.qvel)
        sense = None
    else:
        Qm, DQm = np.zeros((n, p)), np.zeros((n, p))
        fleet.q0 = np.array(fleet.q0, float)          # its own buffer (it may be the run's q0): the measured leader
        step_all = fleet.bind(Qm, DQm)

        def sense(k):
            qm, dqm = sensor.measure(k, d.qpos, d.qvel)
            Qm[:], DQm[:] = qm[1:], dqm[1:]
            fleet.q0[:] = qm[0]
        sense(0)
    wall0 = time.perf_counter()
    last_print = wall0
    tau, ev = step_all(0.0)
    held.update(0.0, tau, ev)
    for i in np.nonzero(ev)[0].tolist():
        ev_agent.append(i); ev_time.append(0.0); ev_step.append(0)
    record(0.0)
    t, k = 0.0, 0
    applied, tau_flat = d.qfrc_applied, tau.reshape(-1)
    q_prev, dq_prev = d.qpos.copy(), d.qvel.copy()
    mj_step = mujoco.mj_step
    while k < nsteps:
        t_next = T if k + 1 == nsteps else (k + 1) * h
        model.opt.timestep = t_next - t
        applied[:] = tau_flat
        q_prev[:], dq_prev[:] = d.qpos, d.qvel
        mj_step(model, d)
        if not (abs(d.qpos).max() <= bound and abs(d.qvel).max() <= bound):      # NaN fails too
            status, status_time = "diverged", t_next
            message = f"MuJoCo state non-finite or beyond divergence_bound {bound:g} at t = {t_next:.9g}"
            d.qpos[:], d.qvel[:] = q_prev, dq_prev          # keep the last good state
            break
        k += 1
        t = t_next
        if sense is not None and k % sense_every == 0:
            sense(k // sense_every)
        if k % every:                 # periodic evaluation: the controllers sample at k * period only
            if k % stride == 0 and k != nsteps:
                record(t)
            continue
        try:
            tau, ev = step_all(t)
        except ControllerError as exc:
            status, message, status_agent, status_time = "diverged", str(exc), exc.agent, t
            break
        if ev.any():
            held.update(t, tau, ev)
            for i in np.nonzero(ev)[0].tolist():
                if len(ev_agent) >= max_events:
                    status, status_agent, status_time = "event_limit", i + 1, t
                    message = f"event log full: max_events = {max_events} reached at t = {t:.9g}"
                    break
                ev_agent.append(i); ev_time.append(t); ev_step.append(k)
                run_len[i] = run_len[i] + 1 if last_step[i] == k - 1 else 0
                last_step[i] = k
                if run_len[i] >= zeno_events:
                    status, status_agent, status_time = "zeno_suspected", i + 1, t
                    message = (f"agent {i + 1}: an event at each of the last {run_len[i] + 1} steps (dense "
                               f"triggering) at t = {t:.9g}")
            if status != "ok":
                break
        if k % stride == 0 and k != nsteps:
            record(t)
        if progress is not None and time.perf_counter() - last_print > 5.0:
            last_print = time.perf_counter()
            progress(t)
    wall = time.perf_counter() - wall0
    record(t)
    N = rows[0]
    return LoopRun(t=t_buf[:N].copy(), x=x_buf[:N].copy(), tau=tau_buf[:N].copy(), mem=mem_buf[:N].copy(),
                   ev_agent=np.asarray(ev_agent, np.int64), ev_time=np.asarray(ev_time, float),
                   ev_step=np.asarray(ev_step, np.int64), steps=k, t_final=t, status=status, message=message,
                   status_agent=status_agent, status_time=status_time, wall_s=wall)


def _laws(spec, build):
    from ..control import law_for_spec
    from ..control.inputs import laws_for_spec
    if build is not None and build.laws:
        return build.laws
    return laws_for_spec(spec) if spec.mixed else law_for_spec(spec)
