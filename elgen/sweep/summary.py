"""The end-of-sweep summary: counts by status, convergence, event statistics, throughput (summary.json)."""
from __future__ import annotations

import json

import pandas as pd

from ..files import atomic_write_text, jsonable
from .store import SIM_STATUSES, simulated


def _stats(s: pd.Series) -> dict | None:
    s = s.dropna().astype(float)
    if s.empty:
        return None
    return {"min": float(s.min()), "median": float(s.median()), "max": float(s.max())}


def summarize(outcome) -> dict:
    df: pd.DataFrame = outcome.table
    sim = simulated(df)
    out = {
        "samples": outcome.total, "recorded": int(len(df)), "missing": int(outcome.total - len(df)),
        "status": {str(k): int(v) for k, v in df["status"].value_counts().sort_index().items()},
        "converged": int(df["converged"].sum()),
        "events_total": _stats(sim["events_total"]),
        "min_inter_event_time": None, "max_position_error": _stats(sim["max_position_error"]),
        "this_run": {"run": outcome.run, "skipped": outcome.skipped, "ran": outcome.ran,
                     "resubmitted": outcome.resubmitted, "workers": outcome.workers,
                     "elapsed_s": outcome.elapsed_s,
                     "samples_per_s": outcome.ran / outcome.elapsed_s if outcome.elapsed_s > 0 else None,
                     "steady_samples_per_s": outcome.steady_rate,
                     "simulation_s": float(df.loc[df["run"] == outcome.run, "wall_time_s"].fillna(0).sum())},
        "build_source": {str(k): int(v) for k, v in
                         df.loc[df["run"] == outcome.run, "build_source"].value_counts().sort_index().items() if k},
        "problems": [{"id": r.id, "status": r.status, "message": r.message}     # invalid / error, first 5
                     for r in df[~df["status"].isin(SIM_STATUSES)].head(5).itertuples()],
    }
    mins = sim.dropna(subset=["min_inter_event_time"])
    if not mins.empty:
        row = mins.loc[mins["min_inter_event_time"].idxmin()]
        out["min_inter_event_time"] = {"value": float(row["min_inter_event_time"]), "id": row["id"]}
    return out


def write_summary(outcome, path) -> dict:
    s = summarize(outcome)
    atomic_write_text(path, json.dumps(jsonable(s), indent=1) + "\n")
    return s


def format_summary(s: dict, spec_name: str) -> str:
    run = s["this_run"]
    lines = [f"sweep {spec_name}: {s['recorded']} of {s['samples']} samples recorded, "
             f"{s['converged']} converged"]
    rate = f", {run['samples_per_s']:.3g} samples/s" if run["samples_per_s"] else ""
    if run["steady_samples_per_s"]:
        rate += f" ({run['steady_samples_per_s']:.3g}/s after start-up)"
    lines.append(f"this run (#{run['run']}): {run['ran']} samples in {run['elapsed_s']:.1f} s on {run['workers']} "
                 f"worker(s){rate}; {run['skipped']} were already done"
                 + (f"; {run['resubmitted']} resubmitted after lost workers" if run["resubmitted"] else ""))
    lines.append("status: " + ", ".join(f"{k} {v}" for k, v in s["status"].items()))
    if s["events_total"]:
        e = s["events_total"]
        lines.append(f"total events: min {e['min']:.0f}, median {e['median']:.1f}, max {e['max']:.0f}")
    if s["min_inter_event_time"]:
        m = s["min_inter_event_time"]
        lines.append(f"smallest inter-event time: {m['value']:.6g} s (sample {m['id']})")
    if s["max_position_error"]:
        e = s["max_position_error"]
        lines.append(f"final max ||q_i - q_0||: min {e['min']:.3g}, median {e['median']:.3g}, max {e['max']:.3g}")
    if s["build_source"]:
        lines.append("library: " + ", ".join(f"{k} {v}" for k, v in s["build_source"].items())
                     + " (compiled/found: per worker and structure; reused: from the worker's memory)")
    for p in s["problems"]:
        lines.append(f"  {p['id']}: {p['status']}: {p['message']}")
    return "\n".join(lines)
