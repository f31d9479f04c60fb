"""ctypes binding to the compiled driver: one ``elgen_simulate`` call per simulation, NumPy buffers.

The call runs in a worker thread (ctypes releases the GIL), so the caller can print progress from
``progress_t`` and stop the run (``stop`` flag) without any Python in the integration loop.
"""
from __future__ import annotations

import ctypes
import math
import threading
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import RunError

c_int = ctypes.c_longlong
c_dbl = ctypes.c_double
P_int = ctypes.POINTER(c_int)
P_dbl = ctypes.POINTER(c_dbl)

STATUS = {0: "ok", 1: "diverged", 2: "zeno_suspected", 3: "step_limit", 4: "event_limit", 5: "interrupted",
          6: "bad_input", 7: "out_of_memory"}
METHODS = {"rk4": 0, "dopri5": 1}


class Problem(ctypes.Structure):
    _fields_ = [("n", c_int), ("p", c_int), ("nx", c_int), ("nm", c_int), ("npar", c_int), ("nk", c_int),
                ("indptr", P_int), ("indices", P_int), ("weights", P_dbl),
                ("q0", P_dbl), ("x0", P_dbl), ("par", P_dbl), ("gains", P_dbl),
                ("method", c_int), ("t_end", c_dbl), ("h", c_dbl), ("rtol", c_dbl), ("atol", c_dbl),
                ("h_max", c_dbl), ("h_init", c_dbl), ("event_tol", c_dbl), ("event_samples", c_int),
                ("event_resolution", c_dbl),
                ("out_dt", c_dbl), ("cap_out", c_int),
                ("divergence_bound", c_dbl), ("zeno_window", c_dbl), ("zeno_events", c_int),
                ("zeno_min_interval", c_dbl), ("max_steps", c_int), ("max_events", c_int),
                ("structure", P_int), ("trigger_period", c_dbl), ("delay_min", c_dbl), ("delay_max", c_dbl),
                ("loss", c_dbl), ("seed", ctypes.c_ulonglong), ("retry", c_dbl),
                ("tau_max", P_dbl), ("saturate", c_int),
                ("sense", c_int), ("sense_period", c_dbl), ("sense_sd", P_dbl), ("sense_quantum", P_dbl),
                ("sense_difference", c_int), ("sense_seed", ctypes.c_ulonglong)]


class Result(ctypes.Structure):
    _fields_ = [("t", P_dbl), ("x", P_dbl), ("tau", P_dbl), ("mem", P_dbl), ("n_out", c_int),
                ("ev_agent", P_int), ("ev_time", P_dbl), ("ev_step", P_int), ("ev_delivery", P_dbl),
                ("n_events", c_int), ("n_lost", c_int),
                ("x_final", P_dbl), ("tau_final", P_dbl), ("mem_final", P_dbl),
                ("steps", c_int), ("rejected", c_int), ("fast_path", c_int), ("t_final", c_dbl), ("status", c_int),
                ("status_agent", c_int), ("status_time", c_dbl), ("progress_t", c_dbl), ("stop", c_int),
                ("message", ctypes.c_char * 256),
                ("peak_tau", P_dbl), ("peak_demand", P_dbl), ("saturated_time", P_dbl),
                ("ev_saturated", ctypes.POINTER(ctypes.c_char)), ("ev_sample", P_dbl)]


class Exec(ctypes.Structure):
    """elgen_exec of elgen_api.h: how a run is executed (the SIMD form, threads) and what ran."""
    _fields_ = [("simd", c_int), ("threads", c_int), ("min_agents", c_int), ("math", c_int), ("math_used", c_int),
                ("simd_lanes", c_int), ("threads_used", c_int), ("simd_isa", ctypes.c_char * 16),
                ("note", ctypes.c_char * 128)]


