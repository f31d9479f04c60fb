"""Dense triggering of the state trigger (SDTF, eq. state_trigger_function) at velocity zero-crossings.

Section III-B: with the SDTF, Δ_i equals the MATLAB step and "Zeno behaviour occurs at the time instants
that v_i(t) crosses 0". Here: the zero-crossings of v_i = q̇_i on the sampled trajectory (linear
interpolation between samples), the bursts of events one rk4 step apart, and how far each burst starts
from the nearest crossing; and, for a run stopped by the Zeno guard, where it stopped."""
from __future__ import annotations

import numpy as np


def zero_crossings(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Times where the scalar signal v changes sign (exact zeros and linear interpolation between samples)."""
    t, v = np.asarray(t, float), np.asarray(v, float)
    exact = t[v == 0.0]
    k = np.nonzero(v[:-1] * v[1:] < 0)[0]
    inter = t[k] - v[k] * (t[k + 1] - t[k]) / (v[k + 1] - v[k])
    return np.sort(np.concatenate([exact, inter]))


def bursts(times: np.ndarray, steps: np.ndarray) -> list[tuple[float, int]]:
    """Runs of events at consecutive rk4 steps (inter-event time = h): (time of the first, events in the run)."""
    steps = np.asarray(steps)
    if len(steps) < 2:
        return []
    one = np.diff(steps) == 1
    out, k = [], 0
    while k < len(one):
        if one[k]:
            j = k
            while j < len(one) and one[j]:
                j += 1
            out.append((float(times[k]), j - k + 1))
            k = j
        else:
            k += 1
    return out


def _nearest(x: float, grid: np.ndarray) -> float | None:
    return float(np.min(np.abs(grid - x))) if len(grid) else None


def dense_triggering(res) -> dict:
    """Per agent of an rk4 run with a scalar velocity: crossings, bursts and their distance to a crossing."""
    if res.dof != 1:
        raise ValueError("dense_triggering needs a one-degree-of-freedom agent (v_i scalar)")
    agents = []
    for i, (times, steps) in enumerate(zip(res.events, res.event_steps())):
        zc = zero_crossings(res.t, res.dq[:, i, 0])
        b = bursts(times, steps)
        dist = [_nearest(tb, zc) for tb, _ in b]
        agents.append({"agent": i + 1, "zero_crossings": zc.tolist(), "bursts": [{"time": tb, "events": m}
                                                                                for tb, m in b],
                       "burst_events": int(sum(m for _, m in b)),
                       "max_distance_to_crossing": max((d for d in dist if d is not None), default=None),
                       "crossings_with_burst": int(sum(1 for z in zc if b and min(abs(z - tb) for tb, _ in b)
                                                       <= res.summary["output_step"]))})
    return {"agents": agents, "output_step": res.summary["output_step"], "step": res.summary["step"]}


def zeno_stop(res, reference=None, window: float = 1e-3) -> dict | None:
    """Where a run stopped by the Zeno guard stopped: agent, time, its velocity there, its events in the
    last ``window`` seconds, and (given the rk4 ``reference`` run) the nearest zero-crossing of that
    agent's velocity and the reference's t_Δ for it. None if the run was not stopped for Zeno."""
    s = res.summary
    if s["status"] != "zeno_suspected" or s.get("status_agent") is None:
        return None
    i = int(s["status_agent"]) - 1
    t_stop = float(s["status_time"])
    times = res.events[i]
    out = {"agent": i + 1, "time": t_stop, "message": s["message"],
           "velocity_at_stop": float(res.x_final[i, res.dof]),
           "events_in_last_window": int(np.count_nonzero(times >= t_stop - window)), "window": window,
           "min_inter_event_time": s["events"]["min_inter_event_time"][i]}
    if reference is not None:
        zc = zero_crossings(reference.t, reference.dq[:, i, 0])
        out["reference_crossing"] = float(zc[np.argmin(np.abs(zc - t_stop))]) if len(zc) else None
        out["reference_t_delta"] = reference.summary["events"]["t_delta"][i]
        out["reference_method"] = reference.summary["method"]
    return out