@dataclass
class Settings:
    """Numbers of the run (from SimulationSpec, with method / t_end resolved)."""

    method: str
    t_end: float
    h: float
    rtol: float
    atol: float
    out_dt: float
    max_step: float = 0.0
    initial_step: float = 0.0
    event_tol: float = 1e-12
    event_samples: int = 4
    event_resolution: float = 1e-3
    divergence_bound: float = 1e6
    zeno_window: float = 0.01
    zeno_events: int = 1000
    zeno_min_interval: float = 1e-9
    max_steps: int = 10_000_000
    max_events: int = 5_000_000
    trigger_period: float = 0.0        # > 0: periodic trigger evaluation
    delay_min: float = 0.0             # the link (elgen_api.h): delay range, loss probability, seed
    delay_max: float = 0.0
    loss: float = 0.0
    seed: int = 0
    retry: float = 0.0                 # dopri5 with loss: a lost update is re-sent after retry (default h)
    saturate: bool = False             # clamp the held inputs to +-tau_max (needs tau_max, (n, p))
    sensing: object = None             # elgen.spec.schema.SensingSpec when active (noise, quantisation), else None
    sense_period: float = 0.0          # the sensing period (rk4: a multiple of h)

    @property
    def link(self) -> bool:
        return self.delay_max > 0.0 or self.loss > 0.0


@dataclass
class RawRun:
    t: np.ndarray          # (N,)
    x: np.ndarray          # (N, n, nx)
    tau: np.ndarray        # (N, n, p)
    mem: np.ndarray        # (N, n, nm)
    ev_agent: np.ndarray   # (E,) 0-based
    ev_time: np.ndarray
    ev_step: np.ndarray
    ev_delivery: np.ndarray | None     # when each event's update took effect (NaN: lost); None without a link
    n_lost: int
    x_final: np.ndarray
    tau_final: np.ndarray
    mem_final: np.ndarray
    steps: int
    rejected: int
    t_final: float
    status: str
    status_agent: int      # 0-based or -1
    status_time: float
    message: str
    wall_time_s: float
    fast_path: bool = False      # the run took the build's fast path (elgen/codegen/specialize.py)
    simd_lanes: int = 0          # the SIMD form's lanes (0: scalar)
    simd_isa: str = ""
    threads: int = 1
    exec_note: str = ""
    vector_math: bool = False
    peak_tau: np.ndarray | None = None       # (n, p) max |tau_ik| of the held inputs (applied)
    peak_demand: np.ndarray | None = None    # (n, p) ... as asked for, before saturation
    saturated_time: np.ndarray | None = None  # (n) time each follower's input was saturated
    ev_saturated: np.ndarray | None = None   # (E,) bool: the event's hold was clamped
    ev_sample: np.ndarray | None = None      # (E, 2p) q, dq each event's hold sampled (under sensing: measured)


def _ptr(a: np.ndarray, kind):
    return a.ctypes.data_as(kind)


def output_capacity(t_end: float, out_dt: float) -> int:
    return int(math.floor(t_end / out_dt + 1e-9)) + 3


def _unpack(flat: np.ndarray, widths: np.ndarray, width: int) -> np.ndarray:
    """(..., sum widths) packed rows -> (..., n, width), NaN beyond each row's own width."""
    out = np.full(flat.shape[:-1] + (len(widths), width), np.nan)
    off = 0
    for i, w in enumerate(widths):
        out[..., i, :w] = flat[..., off:off + w]
        off += w
    return out


def run(lib: ctypes.CDLL, sizes: dict, csr, q0, x0, par, gains, s: Settings,
        progress: Callable[[float, float], None] | None = None, fleet=None, tau_max=None, simd: int = -1,
        threads: int = 1, min_agents: int = 0, math: int = 0) -> RawRun:
    """Run one simulation in the compiled library ``lib``. ``fleet``: the FleetInputs of a mixed build
    (x0, par, gains are then its padded rows; the state output comes back padded with NaN); ``tau_max``:
    (n, p) bounds of the held inputs, applied when ``s.saturate``. ``simd``, ``threads``, ``min_agents``,
    ``math``: elgen_exec's (elgen/sim/execution.py; with math 0 the results do not depend on them)."""
    n, p, nx, nm = x0.shape[0], sizes["p"], sizes["nx"], sizes["nm"]
    structure = None
    if fleet is not None:
        wx = x0.shape[1]
        nxs = fleet.nx
        x0, par, gains = (fleet.pack(a, w) for a, w in ((x0, nxs), (par, fleet.npar), (gains, fleet.nk)))
        structure = np.ascontiguousarray(fleet.structure, dtype=np.int64)
        nx = int(nxs.sum())
    indptr = np.ascontiguousarray(csr[0], dtype=np.int64)
    indices = np.ascontiguousarray(csr[1], dtype=np.int64)
    weights = np.ascontiguousarray(csr[2], dtype=float)
    q0 = np.ascontiguousarray(q0, float)
    x0 = np.ascontiguousarray(x0, float)
    par = np.ascontiguousarray(par, float)
    gains = np.ascontiguousarray(gains, float)
    cap = output_capacity(s.t_end, s.out_dt)
    t_buf = np.empty(cap)
    x_buf = np.empty((cap, nx)) if fleet is not None else np.empty((cap, n, nx))
    tau_buf = np.empty((cap, n, p))
    mem_buf = np.empty((cap, n, max(nm, 1)))
    ev_agent = np.empty(s.max_events, dtype=np.int64)
    ev_time = np.empty(s.max_events)
    ev_step = np.empty(s.max_events, dtype=np.int64)
    ev_delivery = np.empty(s.max_events) if s.link else None
    x_final = np.empty(nx) if fleet is not None else np.empty((n, nx))
    tau_final, mem_final = np.empty((n, p)), np.empty((n, max(nm, 1)))
    peak_tau, peak_demand, sat_time = np.zeros((n, p)), np.zeros((n, p)), np.zeros(n)
    ev_sat = np.zeros(s.max_events, dtype=np.uint8) if s.saturate else None
    ev_sample = np.empty((s.max_events, 2 * p)) if s.sensing is not None else None
    sense = {}
    if s.sensing is not None:
        sd = np.ascontiguousarray(np.concatenate([s.sensing.noise_q_vec(p), s.sensing.noise_dq_vec(p)]), float)
        qt = np.ascontiguousarray(np.concatenate([s.sensing.quantum_q_vec(p), s.sensing.quantum_dq_vec(p)]), float)
        sense = dict(sense=1, sense_period=s.sense_period, sense_sd=_ptr(sd, P_dbl), sense_quantum=_ptr(qt, P_dbl),
                     sense_difference=int(s.sensing.velocity == "difference"),
                     sense_seed=int(s.sensing.seed) & 0xFFFFFFFFFFFFFFFF)
    tmax = None
    if s.saturate:
        tmax = np.ascontiguousarray(np.broadcast_to(np.asarray(tau_max, float), (n, p)))

    pb = Problem(n=n, p=p, nx=nx, nm=nm, npar=par.size if fleet is not None else par.shape[1],
                 nk=gains.size if fleet is not None else gains.shape[1],
                 structure=_ptr(structure, P_int) if structure is not None else None,
                 indptr=_ptr(indptr, P_int), indices=_ptr(indices, P_int), weights=_ptr(weights, P_dbl),
                 q0=_ptr(q0, P_dbl), x0=_ptr(x0, P_dbl), par=_ptr(par, P_dbl), gains=_ptr(gains, P_dbl),
                 method=METHODS[s.method], t_end=s.t_end, h=s.h, rtol=s.rtol, atol=s.atol, h_max=s.max_step,
                 h_init=s.initial_step, event_tol=s.event_tol, event_samples=s.event_samples,
                 event_resolution=s.event_resolution, out_dt=s.out_dt,
                 cap_out=cap, divergence_bound=s.divergence_bound, zeno_window=s.zeno_window,
                 zeno_events=s.zeno_events, zeno_min_interval=s.zeno_min_interval, max_steps=s.max_steps,
                 max_events=s.max_events, trigger_period=s.trigger_period, delay_min=s.delay_min,
                 delay_max=s.delay_max, loss=s.loss, seed=int(s.seed) & 0xFFFFFFFFFFFFFFFF, retry=s.retry,
                 tau_max=_ptr(tmax, P_dbl) if tmax is not None else None, saturate=int(bool(s.saturate)), **sense)
    res = Result(t=_ptr(t_buf, P_dbl), x=_ptr(x_buf, P_dbl), tau=_ptr(tau_buf, P_dbl), mem=_ptr(mem_buf, P_dbl),
                 ev_agent=_ptr(ev_agent, P_int), ev_time=_ptr(ev_time, P_dbl), ev_step=_ptr(ev_step, P_int),
                 ev_delivery=_ptr(ev_delivery, P_dbl) if ev_delivery is not None else None,
                 x_final=_ptr(x_final, P_dbl), tau_final=_ptr(tau_final, P_dbl), mem_final=_ptr(mem_final, P_dbl),
                 peak_tau=_ptr(peak_tau, P_dbl), peak_demand=_ptr(peak_demand, P_dbl),
                 saturated_time=_ptr(sat_time, P_dbl),
                 ev_saturated=ev_sat.ctypes.data_as(ctypes.POINTER(ctypes.c_char)) if ev_sat is not None else None,
                 ev_sample=_ptr(ev_sample, P_dbl) if ev_sample is not None else None)
    ex = Exec(simd=int(simd), threads=int(threads), min_agents=int(min_agents), math=int(math))
    fn = lib.elgen_simulate_ex
    fn.argtypes = [ctypes.POINTER(Problem), ctypes.POINTER(Result), ctypes.POINTER(Exec)]
    fn.restype = ctypes.c_int

    t0 = time.perf_counter()
    done = threading.Event()

    def work():
        try:
            fn(ctypes.byref(pb), ctypes.byref(res), ctypes.byref(ex))
        finally:
            done.set()

    # Wait on an Event, not Thread.join: an interrupted join can mark a running thread as stopped
    # (CPython 3.11), and the buffers must outlive the C call in every case.
    threading.Thread(target=work, daemon=True, name="elgen-simulate").start()
    try:
        while not done.wait(0.2):
            if progress is not None:
                progress(float(res.progress_t), time.perf_counter() - t0)
    except KeyboardInterrupt:
        res.stop = 1          # the driver stops at its next step and keeps what it has
        while True:
            try:
                done.wait()
                break
            except KeyboardInterrupt:
                continue
    wall = time.perf_counter() - t0
    status = STATUS.get(int(res.status), f"status_{int(res.status)}")
    message = res.message.decode(errors="replace")
    if status in ("bad_input", "out_of_memory"):
        raise RunError(f"the simulator refused the run: {message}")
    N, E = int(res.n_out), int(res.n_events)
    if fleet is not None:
        x_buf = _unpack(x_buf[:N], nxs, wx)
        x_final = _unpack(x_final, nxs, wx)
    return RawRun(t=t_buf[:N].copy(), x=x_buf[:N].copy(), tau=tau_buf[:N].copy(), mem=mem_buf[:N, :, :nm].copy(),
                  ev_agent=ev_agent[:E].copy(), ev_time=ev_time[:E].copy(), ev_step=ev_step[:E].copy(),
                  ev_delivery=None if ev_delivery is None else ev_delivery[:E].copy(), n_lost=int(res.n_lost),
                  x_final=x_final, tau_final=tau_final, mem_final=mem_final[:, :nm].copy(), steps=int(res.steps),
                  rejected=int(res.rejected), t_final=float(res.t_final), status=status,
                  status_agent=int(res.status_agent), status_time=float(res.status_time), message=message,
                  wall_time_s=wall, fast_path=bool(res.fast_path), peak_tau=peak_tau, peak_demand=peak_demand,
                  saturated_time=sat_time if s.saturate else None,
                  ev_saturated=ev_sat[:E].astype(bool) if ev_sat is not None else None, simd_lanes=int(ex.simd_lanes),
                  ev_sample=ev_sample[:E].copy() if ev_sample is not None else None,
                  simd_isa=ex.simd_isa.decode(), threads=int(ex.threads_used), exec_note=ex.note.decode(errors="replace"),
                  vector_math=bool(ex.math_used))
